// Where raw accelerometer samples come from: the simulated sensor, a Linux IIO device, a CSV
// replay. The device's loop paces reads at odr_hz() and hands samples to the pipeline.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace inclino::device {

// One raw sample as the sensor delivers it.
struct RawSample {
  std::int32_t ax = 0;  // LSB
  std::int32_t ay = 0;
  std::int32_t az = 0;
  std::optional<double> temperature_c;  // when the source has a temperature
};

enum class ReadStatus : std::uint8_t {
  kOk,     // a sample was read
  kEnd,    // no more samples (a replay that does not loop); not an error
  kError,  // the read failed: error() says why, naming the file or line
};

class SensorSource {
 public:
  virtual ~SensorSource() = default;
  // Reads one raw sample into `sample` (left unchanged unless kOk).
  virtual ReadStatus read(RawSample& sample) = 0;
  // Nominal sensitivity, g per LSB (the factory calibration's diagonal).
  virtual double sensitivity_g_per_lsb() const = 0;
  // Output data rate, Hz: how often the loop should read.
  virtual double odr_hz() const = 0;
  // Why the last read failed; empty after a successful read.
  virtual const std::string& error() const = 0;
  // What the source is, for logs ("iio:/sys/bus/iio/devices/iio:device0").
  virtual std::string describe() const = 0;
  // The driver's mount matrix as a mapping code of calib/mounting.hpp (0: none, the identity).
  virtual int mount_mapping() const { return 0; }
};

}  // namespace inclino::device
