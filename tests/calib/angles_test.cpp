#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <bit>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <optional>
#include <vector>

#include "calib/angles.hpp"
#include "calib/positions.hpp"
#include "sim/random.hpp"
#include "sim/rig.hpp"

namespace inclino::calib {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;
constexpr double kTol = 1e-9;

// Reading of a part rotated by pitch about Yb (Xb rising) from flat: (-sin, 0, cos).
Eigen::Vector3d about_yb(double deg) {
  return {-std::sin(deg * kRad), 0.0, std::cos(deg * kRad)};
}
// Reading of a part rotated by roll about Xb (Yb going down) from flat: (0, sin, cos).
Eigen::Vector3d about_xb(double deg) {
  return {0.0, std::sin(deg * kRad), std::cos(deg * kRad)};
}

void expect_angles(const Tilt& t, double pitch, double roll, const char* what) {
  EXPECT_NEAR(angle_diff_deg(t.pitch_deg, pitch), 0.0, kTol) << what << " pitch " << t.pitch_deg;
  EXPECT_NEAR(angle_diff_deg(t.roll_deg, roll), 0.0, kTol) << what << " roll " << t.roll_deg;
  EXPECT_GT(t.pitch_deg, -180.0) << what;
  EXPECT_LE(t.pitch_deg, 180.0) << what;
  EXPECT_GT(t.roll_deg, -180.0) << what;
  EXPECT_LE(t.roll_deg, 180.0) << what;
}

TEST(CalibAngles, SixPositionsOfTable1InFullMode) {
  for (Position p : kAllPositions) {
    const Tilt t = compute_tilt(position_target_g(p), AngleMode::full);
    const RigAngles r = position_rig_angles(p);
    expect_angles(t, r.pitch_deg, r.roll_deg, std::string(position_name(p)).c_str());
    EXPECT_TRUE(t.valid);
    EXPECT_EQ(t.inverted, p == Position::z_up);
  }
  // Flat upside down reads exactly pitch 180, roll 0 (not -180).
  const Tilt up = compute_tilt({0.0, 0.0, -1.0}, AngleMode::full);
  EXPECT_EQ(up.pitch_deg, 180.0);
  EXPECT_EQ(up.roll_deg, 0.0);
  EXPECT_FALSE(std::signbit(up.roll_deg));
}

TEST(CalibAngles, SweepsAboutYbAndXbInFullMode) {
  for (double a : {0.0, 30.0, -30.0, 90.0, -90.0, 150.0, -150.0, 179.9, -179.9, -180.0, 180.0}) {
    const std::string what = "sweep " + std::to_string(a);
    const Tilt p = compute_tilt(about_yb(a), AngleMode::full);
    expect_angles(p, a, 0.0, ("pitch " + what).c_str());
    const Tilt r = compute_tilt(about_xb(a), AngleMode::full);
    expect_angles(r, 0.0, a, ("roll " + what).c_str());
  }
  EXPECT_DOUBLE_EQ(compute_tilt(about_yb(-180.0), AngleMode::full).pitch_deg, 180.0);
  EXPECT_NEAR(compute_tilt(about_yb(179.9), AngleMode::full).pitch_deg, 179.9, kTol);
  EXPECT_NEAR(compute_tilt(about_xb(-150.0), AngleMode::full).roll_deg, -150.0, kTol);
}

TEST(CalibAngles, HorizonModeStaysWithin90AndFlagsInverted) {
  const Tilt t = compute_tilt(about_yb(150.0), AngleMode::horizon);
  expect_angles(t, 30.0, 0.0, "horizon 150");
  EXPECT_TRUE(t.inverted);
  const Tilt u = compute_tilt(about_xb(-120.0), AngleMode::horizon);
  expect_angles(u, 0.0, -60.0, "horizon roll -120");
  EXPECT_TRUE(u.inverted);
  EXPECT_FALSE(compute_tilt(about_xb(60.0), AngleMode::horizon).inverted);
}

TEST(CalibAngles, EulerModeIsRxyz) {
  // roll = atan2(Ay, Az) spans +-180 even when the pitch is not zero.
  for (double roll : {-170.0, -100.0, -20.0, 0.0, 45.0, 135.0, 179.0}) {
    for (double pitch : {-80.0, -10.0, 0.0, 35.0, 80.0}) {
      // DT0058 Rxyz: gravity in body axes (-sin th, sin ph cos th, cos ph cos th).
      const Eigen::Vector3d a(-std::sin(pitch * kRad),
                              std::sin(roll * kRad) * std::cos(pitch * kRad),
                              std::cos(roll * kRad) * std::cos(pitch * kRad));
      expect_angles(compute_tilt(a, AngleMode::euler), pitch, roll, "euler");
    }
  }
  expect_angles(compute_tilt({0.0, 0.0, -1.0}, AngleMode::euler), 0.0, 180.0, "euler upside down");
  EXPECT_EQ(compute_tilt({0.0, -0.0, -1.0}, AngleMode::euler).roll_deg, 180.0);
}

TEST(CalibAngles, CombinedTiltsAgreeWithRotationMatrixReference) {
  // Random attitudes; the reference is the geometric definition: the reading is R' * down, with
  // R the body-to-world rotation (world z down); pitch = elevation of Xb, roll = depression of Yb.
  const Eigen::Vector3d down(0, 0, 1);
  int checked = 0;
  for (std::uint64_t k = 0; checked < 2000; ++k) {
    const Eigen::Quaterniond q(sim::gaussian(3, 1, k), sim::gaussian(3, 2, k),
                               sim::gaussian(3, 3, k), sim::gaussian(3, 4, k));
    const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
    const double pitch_ref = std::asin(-(R.col(0)).dot(down)) / kRad;
    const double roll_ref = std::asin((R.col(1)).dot(down)) / kRad;
    if (std::fabs(pitch_ref) > 80.0 || std::fabs(roll_ref) > 80.0) continue;
    ++checked;
    const Eigen::Vector3d a = R.transpose() * down;
    const Tilt h = compute_tilt(a, AngleMode::horizon);
    EXPECT_NEAR(h.pitch_deg, pitch_ref, kTol);
    EXPECT_NEAR(h.roll_deg, roll_ref, kTol);
    const Tilt f = compute_tilt(a, AngleMode::full);
    if (a.z() >= 0.0) {
      EXPECT_NEAR(f.pitch_deg, pitch_ref, kTol);
      EXPECT_NEAR(f.roll_deg, roll_ref, kTol);
    } else {  // the larger angle continues past 90
      const bool p_larger = std::fabs(pitch_ref) >= std::fabs(roll_ref);
      const double p = p_larger ? (pitch_ref >= 0 ? 180 - pitch_ref : -180 - pitch_ref) : pitch_ref;
      const double r = p_larger ? roll_ref : (roll_ref >= 0 ? 180 - roll_ref : -180 - roll_ref);
      EXPECT_NEAR(angle_diff_deg(f.pitch_deg, p), 0.0, kTol);
      EXPECT_NEAR(angle_diff_deg(f.roll_deg, r), 0.0, kTol);
    }
    // The rig of SPEC section 8 is the inverse of full mode for the pair full mode returns.
    const auto g = sim::rig_gravity(f.pitch_deg, f.roll_deg);
    ASSERT_TRUE(g.has_value());
    EXPECT_LT((*g - a).norm(), 1e-9);
  }
}

TEST(CalibAngles, MagnitudeFlagsAndNeverNaN) {
  const Tilt heavy = compute_tilt({0.0, 0.0, 1.5}, AngleMode::full);
  EXPECT_TRUE(heavy.magnitude_off);
  EXPECT_TRUE(heavy.valid);
  EXPECT_NEAR(heavy.magnitude_g, 1.5, 1e-12);
  const Tilt light = compute_tilt({0.0, 0.6, 0.0}, AngleMode::full);
  EXPECT_TRUE(light.magnitude_off);
  EXPECT_FALSE(light.free_fall);
  EXPECT_NEAR(light.roll_deg, 90.0, kTol);
  EXPECT_FALSE(compute_tilt({0.0, 0.0, 1.05}, AngleMode::full).magnitude_off);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& a :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.01, -0.02, 0.0), Eigen::Vector3d(nan, 0, 1),
        Eigen::Vector3d(0, inf, 1), Eigen::Vector3d(-0.0, -0.0, -0.0)}) {
    for (AngleMode m : {AngleMode::full, AngleMode::horizon, AngleMode::euler}) {
      const Tilt t = compute_tilt(a, m);
      EXPECT_FALSE(t.valid);
      EXPECT_TRUE(std::isfinite(t.pitch_deg));
      EXPECT_TRUE(std::isfinite(t.roll_deg));
      EXPECT_TRUE(std::isfinite(t.magnitude_g));
      EXPECT_TRUE(t.magnitude_off);
    }
  }
  EXPECT_TRUE(compute_tilt({0.0, 0.0, 0.1}, AngleMode::full).free_fall);
}

TEST(CalibAngles, ModeNamesAndAngleDiff) {
  for (AngleMode m : {AngleMode::full, AngleMode::horizon, AngleMode::euler})
    EXPECT_EQ(parse_angle_mode(angle_mode_name(m)), m);
  EXPECT_FALSE(parse_angle_mode("Full").has_value());
  EXPECT_EQ(static_cast<int>(AngleMode::euler), 2);
  EXPECT_DOUBLE_EQ(angle_diff_deg(179.0, -179.0), -2.0);
  EXPECT_DOUBLE_EQ(angle_diff_deg(-180.0, 180.0), 0.0);
  EXPECT_DOUBLE_EQ(angle_diff_deg(10.0, 30.0), -20.0);
}

// --- The SPEC equations written out plainly (std::hypot, fmod wrap), to pin the implementation's
// faster forms (root of the sum of squares, wrap without fmod in range) to them.

double ref_wrap(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w > 180.0) w -= 360.0;
  if (w <= -180.0) w += 360.0;
  return w;
}
double ref_pitch0(const Eigen::Vector3d& a) {
  return std::atan2(-a.x(), std::hypot(a.y(), a.z())) / kRad;
}
double ref_roll0(const Eigen::Vector3d& a) {
  return std::atan2(a.y(), std::hypot(a.x(), a.z())) / kRad;
}
// k of the full-mode branch formula (angles.cpp header): 1 upright, else h((beta - 45) / 45).
double ref_k(double other, double az) {
  if (az >= 0) return 1.0;
  const double t = (std::atan2(std::fabs(other), -az) / kRad - 45.0) / 45.0;
  return std::numbers::pi / 4 * t + (1 - std::numbers::pi / 4) * t * t * t;
}

// Readings all over the sphere at 0.5, 1 and 1.4 g, the six axis directions (also with -0.0),
// and magnitudes where the squares overflow or underflow.
std::vector<Eigen::Vector3d> sphere_readings() {
  std::vector<Eigen::Vector3d> v;
  for (double g : {0.5, 1.0, 1.4})
    for (double el = -90.0; el <= 90.0; el += 7.3)
      for (double az = -180.0; az < 180.0; az += 11.7)
        v.push_back(g * Eigen::Vector3d(std::cos(el * kRad) * std::cos(az * kRad),
                                        std::cos(el * kRad) * std::sin(az * kRad),
                                        std::sin(el * kRad)));
  for (double s : {1.0, -1.0}) {
    v.push_back({s, 0.0, 0.0});
    v.push_back({0.0, s, 0.0});
    v.push_back({0.0, 0.0, s});
    v.push_back({-0.0, -0.0, s});
  }
  for (double m : {1e200, 1e-200}) {
    v.push_back(m * Eigen::Vector3d(0.3, -0.4, 0.866));
    v.push_back(m * Eigen::Vector3d(-0.6, 0.2, -0.77));
  }
  return v;
}

constexpr double kSameTol = 1e-12;  // deg: the forms differ by a few 1e-16 relative

TEST(CalibAngles, AllModesMatchThePlainEquationsOverTheSphere) {
  AngleLimits any;  // every magnitude valid: also 1e-200 g reaches the angle formulas
  any.free_fall_g = 0.0;
  for (const Eigen::Vector3d& a : sphere_readings()) {
    const double p0 = ref_pitch0(a), r0 = ref_roll0(a);
    const Tilt h = compute_tilt(a, AngleMode::horizon, any);
    ASSERT_TRUE(h.valid);
    EXPECT_NEAR(h.pitch_deg, p0, kSameTol) << a.transpose();
    EXPECT_NEAR(h.roll_deg, r0, kSameTol) << a.transpose();
    const Tilt e = compute_tilt(a, AngleMode::euler, any);
    EXPECT_NEAR(e.pitch_deg, p0, kSameTol) << a.transpose();
    EXPECT_NEAR(angle_diff_deg(e.roll_deg, ref_wrap(std::atan2(a.y(), a.z()) / kRad)), 0.0,
                kSameTol)
        << a.transpose();
    double fp = p0, fr = r0;  // full: Az1 < 0 continues the larger past +-90
    if (a.z() < 0) {
      double& x = std::fabs(p0) >= std::fabs(r0) ? fp : fr;
      x = ref_wrap(x >= 0 ? 180.0 - x : -180.0 - x);
    }
    const Tilt f = compute_tilt(a, AngleMode::full, any);
    EXPECT_NEAR(angle_diff_deg(f.pitch_deg, fp), 0.0, kSameTol) << a.transpose();
    EXPECT_NEAR(angle_diff_deg(f.roll_deg, fr), 0.0, kSameTol) << a.transpose();
    const Tilt bp = compute_tilt_full(a, FullBranch::pitch, any);
    const double bp_pitch =
        std::atan2(-a.x(), std::hypot(a.y(), a.z()) * ref_k(a.y(), a.z())) / kRad;
    EXPECT_NEAR(angle_diff_deg(bp.pitch_deg, bp_pitch), 0.0, kSameTol) << a.transpose();
    EXPECT_NEAR(bp.roll_deg, r0, kSameTol) << a.transpose();
    const Tilt br = compute_tilt_full(a, FullBranch::roll, any);
    const double br_roll = std::atan2(a.y(), std::hypot(a.x(), a.z()) * ref_k(a.x(), a.z())) / kRad;
    EXPECT_NEAR(br.pitch_deg, p0, kSameTol) << a.transpose();
    EXPECT_NEAR(angle_diff_deg(br.roll_deg, br_roll), 0.0, kSameTol) << a.transpose();
    for (const Tilt* t : {&h, &e, &f, &bp, &br}) {
      EXPECT_GT(t->pitch_deg, -180.0);
      EXPECT_LE(t->pitch_deg, 180.0);
      EXPECT_GT(t->roll_deg, -180.0);
      EXPECT_LE(t->roll_deg, 180.0);
    }
  }
}

TEST(CalibAngles, WrapIsBitForBitTheFmodWrap) {
  const double below = std::nextafter(-180.0, 0.0), above = std::nextafter(180.0, 1e9);
  for (double d : {0.0, -0.0, 1e-300, -1e-300, 45.5, -179.999, below, -180.0, 180.0, above, 359.5,
                   360.0, -360.0, 540.0, -540.0, 719.25, 1e6, -1e6, 1e300}) {
    const double got = angle_diff_deg(d, 0.0), want = ref_wrap(d);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(got), std::bit_cast<std::uint64_t>(want))
        << d << ": " << got << " vs " << want;
  }
  EXPECT_TRUE(std::isnan(angle_diff_deg(NAN, 0.0)));
  EXPECT_TRUE(std::isnan(angle_diff_deg(INFINITY, 0.0)));
}

// The certificate's two-lane horizon angles against compute_tilt's horizon mode, bit for bit:
// random readings of every length on the sphere (upright and inverted), near free fall, near
// the axes, signed zeros and non-finite components.
TEST(CalibAngles, HorizonAnglesAreComputeTiltsBitForBit) {
  const auto same = [](const Eigen::Vector3d& a) {
    const Tilt want = compute_tilt(a, AngleMode::horizon);
    const auto got = horizon_angles_deg(a);
    const auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
    return bits(got[0]) == bits(want.pitch_deg) && bits(got[1]) == bits(want.roll_deg);
  };
  for (std::uint64_t i = 0; i < 200000; ++i) {
    const Eigen::Vector3d u(sim::uniform_pm1(5, 0, i), sim::uniform_pm1(5, 1, i),
                            sim::uniform_pm1(5, 2, i));
    // lengths from 1e-3 g (free fall) to 8 g, more of them near 1 g
    const double len = std::pow(2.0, 13.0 * sim::uniform_pm1(5, 3, i) * std::fabs(u(0)) - 0.5);
    const Eigen::Vector3d a = u.norm() > 0.0 ? Eigen::Vector3d(u.normalized() * len) : u;
    ASSERT_TRUE(same(a)) << a.transpose();
  }
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  const double ff = AngleLimits{}.free_fall_g;
  for (const Eigen::Vector3d& a :
       {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, -0.0),
        Eigen::Vector3d(-0.0, -0.0, 0.0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-1, 0, 0),
        Eigen::Vector3d(0, 1, -0.0), Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(ff, 0, 0),
        Eigen::Vector3d(std::nextafter(ff, 0.0), 0, 0),
        Eigen::Vector3d(0, 0, std::nextafter(ff, 1.0)), Eigen::Vector3d(nan, 0, 1),
        Eigen::Vector3d(0, inf, 1), Eigen::Vector3d(0, 0, -inf),
        Eigen::Vector3d(1e-310, 1e-310, 1e-310), Eigen::Vector3d(1e200, -1e200, 1e200)}) {
    EXPECT_TRUE(same(a)) << a.transpose();
  }
}

// Means derived by hand: two angles symmetric about m have the resultant along m; for 0, 0, 90
// the resultant is (cos, sin) sums (2, 1), atan(1/2) = 26.565051177077990 deg.
std::optional<double> circular_mean(std::initializer_list<double> degs) {
  CircularMean m;
  for (double d : degs) m.add(d);
  return m.mean_deg();
}

TEST(CalibAngles, CircularMeanOfAnglesByHand) {
  EXPECT_DOUBLE_EQ(*circular_mean({179.9, -179.9}), 180.0);  // arithmetic mean: 0
  EXPECT_NEAR(*circular_mean({-179.9, -179.8}), -179.85, 1e-12);
  EXPECT_NEAR(*circular_mean({170.0, -170.0, 180.0}), 180.0, 1e-12);
  EXPECT_NEAR(*circular_mean({10.0, 20.0}), 15.0, 1e-12);
  EXPECT_NEAR(*circular_mean({-10.0, 30.0}), 10.0, 1e-12);
  EXPECT_NEAR(*circular_mean({90.0, 180.0}), 135.0, 1e-12);
  EXPECT_NEAR(*circular_mean({0.0, 0.0, 90.0}), 26.565051177077990, 1e-12);  // arithmetic: 30
  EXPECT_NEAR(*circular_mean({42.0, NAN}), 42.0, 1e-12);                     // NaN is skipped
  EXPECT_FALSE(circular_mean({0.0, 180.0}).has_value());                     // they cancel
  EXPECT_FALSE(circular_mean({}).has_value());
  CircularMean m;
  m.add(179.9);
  m.add(-179.9);
  EXPECT_EQ(m.count(), 2u);
  m.reset();
  EXPECT_EQ(m.count(), 0u);
  EXPECT_FALSE(m.mean_deg().has_value());
}

}  // namespace
}  // namespace inclino::calib
