// Mounting orientation end to end: a simulated part fitted in the housing with each
// of the 48 mappings, calibrated on the six housing faces (solved in sensor axes), then read by
// the device pipeline, which must report the housing's tilt.
//
//   g_sensor = M^T g_housing                    (the part feels the housing's gravity through M)
//   a_body   = R * M * ([raw 1] X)              (device/sensor/pipeline.hpp; R identity unless taught)
//
// Housing orientations come from the rig of SPEC section 8, g = (-sin p, sin r, sqrt(1 - ..)):
// horizon mode reads pitch0 = atan2(sin p, hypot(sin r, gz)) = atan2(sin p, cos p) = p, and
// roll0 = r likewise, so the expected angles are the rig angles themselves.
//
// Accuracy bound, kBoundDeg = 0.05 deg, from the error budget of one reading:
// - calibration: bench-calib_accuracy gives median 0.0034 deg, p99 0.01 deg with 5 s (500
//   sample) faces; the error scales as 1/sqrt(n), so 3 s faces give p99 0.01 * sqrt(5/3) = 0.013.
// - evaluation noise: 220 ug/sqrt(Hz) * sqrt(50 Hz) = 1.56 mg per axis and sample, 0.089 deg of
//   angle; the mean of kEvalSamples = 400 samples leaves 0.0045 deg (1 sigma), at most about
//   3.5 sigma = 0.016 deg over the 48 * 20 * 2 angles compared.
// - quantization: 1 LSB steps dithered by 1.56 LSB of noise average out (bias << 0.001 deg).
// - float32 parameters: relative rounding 6e-8 of X, below 1e-5 deg.
// Sum of the worst cases about 0.03 deg; 0.05 deg leaves margin without hiding a wrong mapping
// (a wrong mapping turns or reflects the reading by 90 or 180 deg).
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Geometry>
#include <cstdint>
#include <numbers>
#include <string>

#include "calib/decompose.hpp"
#include "calib/mounting.hpp"
#include "calib/solve.hpp"
#include "calib/validate.hpp"
#include "device/config/config.hpp"
#include "device/sensor/pipeline.hpp"
#include "sim/random.hpp"
#include "sim/rig.hpp"
#include "sim/sensor.hpp"

namespace inclino::device {
namespace {

constexpr int kFaceSamples = 300;  // 3 s per face at 100 Hz
constexpr int kEvalSamples = 400;  // samples averaged per evaluated orientation
constexpr int kOrientations = 20;
constexpr double kBoundDeg = 0.05;  // see the budget at the top
constexpr double kRad = std::numbers::pi / 180.0;

std::uint64_t seed_of(int code) {
  return 4200 + static_cast<std::uint64_t>(code);
}

// Six-face capture of `sensor` mounted with `code`: each housing face p in turn, the part
// feeling M^T target(p); labelled with sensor_face (what the gateway does) or, when
// `label_in_housing_axes`, with p itself (a capture that ignores the mapping).
calib::Capture capture_mounted(sim::SimSensor& sensor, int code, bool label_in_housing_axes) {
  const Eigen::Matrix3d M = calib::mapping_matrix(code);
  calib::Capture capture;
  std::uint64_t index = 0;
  for (const calib::Position p : calib::kAllPositions) {
    sensor.set_gravity(M.transpose() * calib::position_target_g(p));
    const calib::Position label = label_in_housing_axes ? p : calib::sensor_face(code, p);
    for (int k = 0; k < kFaceSamples; ++k) capture.add(label, sensor.sample_lsb(index++));
  }
  return capture;
}

std::string findings_text(const calib::Verdict& v) {
  std::string text;
  for (const auto& f : v.findings) text += "\n  " + f.detail;
  return text;
}

bool has_reason(const calib::Verdict& v, calib::Reason r) {
  for (const auto& f : v.findings)
    if (f.reason == r) return true;
  return false;
}

DeviceConfig config_for(const calib::Matrix43& X, int code) {
  DeviceConfig c;
  const calib::Params12 params = calib::to_params(X);
  for (std::size_t i = 0; i < params.size(); ++i) c.calibration[i] = static_cast<float>(params[i]);
  c.user_calibration = true;
  c.mounting.mapping = static_cast<std::uint8_t>(code);
  c.filter_window = 1;
  c.angle_mode = static_cast<std::uint8_t>(calib::AngleMode::horizon);
  return c;
}

struct Reading {
  double pitch_deg = 0, roll_deg = 0;
  Eigen::Vector3d housing_g = Eigen::Vector3d::Zero();  // mean of Outputs::accel_housing_g
};

// The mean pipeline output over kEvalSamples noisy samples of `sensor` feeling M^T g_housing,
// from sample index `first` (away from the capture's indices: independent noise).
Reading read_mean(Pipeline& pipeline, sim::SimSensor& sensor, int code,
                  const Eigen::Vector3d& g_housing, std::uint64_t first) {
  sensor.set_gravity(calib::mapping_matrix(code).transpose() * g_housing);
  Reading mean;
  for (int k = 0; k < kEvalSamples; ++k) {
    const auto raw = sensor.sample_raw(first + static_cast<std::uint64_t>(k));
    RawSample s;
    s.ax = raw[0];
    s.ay = raw[1];
    s.az = raw[2];
    const Outputs out = pipeline.process(s, k * 10'000);
    EXPECT_TRUE(out.valid);
    mean.pitch_deg += out.pitch_deg / kEvalSamples;
    mean.roll_deg += out.roll_deg / kEvalSamples;
    mean.housing_g += out.accel_housing_g / kEvalSamples;
  }
  return mean;
}

// Every mapping: the capture labelled in sensor axes is accepted, and the device configured
// with its X and the mapping reads the housing's pitch and roll at 20 random orientations.
TEST(MountingCalibration, EachOfThe48MappingsCalibratesAndReadsTheHousingTilt) {
  for (int code = 0; code < calib::kMappingCount; ++code) {
    SCOPED_TRACE("mapping " + std::to_string(code) + " " + calib::mapping_name(code));
    sim::SimSensor sensor = sim::SimSensor::from_seed(seed_of(code));
    const calib::Capture capture = capture_mounted(sensor, code, false);
    const calib::Solution solution = calib::solve(capture);
    const calib::Verdict verdict = calib::assess(capture, solution);
    ASSERT_TRUE(verdict.fit()) << findings_text(verdict);

    Pipeline pipeline;
    pipeline.configure(config_for(solution.fit.X, code));
    ASSERT_EQ(pipeline.effective_mapping(), code);
    int done = 0;
    for (std::uint64_t k = 0; done < kOrientations; ++k) {
      const double pitch = 60 * sim::uniform_pm1(seed_of(code), 7, k);
      const double roll = 60 * sim::uniform_pm1(seed_of(code), 8, k);
      const auto g = sim::rig_gravity(pitch, roll);
      if (!g) continue;  // sin^2 p + sin^2 r > 1: no such orientation
      const Reading r = read_mean(pipeline, sensor, code, *g,
                                  1'000'000 + static_cast<std::uint64_t>(done) * kEvalSamples);
      EXPECT_NEAR(r.pitch_deg, pitch, kBoundDeg) << "roll " << roll;
      EXPECT_NEAR(r.roll_deg, roll, kBoundDeg) << "pitch " << pitch;
      ++done;
    }
  }
}

// A mapping other than the identity, ignored, moves at least one sensitive direction by 90 or
// 180 deg; the part's own cross axis (at most 2 % per entry: atan(0.02 sqrt 2) = 1.6 deg) keeps
// it above this.
constexpr double kWrongAxisDeg = 85.0;

// The largest axis misalignment of the solved X, in degrees.
double worst_misalignment_deg(const calib::Solution& solution) {
  const auto d = calib::decompose(solution.fit.X);
  return d ? d->misalignment_deg.maxCoeff() : 0.0;
}

// A reflection (det M = -1) labelled in housing axes, as if the mapping were the identity:
// no rotation or misalignment can absorb it, and assess refuses the capture. The fit itself is
// exact (the linear model takes any gain matrix, reversed axis included), so the refusal comes
// from validate(): the reversed axis's sensitive direction is 180 deg (or, permuted, 90 deg)
// from its body axis, beyond the 5 deg misalignment limit.
TEST(MountingCalibration, ReflectionLabelledInHousingAxesIsRefused) {
  int reflections = 0;
  for (int code = 0; code < calib::kMappingCount; ++code) {
    if (calib::mapping_is_rotation(code)) continue;
    ++reflections;
    SCOPED_TRACE("mapping " + std::to_string(code) + " " + calib::mapping_name(code));
    sim::SimSensor sensor = sim::SimSensor::from_seed(seed_of(code));
    const calib::Capture capture = capture_mounted(sensor, code, true);
    const calib::Solution solution = calib::solve(capture);
    const calib::Verdict verdict = calib::assess(capture, solution);
    EXPECT_FALSE(verdict.fit());
    EXPECT_TRUE(has_reason(verdict, calib::Reason::misalignment_implausible))
        << findings_text(verdict);
    EXPECT_GE(worst_misalignment_deg(solution), kWrongAxisDeg);
  }
  EXPECT_EQ(reflections, 24);
}

// The 23 rotations other than the identity, labelled in housing axes: the solve absorbs the
// rotation into X's gain block as if it were a misalignment of the sensor's axes, 90 deg (a
// quarter turn) or 180 deg (a half turn) on at least one axis, far beyond the 5 deg limit, so
// assess refuses it as misalignment_implausible. Without the mapping the capture of a rotated
// part is refused, never silently turned into a calibration that reads rotated angles.
TEST(MountingCalibration, RotationLabelledInHousingAxesIsRefusedAsMisalignment) {
  int rotations = 0;
  for (int code = 1; code < calib::kMappingCount; ++code) {
    if (!calib::mapping_is_rotation(code)) continue;
    ++rotations;
    SCOPED_TRACE("mapping " + std::to_string(code) + " " + calib::mapping_name(code));
    sim::SimSensor sensor = sim::SimSensor::from_seed(seed_of(code));
    const calib::Capture capture = capture_mounted(sensor, code, true);
    const calib::Solution solution = calib::solve(capture);
    const calib::Verdict verdict = calib::assess(capture, solution);
    EXPECT_FALSE(verdict.fit());
    EXPECT_TRUE(has_reason(verdict, calib::Reason::misalignment_implausible))
        << findings_text(verdict);
    EXPECT_GE(worst_misalignment_deg(solution), kWrongAxisDeg);
  }
  EXPECT_EQ(rotations, 23);
}

// Level teach on top of a mapping. Code 13: permutation index 1 (xzy), sign bits 0b101, so
// housing X = sensor -x, Y = +z, Z = -y ("-x+z-y", a reflection: the part on its side with one
// axis reversed). The housing sits rolled 7 deg about its X axis, g_h = (0, sin 7, cos 7).
// level_teach gives the smallest rotation taking g_h to +Z: about +X by 7 deg,
//   Rx = [1 0 0; 0 c -s; 0 s c]   (c = cos 7, s = sin 7),  Rx g_h = (0, 0, 1): reads (0, 0).
// Then, by hand (C = cos 10, S = sin 10, Ry = [C 0 S; 0 1 0; -S 0 C]):
// - a 10 deg pitch about the housing's own Y axis: g_h' = Ry^T g_h = (-S c, s, C c), and the
//   body reads Rx g_h' = (-S c, s c (1 - C), s^2 + C c^2): pitch asin(S c) = 9.9247 deg, roll
//   asin(s c (1 - C)) = 0.1053 deg (the housing's Y axis is 7 deg off the levelled body's);
// - a 10 deg pitch about the levelled body's Y axis (Rx^T e_y in housing axes): the body
//   reads Ry^T e_z = (-S, 0, C), pitch 10, roll 0; in housing axes g_h'' = Rx^T (-S, 0, C).
TEST(MountingCalibration, LevelTeachOnTopOfAMappingZerosAndKeepsPitch) {
  constexpr int kCode = 13;
  ASSERT_EQ(calib::mapping_name(kCode), "-x+z-y");
  sim::SimSensor sensor = sim::SimSensor::from_seed(seed_of(kCode));
  const calib::Capture capture = capture_mounted(sensor, kCode, false);
  const calib::Solution solution = calib::solve(capture);
  const calib::Verdict verdict = calib::assess(capture, solution);
  ASSERT_TRUE(verdict.fit()) << findings_text(verdict);
  DeviceConfig config = config_for(solution.fit.X, kCode);

  const double c = std::cos(7 * kRad), s = std::sin(7 * kRad);
  const double C = std::cos(10 * kRad), S = std::sin(10 * kRad);
  const Eigen::Vector3d g_taught(0, s, c);
  Pipeline pipeline;
  pipeline.configure(config);
  const Reading before = read_mean(pipeline, sensor, kCode, g_taught, 2'000'000);
  EXPECT_NEAR(before.roll_deg, 7, kBoundDeg);  // untaught: the housing's own tilt
  const auto R = calib::level_teach(before.housing_g);
  ASSERT_TRUE(R);
  config.mounting.rotation_urad = rotation_urad(*R);
  pipeline.configure(config);

  const Reading at_teach = read_mean(pipeline, sensor, kCode, g_taught, 3'000'000);
  EXPECT_NEAR(at_teach.pitch_deg, 0, kBoundDeg);
  EXPECT_NEAR(at_teach.roll_deg, 0, kBoundDeg);

  const Reading housing_pitch =
      read_mean(pipeline, sensor, kCode, Eigen::Vector3d(-S * c, s, C * c), 4'000'000);
  EXPECT_NEAR(housing_pitch.pitch_deg, 9.9247, kBoundDeg);
  EXPECT_NEAR(housing_pitch.roll_deg, 0.1053, kBoundDeg);

  Eigen::Matrix3d Rx;
  Rx << 1, 0, 0, 0, c, -s, 0, s, c;
  const Reading body_pitch =
      read_mean(pipeline, sensor, kCode, Rx.transpose() * Eigen::Vector3d(-S, 0, C), 5'000'000);
  EXPECT_NEAR(body_pitch.pitch_deg, 10, kBoundDeg);
  EXPECT_NEAR(body_pitch.roll_deg, 0, kBoundDeg);
}

}  // namespace
}  // namespace inclino::device
