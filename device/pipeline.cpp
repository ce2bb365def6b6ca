#include "device/pipeline.hpp"

#include <algorithm>
#include <cmath>

#include "calib/mounting.hpp"

namespace inclino::device {

double wrap180(double deg) {
  // Most angles are in range already: fmod would return them as they are.
  if (deg > -180.0 && deg <= 180.0) return deg;
  double w = std::fmod(deg, 360.0);
  if (w > 180.0) w -= 360.0;
  if (w <= -180.0) w += 360.0;
  return w;
}

calib::Matrix43 config_X(const DeviceConfig& config) {
  calib::Params12 p{};
  std::copy(config.calibration.begin(), config.calibration.end(), p.begin());
  return calib::from_params(p);
}

calib::ThermalModel config_thermal(const DeviceConfig& config) {
  calib::ThermalModel m;
  m.reference_temperature_c = config.thermal.reference_cdegc / 100.0;
  for (int i = 0; i < 3; ++i) {
    m.offset_lsb_per_c(i) = config.thermal.offset_ulsb_per_c[static_cast<std::size_t>(i)] * 1e-6;
    m.gain_per_c(i) = config.thermal.gain_ppb_per_c[static_cast<std::size_t>(i)] * 1e-9;
  }
  return m;
}

Eigen::Matrix3d config_rotation(const DeviceConfig& config) {
  const auto& r = config.mounting.rotation_urad;
  return calib::rotation_from_vector(Eigen::Vector3d(r[0] * 1e-6, r[1] * 1e-6, r[2] * 1e-6));
}

std::array<std::int32_t, 3> rotation_urad(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d v = calib::rotation_vector(R);
  std::array<std::int32_t, 3> out{};
  for (int i = 0; i < 3; ++i)
    out[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(std::lround(v(i) * 1e6));
  return out;
}

void Pipeline::set_source_mount(int code) {
  source_mapping_ = code;
  mount_ = calib::mapping_matrix(config_mapping_) * calib::mapping_matrix(source_mapping_);
  effective_mapping_ = calib::mapping_code(mount_).value_or(0);
  fold_mount();
}

void Pipeline::fold_mount() {
  // M is a signed permutation (entries 0, +-1): row i holds s_i at column p_i, so (M v)_i is
  // s_i v_(p_i) plus signed zeros, which is s_i v_(p_i) for every finite v except that an exact
  // zero may come out as -0 instead of +0. Column i of XM is s_i times column p_i of X: the
  // products and sums of that column are those of column p_i negated or not, and negation
  // commutes with rounding, so XM gives s_i v_(p_i) bit for bit. A zero's sign is invisible
  // downstream (the moving average starts at +0 and x + (+-0) is x; the stillness detector
  // squares): the outputs are those of M ([r 1] X). Non-finite results take the product itself.
  for (int i = 0; i < 3; ++i) {
    int p = 0;
    for (int j = 0; j < 3; ++j)
      if (mount_(i, j) != 0.0) p = j;
    XM_.col(i) = mount_(i, p) * X_.col(p);
  }
}

Pipeline::Pipeline() : X_(calib::factory_default()) {
  calib::StillnessConfig sc;
  sc.time_constant_s = 0.2;
  sc.min_still_s = 0.5;
  sc.still_mg = 10.0;
  sc.motion_mg = 20.0;
  stillness_ = calib::StillnessDetector(sc);
  configure(DeviceConfig{});
}

void Pipeline::configure(const DeviceConfig& config) {
  X_ = config_X(config);
  XM_ = X_;
  thermal_ = config_thermal(config);
  thermal_active_ = thermal_.active();
  config_mapping_ = config.mounting.mapping;
  set_source_mount(source_mapping_);
  rotation_ = config_rotation(config);
  const calib::AngleMode mode = config.angle_mode <= 2
                                    ? static_cast<calib::AngleMode>(config.angle_mode)
                                    : calib::AngleMode::full;
  if (mode != mode_) full_.reset();
  mode_ = mode;
  // CiA 410 0x6011/0x6021: bit 0 inverts, bit 1 adds the offset and the differential offset.
  pitch_sign_ = (config.pitch_operating & 1) ? -1.0 : 1.0;
  roll_sign_ = (config.roll_operating & 1) ? -1.0 : 1.0;
  pitch_offset_deg_ = (config.pitch_operating & 2)
                          ? (config.pitch_offset_cdeg + config.pitch_diff_offset_cdeg) / 100.0
                          : 0.0;
  roll_offset_deg_ = (config.roll_operating & 2)
                         ? (config.roll_offset_cdeg + config.roll_diff_offset_cdeg) / 100.0
                         : 0.0;
  const std::size_t window = std::clamp<std::size_t>(config.filter_window, 1, 1000);
  if (window != window_.size()) {
    window_.assign(window, Eigen::Vector3d::Zero());
    window_pos_ = window_fill_ = 0;
    window_sum_.setZero();
  }
  AlarmLimits limits;
  limits.pitch_limit_deg = (config.alarm_enable & 1) ? config.alarm_pitch_limit_cdeg / 100.0 : 0;
  limits.roll_limit_deg = (config.alarm_enable & 2) ? config.alarm_roll_limit_cdeg / 100.0 : 0;
  limits.hysteresis_deg = config.alarm_hysteresis_cdeg / 100.0;
  limits.debounce_us = static_cast<std::int64_t>(config.alarm_debounce_ms) * 1000;
  alarm_.configure(limits);
}

Outputs Pipeline::process(const RawSample& sample, std::int64_t now_us) {
  Outputs out;
  double r[3] = {static_cast<double>(sample.ax), static_cast<double>(sample.ay),
                 static_cast<double>(sample.az)};
  if (sample.temperature_c && thermal_active_) {
    // calib::compensate (the same operations) without its per-sample active() test.
    const double dT = *sample.temperature_c - thermal_.reference_temperature_c;
    for (int i = 0; i < 3; ++i)
      r[i] = (r[i] - thermal_.offset_lsb_per_c(i) * dT) / (1.0 + thermal_.gain_per_c(i) * dT);
  }
  // M ([r 1] X) as [r 1] XM (fold_mount), in calib::apply's order of operations.
  Eigen::Vector3d a_housing;
  for (int i = 0; i < 3; ++i)
    a_housing(i) = XM_(0, i) * r[0] + XM_(1, i) * r[1] + XM_(2, i) * r[2] + XM_(3, i);
  if (!a_housing.allFinite()) [[unlikely]]
    a_housing = mount_ * calib::apply(X_, Eigen::Vector3d(r[0], r[1], r[2]));
  const Eigen::Vector3d a = rotation_ * a_housing;

  // Moving average: subtract the sample leaving the window, add the new one.
  window_sum_ += a - window_[window_pos_];
  window_[window_pos_] = a;
  if (++window_pos_ == window_.size()) window_pos_ = 0;
  window_fill_ = std::min(window_fill_ + 1, window_.size());
  if (window_pos_ == 0) {
    // Re-sum once per cycle so rounding never accumulates.
    window_sum_.setZero();
    for (std::size_t i = 0; i < window_fill_; ++i) window_sum_ += window_[i];
  }
  out.accel_g = window_sum_ / static_cast<double>(window_fill_);
  out.accel_housing_g = rotation_.transpose() * out.accel_g;

  const double dt_s = have_last_ ? (now_us - last_us_) * 1e-6 : 0.01;
  last_us_ = now_us;
  have_last_ = true;
  stillness_.update(a, dt_s > 0 ? dt_s : 1e-6);
  out.motion = !stillness_.still();

  const calib::Tilt tilt = mode_ == calib::AngleMode::full
                               ? full_.update(out.accel_g)
                               : calib::compute_tilt(out.accel_g, mode_);
  out.valid = tilt.valid;
  out.inverted = tilt.inverted;
  out.pitch_raw_deg = pitch_sign_ * tilt.pitch_deg;
  out.roll_raw_deg = roll_sign_ * tilt.roll_deg;
  if (mode_ == calib::AngleMode::horizon) {
    out.pitch_deg = std::clamp(out.pitch_raw_deg + pitch_offset_deg_, -90.0, 90.0);
    out.roll_deg = std::clamp(out.roll_raw_deg + roll_offset_deg_, -90.0, 90.0);
  } else {
    out.pitch_deg = wrap180(out.pitch_raw_deg + pitch_offset_deg_);
    out.roll_deg = wrap180(out.roll_raw_deg + roll_offset_deg_);
  }
  out.temperature_c = sample.temperature_c;  // none is sent as "not available", never made up

  out.alarm_bits = out.valid ? alarm_.update(out.pitch_deg, out.roll_deg, now_us) : alarm_.bits();
  // Against what was last published: an alarm cleared by a configuration change is a change.
  out.alarm_changed = out.alarm_bits != published_alarm_bits_;
  published_alarm_bits_ = out.alarm_bits;
  out.sample_counter = counter_++;
  return out;
}

}  // namespace inclino::device
