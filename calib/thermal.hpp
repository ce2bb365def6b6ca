// Temperature compensation of the raw readings to the calibration temperature.
//
// Per raw axis i, with dT = T - reference_temperature_c:
//   raw_i(T) = (1 + gain_per_c_i * dT) * raw_ref_i + offset_lsb_per_c_i * dT
//   raw_ref_i = (raw_i - offset_lsb_per_c_i * dT) / (1 + gain_per_c_i * dT)
// and the AN4508 X calibrated at reference_temperature_c applies to raw_ref.
//
// Fit from two calibrations (row vectors, out = raw A + b, A the top 3x3 of X, b its last row;
// raw2 = raw1 D + c with D = diag(1 + k dT), c = o dT): X2 maps raw2 as X1 maps raw1, so
//   A2 = D^-1 A1,  b2 = b1 - c A2   =>   D^-1 = A2 A1^-1 (its diagonal),  c = (b1 - b2) A2^-1.
// The off-diagonal of A2 A1^-1 is what this per-axis model cannot hold (docs/thermal.md).
#pragma once

#include <Eigen/Core>
#include <string>

#include "calib/model.hpp"

namespace inclino::calib {

struct ThermalModel {
  double reference_temperature_c = 25.0;
  Eigen::Vector3d offset_lsb_per_c = Eigen::Vector3d::Zero();  // LSB per degC, per raw axis
  Eigen::Vector3d gain_per_c = Eigen::Vector3d::Zero();        // fraction per degC: 1e-4 = 0.01 %
  // True when any slope is non-zero.
  bool active() const;
};

// Limits of fit_thermal.
// Temperatures closer than this give slopes dominated by calibration noise.
inline constexpr double kMinThermalSpanC = 10.0;
// 5 mg/degC at the nominal 1 mg/LSB: ten times the LIS3DH TCOff figure (+-0.5 mg/degC).
inline constexpr double kMaxOffsetLsbPerC = 5.0;
// 0.1 %/degC: ten times the LIS3DH TCSo figure (+-0.01 %/degC).
inline constexpr double kMaxGainPerC = 1e-3;
// Largest |off-diagonal| of A2 A1^-1: tan(0.02 deg) = 3.5e-4, the accuracy goal, which a
// real cross term that large would by itself use up at T2. Calibration noise alone gives each
// entry sigma / sqrt(n) (sigma the per-sample noise in g, n samples per face): 7e-5 with 5 s faces
// at 100 Hz, so the limit is 5 of those (3.9 with 3 s faces; docs/thermal.md).
inline constexpr double kMaxThermalCrossTerm = 3.5e-4;

// raw_ref of one raw sample (LSB) read at temperature_c (the equation above).
Eigen::Vector3d compensate(const ThermalModel& m, const Eigen::Vector3d& raw_lsb,
                           double temperature_c);

struct ThermalFit {
  bool ok = false;
  ThermalModel model;  // reference_temperature_c = t1_c; slopes when ok
  std::string reason;  // why not ok
  // Largest |off-diagonal| of A2 A1^-1, the part the per-axis model cannot hold: a quality figure.
  double cross_term = 0;
};

// Fits the slopes from X1 calibrated at t1_c (the reference) and X2 at t2_c; refuses (ok false,
// reason) on |t2 - t1| < kMinThermalSpanC, non-finite input, singular A, slopes beyond the limits
// or a cross term beyond kMaxThermalCrossTerm.
ThermalFit fit_thermal(const Matrix43& X1, double t1_c, const Matrix43& X2, double t2_c);

}  // namespace inclino::calib
