// The simulated LIS3DH-class accelerometer of SPEC section 8 (+-2 g, 12 bit, 1 mg/LSB nominal,
// 100 Hz ODR). Pure: no clock, no I/O, no hidden state; a sample is a function of the drawn
// device, the true orientation, the temperature and the sample index.
//
// Sensor model, raw in LSB, g the true gravity direction in body axes (in g), T in degC:
//   raw = round( K(T) g + b(T) + n ),  K(T) = diag(s(T)) M,  b(T) = s(T) .* offset_mg(T) / 1000
//   s_i = nominal * (1 + sensitivity_error_i)        (LSB/g at the reference temperature)
//   s_i(T) = s_i * (1 + sensitivity_drift_per_c_i * (T - reference_temperature_c))   (TCSo)
//   row i of M = normalize(e_i + cross_axis row i)    (sensitive direction of raw axis i)
//   offset_mg(T) = offset_mg + offset_drift_mg_per_c * (T - reference_temperature_c)   (TCOff)
//   n_i ~ N(0, (noise density * sqrt(ODR / 2) * s_i(T))^2), white over the Nyquist band
// so the exact calibration at T is X = calib::compose(M, s(T), b(T)) (see calib/decompose.hpp).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "calib/model.hpp"

namespace inclino::sim {

// One device's errors, as drawn from a seed. Plain data; the device prints it as JSON.
struct SensorErrors {
  Eigen::Vector3d offset_mg = Eigen::Vector3d::Zero();          // zero-g offset at reference T
  Eigen::Vector3d sensitivity_error = Eigen::Vector3d::Zero();  // fraction: 0.03 = +3 %
  Eigen::Matrix3d cross_axis = Eigen::Matrix3d::Zero();         // off-diagonal fractions
  Eigen::Vector3d offset_drift_mg_per_c = Eigen::Vector3d::Zero();
  Eigen::Vector3d sensitivity_drift_per_c =
      Eigen::Vector3d::Zero();  // fraction/degC: 1e-4 = 0.01 %
  double reference_temperature_c = 25.0;
};

struct SimConfig {
  double odr_hz = 100.0;
  double noise_ug_per_sqrt_hz = 220.0;  // 0: noise-free
  double nominal_lsb_per_g = calib::kNominalLsbPerG;
  int bits = 12;         // output range [-2^(bits-1), 2^(bits-1) - 1] LSB
  bool quantize = true;  // false: sample_lsb() returns unrounded, unclipped values
  // Draw limits: each error is uniform within +-limit.
  double max_offset_mg = 60.0;
  double max_sensitivity_error = 0.05;
  double max_cross_axis = 0.02;
  double max_offset_drift_mg_per_c = 0.0;  // 0: no temperature drift (e.g. 0.5 to enable)
  // 0: no sensitivity drift; 1e-4 (0.01 %/degC) is the LIS3DH TCSo figure.
  double max_sensitivity_drift_per_c = 0.0;
};

// Draws one device's errors reproducibly from a seed (same seed, same device, any platform).
SensorErrors draw_errors(std::uint64_t seed, const SimConfig& config = {});

// The drawn errors as (name, value) pairs, e.g. ("offset_x_mg", 12.3), ("cross_xy_pct", -0.4).
std::vector<std::pair<std::string, double>> error_fields(const SensorErrors& errors);

class SimSensor {
 public:
  SimSensor(const SensorErrors& errors, std::uint64_t noise_seed, const SimConfig& config = {});
  // The device of `seed` (draw_errors(seed)) with noise derived from the same seed.
  static SimSensor from_seed(std::uint64_t seed, const SimConfig& config = {});

  // Sets the true orientation from rig angles (full-mode degrees, SPEC section 8); false and
  // unchanged when sin^2 p + sin^2 r > 1.
  bool set_rig(double pitch_deg, double roll_deg);
  // Sets the true acceleration in body axes directly, in g (any magnitude: free fall, shocks).
  void set_gravity(const Eigen::Vector3d& g_body);
  void set_temperature_c(double temperature_c) { temperature_c_ = temperature_c; }

  const Eigen::Vector3d& gravity_g() const { return gravity_g_; }
  double temperature_c() const { return temperature_c_; }
  const SensorErrors& errors() const { return errors_; }
  const SimConfig& config() const { return config_; }

  // RMS noise per axis and sample in g.
  double noise_rms_g() const;
  // The reading without noise and quantization, LSB.
  Eigen::Vector3d ideal_lsb() const;
  // Sample number `index`: noisy; rounded and clipped unless config.quantize is false.
  Eigen::Vector3d sample_lsb(std::uint64_t index) const;
  // Sample number `index` as the part's output registers: always rounded and clipped.
  std::array<std::int16_t, 3> sample_raw(std::uint64_t index) const;

  // The X that maps this device's noise-free readings exactly onto the true gravity, at the
  // current temperature.
  calib::Matrix43 exact_calibration() const;

 private:
  Eigen::Vector3d offset_now_mg() const;
  Eigen::Vector3d sensitivity_now() const;  // s(T), LSB per g
  Eigen::Matrix3d K_now() const;            // K(T) = diag(s(T)) M, LSB per g
  Eigen::Vector3d noisy_lsb(std::uint64_t index) const;
  Eigen::Vector3d quantized(const Eigen::Vector3d& v) const;

  SensorErrors errors_;
  std::uint64_t noise_seed_;
  SimConfig config_;
  Eigen::Matrix3d M_;            // unit rows: sensitive directions
  Eigen::Vector3d sensitivity_;  // LSB per g at the reference temperature
  Eigen::Vector3d gravity_g_{0.0, 0.0, 1.0};
  double temperature_c_ = 25.0;
};

}  // namespace inclino::sim
