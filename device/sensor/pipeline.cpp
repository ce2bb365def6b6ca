#include "device/sensor/pipeline.hpp"

#include <algorithm>
#include <cmath>

#include "calib/lanes2.hpp"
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
  set_lanes();
}

void Pipeline::set_lanes() {
  for (std::size_t k = 0; k < 4; ++k) {
    const auto r = static_cast<Eigen::Index>(k);
    xm_xy_[k] = {XM_(r, 0), XM_(r, 1)};
    if (k < 3) r_xy_[k] = {rotation_(0, r), rotation_(1, r)};
    if (k < 3) rt_xy_[k] = {rotation_(r, 0), rotation_(r, 1)};
  }
  offset_xy_ = {thermal_.offset_lsb_per_c(0), thermal_.offset_lsb_per_c(1)};
  gain_xy_ = {thermal_.gain_per_c(0), thermal_.gain_per_c(1)};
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
  set_lanes();
  const calib::AngleMode mode = config.angle_mode <= 2
                                    ? static_cast<calib::AngleMode>(config.angle_mode)
                                    : calib::AngleMode::full;
  if (mode != mode_) full_.reset();
  mode_ = mode;
  // CiA 410 0x6011/0x6021: bit 0 inverts, bit 1 adds the offset and the differential offset.
  sign_xy_ = {(config.pitch_operating & 1) ? -1.0 : 1.0, (config.roll_operating & 1) ? -1.0 : 1.0};
  offset_deg_xy_ = {(config.pitch_operating & 2)
                        ? (config.pitch_offset_cdeg + config.pitch_diff_offset_cdeg) / 100.0
                        : 0.0,
                    (config.roll_operating & 2)
                        ? (config.roll_offset_cdeg + config.roll_diff_offset_cdeg) / 100.0
                        : 0.0};
  const std::size_t window = std::clamp<std::size_t>(config.filter_window, 1, 1000);
  if (window != window_.size()) {
    window_.assign(window, Eigen::Vector3d::Zero());
    window_size_ = window;
    window_pos_ = window_fill_ = 0;
    window_fill_d_ = {0, 0};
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
  // x and y on the two lanes of calib::lanes (each lane the scalar operation, bit for bit), z
  // alone, every sum in the order of the scalar (and Eigen's) expression.
  using calib::lanes::V2, calib::lanes::load, calib::lanes::splat, calib::lanes::lane0,
      calib::lanes::lane1, calib::lanes::make, calib::lanes::constant, calib::lanes::bits,
      calib::lanes::broadcast0, calib::lanes::broadcast1;
  const auto pair = [](const std::array<double, 2>& p) {
    return calib::lanes::load_aligned(p.data());
  };
  V2 r_xy = make(static_cast<double>(sample.ax), static_cast<double>(sample.ay));
  double r_z = static_cast<double>(sample.az);
  if (sample.temperature_c && thermal_active_) {
    // calib::compensate (the same operations) without its per-sample active() test.
    const double dT = *sample.temperature_c - thermal_.reference_temperature_c;
    const V2 dT2 = splat(dT);
    r_xy = (r_xy - pair(offset_xy_) * dT2) / (constant<bits(1.0)>() + pair(gain_xy_) * dT2);
    r_z = (r_z - thermal_.offset_lsb_per_c(2) * dT) / (1.0 + thermal_.gain_per_c(2) * dT);
  }
  // M ([r 1] X) as [r 1] XM (fold_mount), in calib::apply's order of operations.
  const double r0 = lane0(r_xy), r1 = lane1(r_xy);
  V2 h_xy = ((pair(xm_xy_[0]) * broadcast0(r_xy) + pair(xm_xy_[1]) * broadcast1(r_xy)) +
             pair(xm_xy_[2]) * splat(r_z)) +
            pair(xm_xy_[3]);
  double h_z = ((XM_(0, 2) * r0 + XM_(1, 2) * r1) + XM_(2, 2) * r_z) + XM_(3, 2);
  const V2 d_xy = h_xy - h_xy;
  if (!calib::lanes::all(d_xy == splat(0.0)) || !(h_z - h_z == 0.0)) [[unlikely]] {
    const Eigen::Vector3d h = mount_ * calib::apply(X_, Eigen::Vector3d(r0, r1, r_z));
    h_xy = make(h(0), h(1));
    h_z = h(2);
  }
  // a = R h in the order of Eigen's product (bit for bit): x, y as (R(i,0) h0 + R(i,1) h1) +
  // R(i,2) h2 on two lanes, z as R(2,0) h0 + (R(2,1) h1 + R(2,2) h2).
  const double h0 = lane0(h_xy), h1 = lane1(h_xy);
  const V2 a_xy = (pair(r_xy_[0]) * broadcast0(h_xy) + pair(r_xy_[1]) * broadcast1(h_xy)) +
                  pair(r_xy_[2]) * splat(h_z);
  const double a_z = rotation_(2, 0) * h0 + (rotation_(2, 1) * h1 + rotation_(2, 2) * h_z);

  V2 g_xy;
  double g_z;
  if (window_size_ == 1) {
    // One sample: the bookkeeping below would re-sum the window every sample, g = +0 + a, which is
    // a + 0 (the same sum; -0 comes out +0, a NaN as itself). The window's state is not read again
    // until configure() sizes it anew (and resets it).
    g_xy = a_xy + splat(0.0);
    g_z = a_z + 0.0;
  } else {
    // Moving average: subtract the sample leaving the window, add the new one (the sum in
    // registers until it is stored).
    const std::size_t pos = window_pos_;
    double* slot = window_[pos].data();
    V2 sum_xy = load(window_sum_.data()) + (a_xy - load(slot));
    double sum_z = window_sum_(2) + (a_z - slot[2]);
    calib::lanes::store(slot, a_xy);
    slot[2] = a_z;
    if (window_fill_ < window_size_) [[unlikely]] {  // std::min(fill + 1, size)
      ++window_fill_;
      window_fill_d_[0] = window_fill_d_[1] = static_cast<double>(window_fill_);
    }
    if (pos + 1 == window_size_) [[unlikely]] {
      window_pos_ = 0;
      // Re-sum once per cycle so rounding never accumulates.
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < window_fill_; ++i) sum += window_[i];
      sum_xy = load(sum.data());
      sum_z = sum(2);
    } else {
      window_pos_ = pos + 1;
    }
    calib::lanes::store(window_sum_.data(), sum_xy);
    window_sum_(2) = sum_z;
    // x / 1 is x (every double, NaN included): no division while the window holds one sample.
    g_xy = sum_xy;
    g_z = sum_z;
    if (window_fill_ != 1) {
      g_xy = g_xy / pair(window_fill_d_);
      g_z = g_z / window_fill_d_[0];
    }
  }
  // R^T g, as Eigen's product.
  const double g0 = lane0(g_xy), g1 = lane1(g_xy);
  const V2 gh_xy = (pair(rt_xy_[0]) * broadcast0(g_xy) + pair(rt_xy_[1]) * broadcast1(g_xy)) +
                   pair(rt_xy_[2]) * splat(g_z);
  const double gh_z = (rotation_(0, 2) * g0 + rotation_(1, 2) * g1) + rotation_(2, 2) * g_z;
  // a and g as Eigen vectors stored from the lanes (built from lane0 and lane1, GCC 12 takes the
  // lanes apart and packs them again).
  Eigen::Vector3d a, g;
  calib::lanes::store(a.data(), a_xy);
  a(2) = a_z;
  calib::lanes::store(g.data(), g_xy);
  g(2) = g_z;

  const double dt_s = have_last_ ? (now_us - last_us_) * 1e-6 : 0.01;
  last_us_ = now_us;
  have_last_ = true;
  // (now - last) 1e-6 is finite (|int64| < 2^63), so dt_s > 0 ? dt_s : 1e-6 is finite and > 0.
  stillness_.update_valid_dt(a, dt_s > 0 ? dt_s : 1e-6);

  // The angles as (pitch, roll) lanes, from here on each lane the scalar operation.
  V2 tilt_deg;
  calib::Tilt tilt;
  if (mode_ == calib::AngleMode::full) {
    tilt = full_.update(g, tilt_deg);
  } else {
    const Eigen::Vector3d g_copy = g;  // g itself stays in registers
    tilt = calib::compute_tilt(g_copy, mode_);
    tilt_deg = make(tilt.pitch_deg, tilt.roll_deg);
  }
  // The sign (a product by +-1), the offsets, then the wrap or the clamp.
  const V2 raw = pair(sign_xy_) * tilt_deg;
  V2 deg = raw + pair(offset_deg_xy_);
  if (mode_ == calib::AngleMode::horizon) {
    // std::clamp(v, -90, 90) = v < -90 ? -90 : (90 < v ? 90 : v), NaN and -0 included: maxpd's
    // (-90 > v ? -90 : v), then minpd's (90 < t ? 90 : t).
    deg =
        calib::lanes::min(constant<bits(90.0)>(), calib::lanes::max(constant<bits(-90.0)>(), deg));
  } else if (!calib::lanes::all((deg > constant<bits(-180.0)>()) &
                                (deg <= constant<bits(180.0)>()))) [[unlikely]] {
    deg = make(wrap180(lane0(deg)), wrap180(lane1(deg)));  // in range: wrap180 returns it as is
  }
  const std::uint8_t alarm_bits = tilt.valid ? alarm_.update(deg, now_us) : alarm_.bits();

  // Every field written after the last call: the default initialisation's stores are dead.
  Outputs out;
  calib::lanes::store_lanes(&out.pitch_deg, &out.roll_deg, deg);
  calib::lanes::store_lanes(&out.pitch_raw_deg, &out.roll_raw_deg, raw);
  calib::lanes::store(out.accel_g.data(), g_xy);
  out.accel_g(2) = g_z;
  calib::lanes::store(out.accel_housing_g.data(), gh_xy);
  out.accel_housing_g(2) = gh_z;
  out.temperature_c = sample.temperature_c;  // none is sent as "not available", never made up
  out.alarm_bits = alarm_bits;
  // Against what was last published: an alarm cleared by a configuration change is a change.
  out.alarm_changed = alarm_bits != published_alarm_bits_;
  published_alarm_bits_ = alarm_bits;
  out.inverted = tilt.inverted;
  out.motion = !stillness_.still();
  out.valid = tilt.valid;
  out.sample_counter = counter_++;
  return out;
}

}  // namespace inclino::device
