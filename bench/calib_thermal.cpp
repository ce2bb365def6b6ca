// bench-calib_thermal: accuracy of the two-temperature compensation (calib/thermal).
//
// For each of 100 devices drawn with offset drift within +-0.5 mg/degC and sensitivity drift
// within +-0.01 %/degC (the LIS3DH TCOff and TCSo figures of the issue): the six positions of
// AN4508 Table 1 captured for 5 s at 100 Hz (noisy, quantized) and solved at 25 degC (X1) and at
// 60 degC (X2), then fit_thermal. At -20, 0, 25, 40 and 60 degC, 1000 random orientations with
// |pitch|, |roll| <= 80 deg; the angle error is max(|d pitch|, |d roll|) in horizon mode on the
// noise-free reading, through X1 alone (without) and compensated then through X1 (with).
// Prints markdown tables; run: build/bin/bench-calib_thermal
#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <map>
#include <vector>

#include "bench/bench_stats.hpp"
#include "calib/angles.hpp"
#include "calib/capture.hpp"
#include "calib/model.hpp"
#include "calib/solve.hpp"
#include "calib/thermal.hpp"
#include "sim/random.hpp"
#include "sim/sensor.hpp"

namespace {

using namespace inclino;
using Clock = std::chrono::steady_clock;

constexpr int kDevices = 100;
constexpr int kOrientations = 1000;
constexpr int kCaptureSamples = 500;  // 5 s at 100 Hz per position
constexpr double kMaxAngleDeg = 80.0;
constexpr double kT1 = 25.0, kT2 = 60.0;
constexpr double kTemperaturesC[] = {-20.0, 0.0, 25.0, 40.0, 60.0};
constexpr std::uint64_t kSeedBase = 20261217;

using bench::Stats;
using bench::stats_of;

calib::Matrix43 calibrate_at(sim::SimSensor& s, double t_c, std::uint64_t& index) {
  s.set_temperature_c(t_c);
  calib::Capture capture;
  for (calib::Position p : calib::kAllPositions) {
    s.set_gravity(calib::position_target_g(p));
    for (int k = 0; k < kCaptureSamples; ++k) capture.add(p, s.sample_lsb(index++));
  }
  return calib::solve(capture).fit.X;
}

double angle_error_deg(const calib::Matrix43& X, const Eigen::Vector3d& raw_lsb,
                       const calib::Tilt& truth) {
  const calib::Tilt t = calib::compute_tilt(calib::apply(X, raw_lsb), calib::AngleMode::horizon);
  return std::max(std::fabs(calib::angle_diff_deg(t.pitch_deg, truth.pitch_deg)),
                  std::fabs(calib::angle_diff_deg(t.roll_deg, truth.roll_deg)));
}

}  // namespace

int main() {
  const auto t_start = Clock::now();
  sim::SimConfig config;
  config.max_offset_drift_mg_per_c = 0.5;
  config.max_sensitivity_drift_per_c = 1e-4;

  std::map<double, std::vector<double>> without, with;  // per temperature
  std::vector<double> all_without, all_with, cross_terms, offset_slope_err_mg, gain_slope_err_ppm;
  int refused = 0;
  std::string first_reason;
  for (int d = 0; d < kDevices; ++d) {
    const std::uint64_t seed = kSeedBase + static_cast<std::uint64_t>(d);
    sim::SimSensor sensor = sim::SimSensor::from_seed(seed, config);
    std::uint64_t index = 0;
    const calib::Matrix43 X1 = calibrate_at(sensor, kT1, index);
    const calib::Matrix43 X2 = calibrate_at(sensor, kT2, index);
    const calib::ThermalFit fit = calib::fit_thermal(X1, kT1, X2, kT2);
    if (!fit.ok) {
      if (refused++ == 0) first_reason = fit.reason;
    } else {
      cross_terms.push_back(fit.cross_term);
      // The simulator's slopes: k = sensitivity drift exactly, o = the secant over 25..60 degC of
      // s(T) offset(T), (1 + kappa dT2) s delta / 1000 LSB/degC.
      const sim::SensorErrors& e = sensor.errors();
      for (int i = 0; i < 3; ++i) {
        const double s = config.nominal_lsb_per_g * (1.0 + e.sensitivity_error(i));
        const double o = (1.0 + e.sensitivity_drift_per_c(i) * (kT2 - kT1)) * s *
                         e.offset_drift_mg_per_c(i) / 1000.0;
        offset_slope_err_mg.push_back(std::fabs(fit.model.offset_lsb_per_c(i) - o) * 1000.0 / s);
        gain_slope_err_ppm.push_back(
            1e6 * std::fabs(fit.model.gain_per_c(i) - e.sensitivity_drift_per_c(i)));
      }
    }
    for (std::size_t ti = 0; ti < std::size(kTemperaturesC); ++ti) {
      const double t = kTemperaturesC[ti];
      sensor.set_temperature_c(t);
      int done = 0;
      for (std::uint64_t k = 0; done < kOrientations; ++k) {
        const double pitch = kMaxAngleDeg * sim::uniform_pm1(seed, 200 + 2 * ti, k);
        const double roll = kMaxAngleDeg * sim::uniform_pm1(seed, 201 + 2 * ti, k);
        if (!sensor.set_rig(pitch, roll)) continue;  // outside the sphere
        ++done;
        const calib::Tilt truth =
            calib::compute_tilt(sensor.gravity_g(), calib::AngleMode::horizon);
        const Eigen::Vector3d raw = sensor.ideal_lsb();
        const double e0 = angle_error_deg(X1, raw, truth);
        const double e1 = angle_error_deg(X1, calib::compensate(fit.model, raw, t), truth);
        without[t].push_back(e0);
        with[t].push_back(e1);
        all_without.push_back(e0);
        all_with.push_back(e1);
      }
    }
  }
  const double run_s = std::chrono::duration<double>(Clock::now() - t_start).count();

  fmt::print(
      "Angle error max(|Δpitch|, |Δroll|), horizon mode, noise-free readings: {} devices × {} "
      "orientations per temperature (|pitch|, |roll| ≤ {}°); drift within ±{} mg/°C and ±{} "
      "%/°C; six positions × {} s at 100 Hz, calibrated at {} °C (X1) and {} °C\n\n",
      kDevices, kOrientations, kMaxAngleDeg, config.max_offset_drift_mg_per_c,
      100.0 * config.max_sensitivity_drift_per_c, kCaptureSamples / 100, kT1, kT2);
  fmt::print(
      "| temperature | median without | p99 without | median with | p99 with | max with "
      "|\n|---:|---:|---:|---:|---:|---:|\n");
  for (const double t : kTemperaturesC) {
    const Stats a = stats_of(without[t]), b = stats_of(with[t]);
    fmt::print("| {:.0f} °C | {:.4f}° | {:.4f}° | {:.4f}° | {:.4f}° | {:.4f}° |\n", t, a.median,
               a.p99, b.median, b.p99, b.max);
  }
  const Stats a = stats_of(all_without), b = stats_of(all_with);
  fmt::print("| -20..60 °C | {:.4f}° | {:.4f}° | {:.4f}° | {:.4f}° | {:.4f}° |\n", a.median, a.p99,
             b.median, b.p99, b.max);

  fmt::print("\n| fit | value |\n|---|---:|\n");
  fmt::print("| refused | {}/{}{} |\n", refused, kDevices,
             first_reason.empty() ? "" : " (first: " + first_reason + ")");
  if (!cross_terms.empty()) {
    const Stats c = stats_of(cross_terms), o = stats_of(offset_slope_err_mg),
                g = stats_of(gain_slope_err_ppm);
    fmt::print("| cross term median / max | {:.2e} / {:.2e} (limit {:.2e}) |\n", c.median, c.max,
               calib::kMaxThermalCrossTerm);
    fmt::print("| offset slope error median / max | {:.4f} / {:.4f} mg/°C |\n", o.median, o.max);
    fmt::print("| gain slope error median / max | {:.2f} / {:.2f} ppm/°C |\n", g.median, g.max);
  }
  fmt::print("| run time | {:.1f} s |\n", run_s);
  return 0;
}
