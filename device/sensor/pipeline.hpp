// The device's processing of one sample (no I/O, time passed in):
//
//   r     = raw compensated to the calibration temperature when the sample has one and 0x2102
//           holds slopes: r_i = (raw_i - o_i dT) / (1 + k_i dT)   (calib/thermal.hpp)
//   a_s   = [r 1] * X                                 (AN4508, calib/model.hpp; sensor axes)
//   a_g   = R * M * a_s                               (mounting 0x2103, calib/mounting.hpp: M the
//           axis mapping times the driver's mount matrix, R the taught rotation; body axes)
//   a_f   = mean of the last `filter_window` a_g      (moving average, 0x2002)
//   (p,r) = calib::compute_tilt(a_f, mode)            (SPEC section 3; full mode through
//           calib::FullModeTracker's rule (calib::FullModeAngles), which keeps its branch while
//           inverted: docs/angles.md)
//   x     = p or -p when 0x6011 bit 0 inverts (r, 0x6021 alike)       (CiA 410)
//   out   = wrap180(x + offset + differential offset) when 0x6011 bit 1 scales, else wrap180(x);
//           clamped to +-90 instead of wrapped in horizon mode
//           (offset 0x6013 set by a preset 0x6012; differential offset 0x6014)
//   alarm = TiltAlarm(out)                            (limits, hysteresis, debounce, 0x2400)
//   motion = !still(a_g)                              (status bit 3)
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "calib/angles.hpp"
#include "calib/model.hpp"
#include "calib/stillness.hpp"
#include "calib/thermal.hpp"
#include "device/config/config.hpp"
#include "device/sensor/sensor_source.hpp"
#include "device/sensor/tilt_alarm.hpp"

namespace inclino::device {

struct Outputs {
  double pitch_deg = 0, roll_deg = 0;          // after zero-set
  double pitch_raw_deg = 0, roll_raw_deg = 0;  // x: before the offsets (what a preset refers to)
  Eigen::Vector3d accel_g = Eigen::Vector3d::Zero();          // calibrated, filtered, body axes
  Eigen::Vector3d accel_housing_g = Eigen::Vector3d::Zero();  // the same before R (teach)
  std::optional<double> temperature_c;  // nullopt: the source has no temperature
  std::uint8_t alarm_bits = 0;
  bool alarm_changed = false;  // alarm bits differ from the previous sample's
  bool inverted = false;
  bool motion = false;
  bool valid = false;  // false on free fall or non-finite data (the device: motion)
  std::uint16_t sample_counter = 0;
};

class Pipeline {
 public:
  Pipeline();
  // Applies the calibration, mode, filter, offsets and alarm limits of `config`.
  void configure(const DeviceConfig& config);
  // Processes one sample taken at now_us (monotonic).
  Outputs process(const RawSample& sample, std::int64_t now_us);
  // The X in use.
  const calib::Matrix43& X() const { return X_; }
  // The sensor driver's mount matrix as a mapping code (0..47; 0 without one): applied after
  // the mapping of 0x2103:1.
  void set_source_mount(int code);
  // The mapping in use (0x2103:6): 0x2103:1 combined with the driver's mount matrix.
  int effective_mapping() const { return effective_mapping_; }

 private:
  // The mounting folded into X: [r 1] XM = M ([r 1] X) (fold_mount() has the proof).
  void fold_mount();

  // The per-sample operands on two lanes (calib/lanes2.hpp) for x and y, z alone, as aligned
  // (x, y) pairs (each the memory operand of its product): rows k of XM, R's and R^T's columns,
  // the thermal slopes.
  void set_lanes();

  calib::Matrix43 X_, XM_;
  alignas(16) std::array<std::array<double, 2>, 4> xm_xy_{};   // (XM(k, 0), XM(k, 1))
  alignas(16) std::array<std::array<double, 2>, 3> r_xy_{};    // (R(0, k), R(1, k))
  alignas(16) std::array<std::array<double, 2>, 3> rt_xy_{};   // (R(k, 0), R(k, 1))
  alignas(16) std::array<double, 2> offset_xy_{}, gain_xy_{};  // thermal_'s (x, y) slopes
  calib::ThermalModel thermal_;
  Eigen::Matrix3d mount_ = Eigen::Matrix3d::Identity();     // M
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();  // R
  int source_mapping_ = 0, config_mapping_ = 0, effective_mapping_ = 0;
  calib::AngleMode mode_ = calib::AngleMode::full;
  // Full mode's branch (calib::FullModeTracker's rule, no |a| root); reset when the mode changes.
  calib::FullModeAngles full_;
  alignas(16) std::array<double, 2> sign_xy_{1, 1};  // (pitch, roll): -1 when inverted
  // (pitch, roll): offset + differential offset, when scaling
  alignas(16) std::array<double, 2> offset_deg_xy_{};
  std::vector<Eigen::Vector3d> window_;
  std::size_t window_pos_ = 0, window_fill_ = 0, window_size_ = 1;
  // window_fill_ as a double in both lanes (the divisor, the memory operand of its division)
  alignas(16) std::array<double, 2> window_fill_d_{};
  Eigen::Vector3d window_sum_ = Eigen::Vector3d::Zero();
  calib::StillnessDetector stillness_;
  TiltAlarm alarm_;
  std::uint8_t published_alarm_bits_ = 0;
  std::int64_t last_us_ = 0;
  bool have_last_ = false;
  bool thermal_active_ = false;  // thermal_.active(), set by configure()
  std::uint16_t counter_ = 0;
};

// An angle wrapped to (-180, 180].
double wrap180(double deg);
// The calibration of `config` as the 4x3 X of SPEC section 5.
calib::Matrix43 config_X(const DeviceConfig& config);
// The temperature compensation of `config` (0x2102) in the units of calib/thermal.hpp.
calib::ThermalModel config_thermal(const DeviceConfig& config);
// The taught rotation R of `config` (0x2103:3..5, a rotation vector in 1e-6 rad).
Eigen::Matrix3d config_rotation(const DeviceConfig& config);
// The rotation vector of R in 1e-6 rad (inverse of config_rotation, rounded).
std::array<std::int32_t, 3> rotation_urad(const Eigen::Matrix3d& R);

}  // namespace inclino::device
