// The Tilt frames of the pipeline (calib::fast_atan2) against frames built from the
// same filtered acceleration with std::atan2 and the SPEC equations (angles.cpp header): on the
// benchmark's kind of input (a drawn sim part with its exact X, a taught 0.6 deg rotation, the rig
// sweeping pitch +-20 and roll +-8 deg, noise on) at windows 1, 10 and 100, 3 x 40 000 samples.
// Frames may differ only where the std::atan2 angle lies within 1.2e-13 deg of a rounding
// boundary (calib/fast_atan2.hpp); the count is printed (expected 0) and each one checked.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "calib/model.hpp"
#include "calib/mounting.hpp"
#include "calib/thermal.hpp"
#include "device/sensor/pipeline.hpp"
#include "protocol/frames.hpp"
#include "protocol/scaling.hpp"
#include "sim/sensor.hpp"

namespace {

using namespace inclino;

constexpr double kDeg = 180.0 / std::numbers::pi;

// The pre-issue-14 angle path for an upright reading in full mode: SPEC pitch0 / roll0 with
// std::atan2, sqrt of the sum of squares, the wrap, +0, CiA 410 sign and offset (none here).
double ref_pitch(const Eigen::Vector3d& a) {
  return std::atan2(-a.x(), std::sqrt(a.y() * a.y() + a.z() * a.z())) * kDeg + 0.0;
}
double ref_roll(const Eigen::Vector3d& a) {
  return std::atan2(a.y(), std::sqrt(a.x() * a.x() + a.z() * a.z())) * kDeg + 0.0;
}
// Distance of deg from the nearest odd multiple of 0.005 deg (where the 0.01 deg rounding flips).
double to_boundary_deg(double deg) {
  const double c = deg / 0.01;
  return std::fabs(c - std::floor(c) - 0.5) * 0.01;
}

TEST(PipelineFrames, TiltFramesMatchTheStdAtan2PathOnTheBenchInputs) {
  int compared = 0, differing = 0;
  double nearest_boundary_deg = 1.0;
  for (const int window : {1, 10, 100}) {
    sim::SimSensor sensor = sim::SimSensor::from_seed(42);
    device::DeviceConfig config;
    const calib::Params12 p = calib::to_params(sensor.exact_calibration());
    for (std::size_t i = 0; i < p.size(); ++i) config.calibration[i] = static_cast<float>(p[i]);
    config.mounting.rotation_urad = {8000, -6000, 3000};
    config.filter_window = static_cast<std::uint16_t>(window);
    config.angle_mode = 0;  // full
    device::Pipeline pipeline;
    pipeline.configure(config);
    constexpr int kSamples = 40'000;
    for (int i = 0; i < kSamples; ++i) {
      const double phase = 2 * std::numbers::pi * i / 4096.0;
      sensor.set_rig(20.0 * std::sin(phase), 8.0 * std::sin(3 * phase));
      const auto raw = sensor.sample_raw(static_cast<std::uint64_t>(i));
      const device::Outputs out =
          pipeline.process({raw[0], raw[1], raw[2], std::nullopt}, 10'000LL * (i + 1));
      ASSERT_TRUE(out.valid);
      ASSERT_GT(out.accel_g.z(), 0.0);  // upright: full mode is pitch0, roll0
      protocol::Tilt fast, ref;
      fast.pitch_deg = out.pitch_deg;
      fast.roll_deg = out.roll_deg;
      ref.pitch_deg = ref_pitch(out.accel_g);
      ref.roll_deg = ref_roll(out.accel_g);
      ++compared;
      nearest_boundary_deg = std::min(
          {nearest_boundary_deg, to_boundary_deg(ref.pitch_deg), to_boundary_deg(ref.roll_deg)});
      EXPECT_NEAR(out.pitch_deg, ref.pitch_deg, 1.2e-13);
      EXPECT_NEAR(out.roll_deg, ref.roll_deg, 1.2e-13);
      if (protocol::encode_tilt(1, fast) != protocol::encode_tilt(1, ref)) {
        ++differing;
        EXPECT_LE(std::min(to_boundary_deg(ref.pitch_deg), to_boundary_deg(ref.roll_deg)), 1.2e-13)
            << "sample " << i << " window " << window;
      }
    }
  }
  std::printf(
      "PipelineFrames: %d Tilt frames compared, %d differ; nearest angle to a 0.01 deg "
      "rounding boundary %.3g deg\n",
      compared, differing, nearest_boundary_deg);
  EXPECT_EQ(compared, 120'000);
}

}  // namespace

namespace {

// The mounting folded into X (Pipeline::fold_mount) against R (M ([r 1] X)) computed as the
// product chain of the pipeline's header, bit for bit, for all 48 mappings, thermal compensation
// on, window 1 (the output is the sample itself); the pipeline's own two-lane products
// (calib/lanes2.hpp) against Eigen's, bit for bit.
TEST(PipelineFrames, FoldedMountingIsBitForBitTheProductChain) {
  std::mt19937 rng(48);
  std::uniform_int_distribution<int> lsb(-2048, 2047);
  std::uniform_real_distribution<double> temp(-20.0, 70.0);
  sim::SimSensor sensor = sim::SimSensor::from_seed(7);
  for (int code = 0; code < 48; ++code) {
    device::DeviceConfig config;
    const calib::Params12 p = calib::to_params(sensor.exact_calibration());
    for (std::size_t i = 0; i < p.size(); ++i) config.calibration[i] = static_cast<float>(p[i]);
    config.mounting.mapping = static_cast<std::uint8_t>(code);
    config.mounting.rotation_urad = {8000, -6000, 3000};
    config.thermal.offset_ulsb_per_c = {120000, -80000, 45000};
    config.thermal.gain_ppb_per_c = {90000, -40000, 70000};
    config.filter_window = 1;
    device::Pipeline pipeline;
    pipeline.configure(config);
    const calib::Matrix43 X = device::config_X(config);
    const calib::ThermalModel thermal = device::config_thermal(config);
    const Eigen::Matrix3d M = calib::mapping_matrix(code), R = device::config_rotation(config);
    for (int i = 0; i < 200; ++i) {
      const device::RawSample s{lsb(rng), lsb(rng), lsb(rng), temp(rng)};
      const Eigen::Vector3d raw(s.ax, s.ay, s.az);
      const Eigen::Vector3d want =
          R * (M * calib::apply(X, calib::compensate(thermal, raw, *s.temperature_c)));
      const device::Outputs out = pipeline.process(s, 10'000LL * (i + 1));
      // And the housing reading (before R) as Eigen's R^T times it.
      const Eigen::Vector3d housing = R.transpose() * out.accel_g;
      for (int k = 0; k < 3; ++k) {
        ASSERT_EQ(out.accel_g(k) + 0.0, want(k) + 0.0) << "mapping " << code << " axis " << k;
        ASSERT_EQ(out.accel_housing_g(k), housing(k)) << "mapping " << code << " axis " << k;
      }
    }
  }
}

}  // namespace
