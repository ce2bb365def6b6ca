// A Linux IIO accelerometer read through sysfs (or a folder laid out like it):
//   in_accel_x_raw, in_accel_y_raw, in_accel_z_raw  integers, LSB (read on every sample)
//   in_accel_scale     m/s^2 per LSB (else in_accel_x_scale); nominal g/LSB = scale / 9.80665
//   sampling_frequency Hz (else in_accel_sampling_frequency)
//   in_temp_raw with optional in_temp_scale (default 1) and in_temp_offset (default 0): the
//   temperature in milli-degrees Celsius is (raw + offset) * scale, per the IIO ABI; or
//   in_temp_input (milli-degrees Celsius). Temperature is optional.
//   scan_elements/in_accel_x_type (else scan_elements/in_accel_type, buffer0/in_accel_x_type,
//   buffer0/in_accel_type): "[be|le]:[s|u]bits/storagebits[Xrepeat][>>shift]"; its sign and bits
//   give the raw full scale ([-2^(bits-1), 2^(bits-1) - 1] signed, [0, 2^bits - 1] unsigned), the
//   limit the sensor check calls saturation. Optional: without it the full scale is unknown.
//   in_accel_mount_matrix (else mount_matrix, in_mount_matrix): "x1, y1, z1; x2, y2, z2; x3, y3,
//   z3", the rotation from the chip's axes to the device's (kernel iio_read_mount_matrix());
//   applied after the calibration, before the mapping 0x2103:1. Only the 48 signed axis
//   permutations are taken (others: SourceError); optional, identity without it.
// The sampling frequency must lie within kMinSampleRateHz..kMaxSampleRateHz, the range --odr
// takes: the sensor loop paces one read per period (1 ms at the top), and a faster part would
// give a zero period.
// Sources: Linux Documentation/ABI/testing/sysfs-bus-iio (kernel.org: the attributes, the raw
// value "without scale and offset", the scan element type format and its 5.11 move to bufferY).
#pragma once

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

#include "device/sensor/sensor_check.hpp"
#include "device/sensor/sensor_source.hpp"

namespace inclino::device {

// A sensor source that cannot be opened; what() names the file.
class SourceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Standard gravity, m/s^2 per g.
inline constexpr double kStandardGravity = 9.80665;

// The sample rates the sensor loop runs at, Hz (--odr and an IIO sampling_frequency).
inline constexpr double kMinSampleRateHz = 1.0;
inline constexpr double kMaxSampleRateHz = 1000.0;

class IioSource final : public SensorSource {
 public:
  // Opens the folder `dir`; throws SourceError naming the missing or malformed file.
  explicit IioSource(std::filesystem::path dir);
  ~IioSource() override;
  IioSource(const IioSource&) = delete;
  IioSource& operator=(const IioSource&) = delete;

  ReadStatus read(RawSample& sample) override;
  double sensitivity_g_per_lsb() const override { return scale_m_s2_per_lsb_ / kStandardGravity; }
  double odr_hz() const override { return odr_hz_; }
  const std::string& error() const override { return error_; }
  std::string describe() const override { return "iio:" + dir_.string(); }
  // The raw full scale from the scan element type; none when the folder has no type file.
  const std::optional<RawFullScale>& full_scale() const { return full_scale_; }
  int mount_mapping() const override { return mount_mapping_; }

 private:
  enum class TempKind { kNone, kRaw, kInput };

  std::filesystem::path dir_;
  int fd_x_ = -1, fd_y_ = -1, fd_z_ = -1, fd_temp_ = -1;
  TempKind temp_kind_ = TempKind::kNone;
  double temp_scale_ = 1.0;
  double temp_offset_ = 0.0;
  double scale_m_s2_per_lsb_ = 0.0;
  double odr_hz_ = 0.0;
  std::optional<RawFullScale> full_scale_;
  int mount_mapping_ = 0;
  std::string error_;
};

}  // namespace inclino::device
