// Full mode: the branches of compute_tilt_full and FullModeTracker against the requirement
// (no 0.1 deg rotation moves an angle by more than 1 deg away from the points where
// branches meet), by a sweep over the whole sphere in 0.05 deg steps; the original rule fails it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iostream>
#include <numbers>
#include <random>
#include <vector>

#include "calib/angles.hpp"

namespace inclino::calib {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;
const double kS = std::sqrt(0.5);
// Where the branches are singular, by hand: the pitch branch's factor k is 0 at beta = 45 deg
// with Ax1 = 0, i.e. |Ay1| = |Az1|, Az1 < 0 (rolled +-135 deg); the roll branch's likewise.
const std::vector<Eigen::Vector3d> kPitchBranchPoints = {{0, kS, -kS}, {0, -kS, -kS}};
const std::vector<Eigen::Vector3d> kRollBranchPoints = {{kS, 0, -kS}, {-kS, 0, -kS}};
// A winding of 360 deg around a point at distance d needs 1 / sin d times the rotation: at most
// 10x (1 deg per 0.1 deg) from d = asin(0.1) = 5.74 deg on; the test excludes 6 deg.
constexpr double kExcludeDeg = 6.0;

Eigen::Vector3d on_sphere(double lat_deg, double lon_deg) {
  const double la = lat_deg * kRad, lo = lon_deg * kRad;
  return {std::cos(la) * std::cos(lo), std::cos(la) * std::sin(lo), std::sin(la)};
}

// Within `deg` of one of the unit vectors pts (g a unit vector): g . p > cos(deg).
bool near_any(const Eigen::Vector3d& g, const std::vector<Eigen::Vector3d>& pts, double deg) {
  const double c = std::cos(deg * kRad);
  return std::any_of(pts.begin(), pts.end(), [&](const auto& p) { return g.dot(p) > c; });
}

double change_deg(const Tilt& a, const Tilt& b) {
  return std::max(std::fabs(angle_diff_deg(a.pitch_deg, b.pitch_deg)),
                  std::fabs(angle_diff_deg(a.roll_deg, b.roll_deg)));
}

struct Sweep {
  double worst_outside_deg = 0.0;  // largest change of a pair outside the neighbourhoods
  double worst_inside_deg = 0.0;   // inside (shows that the listed points are singular)
  Eigen::Vector3d worst_at = Eigen::Vector3d::Zero();
  std::uint64_t pairs = 0;
};

// Every grid point of the sphere (latitude rows 0.05 deg apart, points 0.05 deg apart along a
// row) against its neighbours 0.05 and 0.1 deg east and 0.1 deg north. `stop_above`: return at
// the first pair outside the neighbourhoods that changes more (0: sweep everything).
Sweep sweep(const std::function<Tilt(const Eigen::Vector3d&)>& f,
            const std::vector<Eigen::Vector3d>& points, double stop_above = 0.0) {
  Sweep s;
  std::vector<Eigen::Vector3d> g;
  std::vector<Tilt> t;
  auto pair = [&](const Eigen::Vector3d& a, const Tilt& ta, const Eigen::Vector3d& b,
                  const Tilt& tb) {
    const double c = change_deg(ta, tb);
    ++s.pairs;
    if (near_any(a, points, kExcludeDeg) || near_any(b, points, kExcludeDeg)) {
      s.worst_inside_deg = std::max(s.worst_inside_deg, c);
    } else if (c > s.worst_outside_deg) {
      s.worst_outside_deg = c;
      s.worst_at = a;
    }
  };
  for (int i = 0; i <= 3600; ++i) {
    const double lat = -90.0 + 0.05 * i;
    const int n = std::max(1, static_cast<int>(std::lround(360.0 * std::cos(lat * kRad) / 0.05)));
    g.resize(static_cast<std::size_t>(n));
    t.resize(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      const double lon = 0.0123 + 360.0 * k / n;
      g[k] = on_sphere(lat, lon);
      t[k] = f(g[k]);
      if (lat + 0.1 <= 90.0) {
        const Eigen::Vector3d north = on_sphere(lat + 0.1, lon);
        pair(g[k], t[k], north, f(north));
      }
    }
    for (int k = 0; n > 2 && k < n; ++k) {
      pair(g[k], t[k], g[(k + 1) % n], t[(k + 1) % n]);
      pair(g[k], t[k], g[(k + 2) % n], t[(k + 2) % n]);
    }
    if (stop_above > 0.0 && s.worst_outside_deg > stop_above) return s;
  }
  return s;
}

void expect_branch_passes_sweep(FullBranch b) {
  const auto& pts = b == FullBranch::pitch ? kPitchBranchPoints : kRollBranchPoints;
  const Sweep s = sweep([b](const Eigen::Vector3d& g) { return compute_tilt_full(g, b); }, pts);
  std::cout << (b == FullBranch::pitch ? "pitch" : "roll") << " branch: " << s.pairs
            << " pairs, worst change " << s.worst_outside_deg << " deg outside " << kExcludeDeg
            << " deg of its points, " << s.worst_inside_deg << " deg inside\n";
  EXPECT_LE(s.worst_outside_deg, 1.0) << s.worst_at.transpose();
  EXPECT_GT(s.worst_inside_deg, 10.0);  // the listed points are where it is singular
}

TEST(CalibFullMode, PitchBranchPassesTheWholeSphereSweep) {
  expect_branch_passes_sweep(FullBranch::pitch);
}

TEST(CalibFullMode, RollBranchPassesTheWholeSphereSweep) {
  expect_branch_passes_sweep(FullBranch::roll);
}

TEST(CalibFullMode, OriginalRuleFailsTheSweep) {
  // The SPEC rule (compute_tilt full) jumps at |pitch0| = |roll0| inverted and at Az1 = 0,
  // wherever its points may be: even excluding the six faces' neighbourhoods it fails.
  const std::vector<Eigen::Vector3d> faces = {{0, 0, 1},  {0, 0, -1}, {0, 1, 0},
                                              {0, -1, 0}, {1, 0, 0},  {-1, 0, 0}};
  const Sweep s =
      sweep([](const Eigen::Vector3d& g) { return compute_tilt(g, AngleMode::full); }, faces, 1.0);
  std::cout << "original rule: change of " << s.worst_outside_deg << " deg at "
            << s.worst_at.transpose() << "\n";
  EXPECT_GT(s.worst_outside_deg, 1.0);
}

TEST(CalibFullMode, BranchesAgreeUprightAndContinuePureRotations) {
  for (double p = -89.0; p <= 89.0; p += 7.0)
    for (double r = -89.0; r <= 89.0; r += 7.0) {
      const Eigen::Vector3d g(-std::sin(p * kRad), std::sin(r * kRad), 0.0);
      const double z2 = 1.0 - g.squaredNorm();
      if (z2 < 0.0) continue;
      const Eigen::Vector3d up(g.x(), g.y(), std::sqrt(z2));
      const Tilt h = compute_tilt(up, AngleMode::horizon);
      for (FullBranch b : {FullBranch::pitch, FullBranch::roll}) {
        const Tilt t = compute_tilt_full(up, b);
        EXPECT_EQ(t.pitch_deg, h.pitch_deg);
        EXPECT_EQ(t.roll_deg, h.roll_deg);
      }
    }
  // A pure rotation reads its angle on its branch: about Yb (-sin a, 0, cos a) pitch a, about
  // Xb (0, sin a, cos a) roll a, a in (-180, 180].
  for (double a = -179.5; a <= 180.0; a += 0.5) {
    const Tilt p =
        compute_tilt_full({-std::sin(a * kRad), 0, std::cos(a * kRad)}, FullBranch::pitch);
    EXPECT_NEAR(angle_diff_deg(p.pitch_deg, a), 0.0, 1e-9) << a;
    EXPECT_NEAR(p.roll_deg, 0.0, 1e-9) << a;
    const Tilt r = compute_tilt_full({0, std::sin(a * kRad), std::cos(a * kRad)}, FullBranch::roll);
    EXPECT_NEAR(angle_diff_deg(r.roll_deg, a), 0.0, 1e-9) << a;
    EXPECT_NEAR(r.pitch_deg, 0.0, 1e-9) << a;
  }
  const Tilt flat = compute_tilt_full({0, 0, -1}, FullBranch::pitch);
  EXPECT_EQ(flat.pitch_deg, 180.0);
  EXPECT_EQ(flat.roll_deg, 0.0);
  EXPECT_TRUE(flat.inverted);
  EXPECT_EQ(compute_tilt_full({0, 0, -1}, FullBranch::roll).roll_deg, 180.0);
  EXPECT_FALSE(compute_tilt_full({NAN, 0, 1}, FullBranch::pitch).valid);
  EXPECT_FALSE(compute_tilt_full({0, 0, 0.1}, FullBranch::roll).valid);  // free fall
}

TEST(CalibFullMode, IssueCaseInvertedWithPitchEqualToRoll) {
  // Inverted with pitch0 = roll0 = 30 deg: (-0.5, 0.5, -sqrt(0.5)); a 0.1 deg rotation about Zb
  // swaps which of |pitch0|, |roll0| is larger. The original rule jumps from (150, 30) to
  // (30, 150): 120 deg. Either branch moves by about 0.1 deg.
  const Eigen::Vector3d g(-0.5, 0.5, -std::sqrt(0.5));
  auto about_z = [&](double deg) {
    const double c = std::cos(deg * kRad), s = std::sin(deg * kRad);
    return Eigen::Vector3d(c * g.x() - s * g.y(), s * g.x() + c * g.y(), g.z());
  };
  const Tilt o1 = compute_tilt(about_z(-0.05), AngleMode::full);
  const Tilt o2 = compute_tilt(about_z(0.05), AngleMode::full);
  EXPECT_NEAR(change_deg(o1, o2), 120.0, 0.2);
  for (FullBranch b : {FullBranch::pitch, FullBranch::roll})
    EXPECT_LT(change_deg(compute_tilt_full(about_z(-0.05), b), compute_tilt_full(about_z(0.05), b)),
              0.2);
}

TEST(CalibFullMode, TrackerAlongARasterOfTheWholeSphere) {
  // One continuous path over the sphere (rows 0.05 deg apart, alternately east and west, points
  // 0.05 deg apart): each step moves the output by at most 1 deg away from the active branch's
  // points; the branch may change only upright, where the branches agree.
  FullModeTracker tracker;
  Tilt prev;
  Eigen::Vector3d prev_g(0, 0, -1);
  bool have_prev = false;
  double worst = 0.0;
  Eigen::Vector3d worst_at = Eigen::Vector3d::Zero();
  std::uint64_t steps = 0, switches_inverted = 0;
  for (int i = 0; i <= 3600; ++i) {
    const double lat = -90.0 + 0.05 * i;
    const int n = std::max(1, static_cast<int>(std::lround(360.0 * std::cos(lat * kRad) / 0.05)));
    for (int j = 0; j < n; ++j) {
      const int k = i % 2 == 0 ? j : n - 1 - j;
      const Eigen::Vector3d g = on_sphere(lat, 0.0123 + 360.0 * k / n);
      const FullBranch before = tracker.branch();
      const Tilt t = tracker.update(g);
      if (have_prev && g.z() < 0.0 && tracker.branch() != before) ++switches_inverted;
      const auto& pts =
          tracker.branch() == FullBranch::pitch ? kPitchBranchPoints : kRollBranchPoints;
      if (have_prev && !near_any(g, pts, kExcludeDeg) && !near_any(prev_g, pts, kExcludeDeg)) {
        const double c = change_deg(prev, t);
        if (c > worst) {
          worst = c;
          worst_at = g;
        }
      }
      ++steps;
      prev = t;
      prev_g = g;
      have_prev = true;
    }
  }
  std::cout << "tracker: " << steps << " steps, worst change " << worst << " deg\n";
  EXPECT_LE(worst, 1.0) << worst_at.transpose();
  EXPECT_EQ(switches_inverted, 0u);
}

TEST(CalibFullMode, TrackerReadsPitchingAndRollingOver) {
  // Rolling over from flat: roll runs 0 .. 180 .. -180 .. 0 with pitch 0; pitching over alike.
  FullModeTracker roll, pitch;
  for (double a = 0.0; a <= 360.0; a += 0.25) {
    const Tilt r = roll.update({0, std::sin(a * kRad), std::cos(a * kRad)});
    EXPECT_NEAR(angle_diff_deg(r.roll_deg, a), 0.0, 1e-9) << a;
    EXPECT_NEAR(r.pitch_deg, 0.0, 1e-9) << a;
    const Tilt p = pitch.update({-std::sin(a * kRad), 0, std::cos(a * kRad)});
    EXPECT_NEAR(angle_diff_deg(p.pitch_deg, a), 0.0, 1e-9) << a;
    EXPECT_NEAR(p.roll_deg, 0.0, 1e-9) << a;
  }
  // The same upside-down reading keeps the branch it was reached on.
  EXPECT_EQ(roll.update({0, 0, -1}).roll_deg, 180.0);
  EXPECT_EQ(pitch.update({0, 0, -1}).pitch_deg, 180.0);
  // Starting inverted: chosen as by the original rule (pitch on a tie).
  FullModeTracker fresh;
  EXPECT_EQ(fresh.update({0, 0, -1}).pitch_deg, 180.0);
  EXPECT_EQ(fresh.branch(), FullBranch::pitch);
  fresh.reset();
  fresh.update({0, 0.3, -0.95});
  EXPECT_EQ(fresh.branch(), FullBranch::roll);
}

// FullModeAngles (the device pipeline's tracker, no root for |a|) against FullModeTracker: the
// same pitch, roll (bit for bit), valid, inverted, free_fall and branch on random readings of
// every magnitude, inverted and upright, with NaN and infinities among them, and on readings
// (0, 0, z) whose |a| is within a few ulps of the free-fall limit 0.3 g either way.
TEST(CalibFullMode, AnglesOnlyTrackerIsTheTrackerBitForBit) {
  FullModeTracker full;
  FullModeAngles angles;
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> readings;
  for (int i = 0; i < 200000; ++i) {
    const double scale = std::pow(10.0, 3.0 * u(rng));
    readings.emplace_back(Eigen::Vector3d(u(rng), u(rng), u(rng)) * scale);
  }
  double z = 0.3;
  for (int i = 0; i < 8; ++i) z = std::nextafter(z, 0.0);
  for (int i = 0; i < 17; ++i, z = std::nextafter(z, 1.0)) {
    readings.emplace_back(0.0, 0.0, z);
    readings.emplace_back(0.0, 0.0, -z);
    readings.emplace_back(z * 0.6, 0.0, z * 0.8);
  }
  readings.emplace_back(NAN, 0.0, 1.0);
  readings.emplace_back(0.0, INFINITY, 1.0);
  readings.emplace_back(0.0, 0.0, 0.0);
  int free_fall = 0, inverted = 0;
  for (std::size_t i = 0; i < readings.size(); ++i) {
    const Tilt a = full.update(readings[i]);
    const Tilt b = angles.update(readings[i]);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(a.pitch_deg), std::bit_cast<std::uint64_t>(b.pitch_deg))
        << i;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(a.roll_deg), std::bit_cast<std::uint64_t>(b.roll_deg))
        << i;
    ASSERT_EQ(a.valid, b.valid) << i;
    ASSERT_EQ(a.inverted, b.inverted) << i;
    ASSERT_EQ(a.free_fall, b.free_fall) << i;
    ASSERT_EQ(full.branch(), angles.branch()) << i;
    free_fall += a.free_fall ? 1 : 0;
    inverted += a.inverted ? 1 : 0;
  }
  EXPECT_GT(free_fall, 1000);  // both sides of the limit were seen
  EXPECT_GT(inverted, 50000);
}

}  // namespace
}  // namespace inclino::calib
