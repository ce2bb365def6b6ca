#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "calib/positions.hpp"
#include "sim/random.hpp"
#include "sim/rig.hpp"
#include "sim/sensor.hpp"

namespace inclino::sim {
namespace {

TEST(SimRig, SixPositionsAndRefusal) {
  for (calib::Position p : calib::kAllPositions) {
    const auto r = calib::position_rig_angles(p);
    const auto g = rig_gravity(r.pitch_deg, r.roll_deg);
    ASSERT_TRUE(g.has_value());
    EXPECT_LT((*g - calib::position_target_g(p)).norm(), 1e-12) << calib::position_name(p);
  }
  EXPECT_FALSE(rig_gravity(60.0, 60.0).has_value());  // 0.75 + 0.75 > 1
  EXPECT_FALSE(rig_gravity(NAN, 0.0).has_value());
  ASSERT_TRUE(rig_gravity(45.0, 45.0).has_value());  // exactly on the sphere
  EXPECT_NEAR(rig_gravity(45.0, 45.0)->z(), 0.0, 1e-7);
  const auto g = rig_gravity(120.0, 10.0);
  ASSERT_TRUE(g.has_value());
  EXPECT_LT(g->z(), 0.0);
  EXPECT_NEAR(g->norm(), 1.0, 1e-12);
  EXPECT_GT(rig_gravity(-60.0, 20.0)->z(), 0.0);
  EXPECT_LT(rig_gravity(10.0, -170.0)->z(), 0.0);
}

TEST(SimSensor, SetRigRefusesAndKeepsTheOrientation) {
  SimSensor s = SimSensor::from_seed(1);
  ASSERT_TRUE(s.set_rig(30.0, 0.0));
  const Eigen::Vector3d before = s.gravity_g();
  EXPECT_FALSE(s.set_rig(70.0, 70.0));
  EXPECT_EQ(s.gravity_g(), before);
}

TEST(SimSensor, DrawsAreReproducibleDistinctAndWithinLimits) {
  const SimConfig c;
  std::set<double> offsets;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    const SensorErrors e = draw_errors(seed, c);
    const SensorErrors again = draw_errors(seed, c);
    EXPECT_EQ(e.offset_mg, again.offset_mg);
    EXPECT_EQ(e.cross_axis, again.cross_axis);
    EXPECT_LE(e.offset_mg.cwiseAbs().maxCoeff(), 60.0);
    EXPECT_LE(e.sensitivity_error.cwiseAbs().maxCoeff(), 0.05);
    EXPECT_LE(e.cross_axis.cwiseAbs().maxCoeff(), 0.02);
    EXPECT_EQ(e.cross_axis.diagonal().norm(), 0.0);
    EXPECT_EQ(e.offset_drift_mg_per_c.norm(), 0.0);  // drift off by default
    offsets.insert(e.offset_mg.x());
  }
  EXPECT_EQ(offsets.size(), 200u);
  // The draws fill the range (not all tiny): some offsets beyond 50 mg.
  EXPECT_GT(*offsets.rbegin(), 50.0);
  EXPECT_LT(*offsets.begin(), -50.0);
  // Drift is drawn when enabled, without changing the other errors of the seed.
  SimConfig d;
  d.max_offset_drift_mg_per_c = 0.5;
  EXPECT_EQ(draw_errors(7, d).offset_mg, draw_errors(7, c).offset_mg);
  EXPECT_GT(draw_errors(7, d).offset_drift_mg_per_c.norm(), 0.0);
}

TEST(SimSensor, ExactCalibrationMapsIdealReadingsOntoGravity) {
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    SimSensor s = SimSensor::from_seed(seed);
    const calib::Matrix43 X = s.exact_calibration();
    for (std::uint64_t k = 0; k < 50; ++k) {
      const double p = 170.0 * uniform_pm1(seed, 9, k), r = 80.0 * uniform_pm1(seed, 10, k);
      if (!s.set_rig(p, r)) continue;
      EXPECT_LT((calib::apply(X, s.ideal_lsb()) - s.gravity_g()).norm(), 1e-12);
    }
    // And the errors are really there: factory parameters are off by tens of mg.
    s.set_gravity({0, 0, 1});
    EXPECT_GT((calib::apply(calib::factory_default(), s.ideal_lsb()) - s.gravity_g()).norm(), 1e-3);
  }
}

TEST(SimSensor, NoiseMatchesDensityAndSamplesArePure) {
  SimSensor s = SimSensor::from_seed(3);
  s.set_gravity({0, 0, 1});
  EXPECT_NEAR(s.noise_rms_g(), 220e-6 * std::sqrt(50.0), 1e-12);
  const int n = 20000;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d v = s.sample_lsb(static_cast<std::uint64_t>(k));
    for (int i = 0; i < 3; ++i) EXPECT_EQ(v(i), std::round(v(i)));
    sum += v;
    sum2 += v.cwiseProduct(v);
  }
  const Eigen::Vector3d mean = sum / n;
  const Eigen::Vector3d var = sum2 / n - mean.cwiseProduct(mean);
  const Eigen::Vector3d sens = 1000.0 * (Eigen::Vector3d::Ones() + s.errors().sensitivity_error);
  for (int i = 0; i < 3; ++i) {
    // noise (in LSB at the part's sensitivity) plus the quantization's 1/12 LSB^2
    const double expected = std::pow(s.noise_rms_g() * sens(i), 2) + 1.0 / 12.0;
    EXPECT_NEAR(var(i), expected, 0.05 * expected) << i;
    EXPECT_NEAR(mean(i), s.ideal_lsb()(i), 0.05);  // dithered by noise: unbiased
  }
  EXPECT_EQ(s.sample_lsb(12345), s.sample_lsb(12345));
  EXPECT_NE(s.sample_lsb(12345), s.sample_lsb(12346));
  const auto raw = s.sample_raw(12345);
  EXPECT_EQ(raw[2], static_cast<std::int16_t>(s.sample_lsb(12345).z()));
}

TEST(SimSensor, QuantizationClipsToTwelveBits) {
  SimSensor s = SimSensor::from_seed(4);
  s.set_gravity({0.0, 0.0, 3.0});  // beyond +-2 g
  EXPECT_EQ(s.sample_raw(0)[2], 2047);
  s.set_gravity({0.0, -3.0, 0.0});
  EXPECT_EQ(s.sample_raw(0)[1], -2048);
  SimConfig c;
  c.quantize = false;
  c.noise_ug_per_sqrt_hz = 0.0;
  SimSensor ideal(draw_errors(4, c), 0, c);
  ideal.set_gravity({0.0, 0.0, 3.0});
  EXPECT_GT(ideal.sample_lsb(0).z(), 2800.0);
  EXPECT_EQ(ideal.sample_lsb(0), ideal.ideal_lsb());
}

TEST(SimSensor, OffsetDriftsWithTemperature) {
  SimConfig c;
  c.max_offset_drift_mg_per_c = 0.5;
  SimSensor s = SimSensor::from_seed(5, c);
  s.set_gravity({0, 0, 1});
  const Eigen::Vector3d at25 = s.ideal_lsb();
  const calib::Matrix43 X25 = s.exact_calibration();
  s.set_temperature_c(65.0);
  const Eigen::Vector3d at65 = s.ideal_lsb();
  const Eigen::Vector3d sens = 1000.0 * (Eigen::Vector3d::Ones() + s.errors().sensitivity_error);
  const Eigen::Vector3d expected =
      40.0 * s.errors().offset_drift_mg_per_c.cwiseProduct(sens) / 1000;
  EXPECT_LT((at65 - at25 - expected).norm(), 1e-9);
  // The 25 C parameters are now off; the 65 C ones are exact.
  EXPECT_GT((calib::apply(X25, at65) - s.gravity_g()).norm(), 1e-3);
  EXPECT_LT((calib::apply(s.exact_calibration(), at65) - s.gravity_g()).norm(), 1e-12);
}

TEST(SimSensor, DevicesDrawnBeforeSensitivityDriftAreUnchanged) {
  // Values printed (%.17g) by the code of commit 112fa2e, before the sensitivity drift stream was
  // added: a device drawn with max_sensitivity_drift_per_c = 0 must be the same device.
  const SimConfig c;
  EXPECT_EQ(c.max_sensitivity_drift_per_c, 0.0);
  const SensorErrors e7 = draw_errors(7, c);
  EXPECT_EQ(e7.offset_mg.x(), -7.469279430671012);
  EXPECT_EQ(e7.offset_mg.z(), -49.265943389946102);
  EXPECT_EQ(e7.sensitivity_error.y(), -0.0084912927286814877);
  EXPECT_EQ(e7.cross_axis(0, 1), -0.017455436428306818);
  EXPECT_EQ(e7.sensitivity_drift_per_c.norm(), 0.0);
  const SensorErrors e42 = draw_errors(42, c);
  EXPECT_EQ(e42.offset_mg.y(), -19.233348534118335);
  EXPECT_EQ(e42.sensitivity_error.x(), -0.047453821324834611);
  EXPECT_EQ(e42.cross_axis(2, 1), 0.0067477976198345368);
  SimConfig d;
  d.max_offset_drift_mg_per_c = 0.5;
  EXPECT_EQ(draw_errors(42, d).offset_drift_mg_per_c.z(), 0.48916870130534174);
  // Noise and quantization of the same seed: sample 1000 flat.
  EXPECT_EQ(SimSensor::from_seed(7).sample_lsb(1000), Eigen::Vector3d(-27, 50, 957));
  EXPECT_EQ(SimSensor::from_seed(42).sample_lsb(1000), Eigen::Vector3d(22, -15, 1016));
  SimConfig q;
  q.quantize = false;
  const Eigen::Vector3d unq = SimSensor::from_seed(42, q).sample_lsb(1000);
  EXPECT_DOUBLE_EQ(unq.x(), 22.483935266020918);
  EXPECT_DOUBLE_EQ(unq.z(), 1015.5453387510577);
  // Offset drift at 60 degC: reading and exact X.
  SimSensor s = SimSensor::from_seed(42, d);
  s.set_temperature_c(60.0);
  ASSERT_TRUE(s.set_rig(20.0, -10.0));
  EXPECT_DOUBLE_EQ(s.ideal_lsb().x(), -287.71361362897977);
  EXPECT_DOUBLE_EQ(s.ideal_lsb().z(), 952.48282082004334);
  EXPECT_DOUBLE_EQ(s.exact_calibration()(0, 0), 0.0010501963021264527);
  EXPECT_DOUBLE_EQ(s.exact_calibration()(3, 2), -0.071275584213402771);
}

TEST(SimSensor, SensitivityDriftIsDrawnWithinLimitsWithoutChangingOtherErrors) {
  SimConfig c, d;
  d.max_sensitivity_drift_per_c = 1e-4;
  d.max_offset_drift_mg_per_c = 0.5;
  c.max_offset_drift_mg_per_c = 0.5;
  double largest = 0.0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    const SensorErrors a = draw_errors(seed, c), b = draw_errors(seed, d);
    EXPECT_EQ(a.offset_mg, b.offset_mg);
    EXPECT_EQ(a.sensitivity_error, b.sensitivity_error);
    EXPECT_EQ(a.cross_axis, b.cross_axis);
    EXPECT_EQ(a.offset_drift_mg_per_c, b.offset_drift_mg_per_c);
    EXPECT_EQ(a.sensitivity_drift_per_c.norm(), 0.0);
    EXPECT_LE(b.sensitivity_drift_per_c.cwiseAbs().maxCoeff(), 1e-4);
    largest = std::max(largest, b.sensitivity_drift_per_c.cwiseAbs().maxCoeff());
    // Its own stream: not a rescaled copy of the offset drift.
    EXPECT_NE(b.sensitivity_drift_per_c.x() / 1e-4, b.offset_drift_mg_per_c.x() / 0.5);
  }
  EXPECT_GT(largest, 0.9e-4);  // the draws fill the range
}

// A device with known errors, noise off, quantization off, at T = Tref + 40 degC.
SensorErrors known_device() {
  SensorErrors e;
  e.offset_mg = {10.0, -20.0, 30.0};
  e.sensitivity_error = {0.01, -0.02, 0.03};
  e.cross_axis(0, 2) = 0.02;  // raw x also sees 2 % of body z
  e.offset_drift_mg_per_c = {0.5, -0.25, 0.1};
  e.sensitivity_drift_per_c = {1e-4, -2e-4, 5e-5};
  return e;
}

TEST(SimSensor, ReadingAtTemperatureMatchesHandComputedModel) {
  SimConfig c;
  c.noise_ug_per_sqrt_hz = 0.0;
  c.quantize = false;
  SimSensor s(known_device(), 0, c);
  s.set_gravity({0.6, 0.0, 0.8});
  s.set_temperature_c(65.0);
  // s(T) = 1000 (1 + sens_err) (1 + drift 40): 1010 * 1.004, 980 * 0.992, 1030 * 1.002;
  // offset(T) = offset + drift * 40 = 30, -30, 34 mg; row 0 of M = (1, 0, 0.02) / sqrt(1.0004).
  const double sx = 1014.04, sy = 972.16, sz = 1032.06;
  const Eigen::Vector3d expected(sx * (0.6 + 0.02 * 0.8) / std::sqrt(1.0004) + sx * 0.030,
                                 sy * -0.030, sz * 0.8 + sz * 0.034);
  EXPECT_LT((s.sample_lsb(0) - expected).cwiseAbs().maxCoeff(), 1e-9);
  // The part's registers: the same reading rounded (654.94..., -29.16..., 860.74...).
  const auto raw = s.sample_raw(0);
  EXPECT_EQ(raw[0], 655);
  EXPECT_EQ(raw[1], -29);
  EXPECT_EQ(raw[2], 861);
  // At the reference temperature the drifts vanish: s = 1010, 980, 1030 and the offsets.
  s.set_temperature_c(25.0);
  const Eigen::Vector3d at_ref(1010.0 * (0.6 + 0.016) / std::sqrt(1.0004) + 1010.0 * 0.010,
                               980.0 * -0.020, 1030.0 * 0.8 + 1030.0 * 0.030);
  EXPECT_LT((s.ideal_lsb() - at_ref).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SimSensor, ExactCalibrationAndNoiseFollowSensitivityDrift) {
  SimConfig c;
  c.quantize = false;
  SimSensor s(known_device(), 9, c);
  s.set_gravity({0.0, 0.6, -0.8});
  const calib::Matrix43 X25 = s.exact_calibration();
  const Eigen::Vector3d noise25 = s.sample_lsb(17) - s.ideal_lsb();
  s.set_temperature_c(65.0);
  // X at the current temperature maps the reading exactly; the 25 degC X no longer does.
  EXPECT_LT((calib::apply(s.exact_calibration(), s.ideal_lsb()) - s.gravity_g()).norm(), 1e-12);
  EXPECT_GT((calib::apply(X25, s.ideal_lsb()) - s.gravity_g()).norm(), 1e-3);
  // Noise is specified in g, so in LSB it scales with s(T): by 1.004, 0.992, 1.002.
  const Eigen::Vector3d noise65 = s.sample_lsb(17) - s.ideal_lsb();
  const Eigen::Vector3d ratio = noise65.cwiseQuotient(noise25);
  EXPECT_NEAR(ratio.x(), 1.004, 1e-9);
  EXPECT_NEAR(ratio.y(), 0.992, 1e-9);
  EXPECT_NEAR(ratio.z(), 1.002, 1e-9);
}

TEST(SimSensor, ErrorFieldsNameEveryDrawnValue) {
  SimConfig c;
  c.max_sensitivity_drift_per_c = 1e-4;
  const SensorErrors e = draw_errors(6, c);
  const auto f = error_fields(e);
  EXPECT_EQ(f.size(), 3u + 3u + 6u + 3u + 3u + 1u);
  EXPECT_EQ(f[0].first, "offset_x_mg");
  EXPECT_DOUBLE_EQ(f[0].second, e.offset_mg.x());
  bool found = false;
  for (const auto& [k, v] : f)
    if (k == "cross_yz_pct") {
      found = true;
      EXPECT_DOUBLE_EQ(v, 100.0 * e.cross_axis(1, 2));
    }
  EXPECT_TRUE(found);
  found = false;
  for (const auto& [k, v] : f)
    if (k == "sensitivity_drift_z_ppm_per_c") {
      found = true;
      EXPECT_DOUBLE_EQ(v, 1e6 * e.sensitivity_drift_per_c.z());
      EXPECT_NE(v, 0.0);
    }
  EXPECT_TRUE(found);
  EXPECT_EQ(f.back().first, "reference_temperature_c");
}

TEST(SimRandom, UniformAndGaussianMoments) {
  double s1 = 0, s2 = 0, u1 = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const double g = gaussian(42, 0, static_cast<std::uint64_t>(i));
    s1 += g;
    s2 += g * g;
    const double u = uniform_pm1(42, 1, static_cast<std::uint64_t>(i));
    EXPECT_GE(u, -1.0);
    EXPECT_LT(u, 1.0);
    u1 += u;
  }
  EXPECT_NEAR(s1 / n, 0.0, 0.015);
  EXPECT_NEAR(s2 / n, 1.0, 0.015);
  EXPECT_NEAR(u1 / n, 0.0, 0.01);
}

}  // namespace
}  // namespace inclino::sim
