// The two-lane forms against plain references written from the equations: the tilt
// alarm (device/sensor/tilt_alarm.hpp) against the per-axis rule, the one-sample window and the horizon
// clamp of Pipeline::process (device/sensor/pipeline.hpp) against the scalar expressions they replace.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "calib/model.hpp"
#include "calib/mounting.hpp"
#include "device/sensor/pipeline.hpp"
#include "device/sensor/tilt_alarm.hpp"

namespace inclino::device {
namespace {

// The alarm rule of tilt_alarm.hpp's header, one axis at a time, scalar, limits read per sample.
struct ReferenceAxis {
  bool active = false, pending = false;
  std::int64_t since_us = 0;
  void update(double angle_deg, const AlarmLimits& l, double limit_deg, std::int64_t now_us) {
    if (limit_deg <= 0) {  // disabled: cleared
      *this = ReferenceAxis{};
      return;
    }
    const double magnitude = std::fabs(angle_deg);
    const double release_deg = limit_deg - std::min(l.hysteresis_deg, limit_deg / 2);
    const bool wants = active ? magnitude < release_deg : magnitude >= limit_deg;
    if (!wants) {
      pending = false;
      return;
    }
    if (!pending) {
      pending = true;
      since_us = now_us;
    }
    if (now_us - since_us >= l.debounce_us) {
      active = !active;
      pending = false;
    }
  }
};

struct ReferenceAlarm {
  AlarmLimits limits;
  ReferenceAxis pitch, roll;
  void configure(const AlarmLimits& l) {
    if (!(l.pitch_limit_deg == limits.pitch_limit_deg)) pitch = ReferenceAxis{};
    if (!(l.roll_limit_deg == limits.roll_limit_deg)) roll = ReferenceAxis{};
    limits = l;
  }
  unsigned update(double p, double r, std::int64_t now_us) {
    pitch.update(p, limits, limits.pitch_limit_deg, now_us);
    roll.update(r, limits, limits.roll_limit_deg, now_us);
    return (pitch.active ? 1u : 0u) | (roll.active ? 2u : 0u);
  }
};

TEST(TiltAlarmLanes, BothAxesTogetherAreThePerAxisRule) {
  std::mt19937_64 rng(20261217);
  std::uniform_real_distribution<double> U(-1, 1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  // Limits: disabled (0, negative, NaN), tiny, ordinary; hysteresis: none, NaN, larger than the
  // limit; debounce: none or some.
  const auto limit = [&] {
    const double pick[] = {0.0, -2.5, nan, 1e-300, 0.25, 5.0, 10.0, 30.0};
    return pick[rng() % 8];
  };
  int changes = 0, compared = 0;
  for (int run = 0; run < 40; ++run) {
    TiltAlarm alarm;
    ReferenceAlarm ref;
    AlarmLimits l{limit(), limit(), std::fabs(U(rng)) * 3,
                  static_cast<std::int64_t>(rng() % 3) * 20'000};
    alarm.configure(l);
    ref.configure(l);
    std::int64_t now_us = 0;
    double p = 0, r = 0;
    unsigned last = 0;
    for (int i = 0; i < 5000; ++i) {
      if (i % 700 == 699) {  // reconfigured on the way
        if (rng() & 1) l.pitch_limit_deg = limit();
        if (rng() & 1) l.roll_limit_deg = limit();
        const double hyst[] = {0.0, nan, 100.0, 1.0};
        l.hysteresis_deg = hyst[rng() % 4];
        l.debounce_us = static_cast<std::int64_t>(rng() % 3) * 20'000;
        alarm.configure(l);
        ref.configure(l);
      }
      p = std::clamp(p + 3 * U(rng), -40.0, 40.0);
      r = std::clamp(r + 3 * U(rng), -40.0, 40.0);
      double pp = p, rr = r;
      switch (rng() % 16) {  // exactly at a threshold, or not a number
        case 0:
          pp = l.pitch_limit_deg;
          break;
        case 1:
          rr = -l.roll_limit_deg;
          break;
        case 2:
          rr = l.roll_limit_deg - std::min(l.hysteresis_deg, l.roll_limit_deg / 2);
          break;
        case 3:
          pp = nan;
          break;
        case 4:
          rr = (rng() & 1) ? inf : -inf;
          break;
        default:
          break;
      }
      now_us += static_cast<std::int64_t>(rng() % 15'000) - 1'000;  // also backwards
      const unsigned want = ref.update(pp, rr, now_us);
      const unsigned got = alarm.update(pp, rr, now_us);
      ASSERT_EQ(got, want) << "run " << run << " sample " << i << " angles " << pp << ", " << rr;
      ASSERT_EQ(alarm.bits(), want);
      changes += want != last;
      last = want;
      ++compared;
    }
  }
  EXPECT_GT(changes, 1000) << "the sequences should raise and clear alarms often";
  std::printf("[ info ] %d samples, %d alarm changes\n", compared, changes);
}

// The acceleration of the default configuration (X its calibration 0x2100, M a mapping, R = I, no
// thermal slopes): the scalar chain M ([r 1] X), then R h = (1 h_i + 0 h_j) + 0 h_k, which for a
// finite h is h_i + 0.
Eigen::Vector3d reference_accel(const DeviceConfig& c, int mapping, const RawSample& s) {
  const Eigen::Vector3d h =
      calib::mapping_matrix(mapping) * calib::apply(config_X(c), Eigen::Vector3d(s.ax, s.ay, s.az));
  return Eigen::Vector3d(h(0) + 0.0, h(1) + 0.0, h(2) + 0.0);
}

std::uint64_t bits_of(double v) {
  return std::bit_cast<std::uint64_t>(v);
}

TEST(PipelineLanes, OneSampleWindowIsTheSampleItself) {
  // A one-sample window re-sums every sample: g = +0 + a, the sample with -0 as +0.
  std::mt19937_64 rng(7);
  int zeros = 0;
  for (const int mapping : {0, 5, 17, 33, 47}) {
    DeviceConfig c;
    c.mounting.mapping = static_cast<std::uint8_t>(mapping);
    c.filter_window = 3;
    Pipeline p;
    p.configure(c);
    std::int64_t now_us = 0;
    for (int i = 0; i < 6; ++i) p.process(RawSample{1000, 2000, -3000, std::nullopt}, now_us += 10);
    c.filter_window = 1;  // from 3 to 1: the window starts over
    p.configure(c);
    for (int i = 0; i < 2000; ++i) {
      RawSample s;
      s.ax = static_cast<std::int32_t>(rng() % 4001) - 2000;
      s.ay = static_cast<std::int32_t>(rng() % 4001) - 2000;
      s.az = static_cast<std::int32_t>(rng() % 4001) - 2000;
      if (i % 5 == 0) s.ax = 0;  // zero axes: -0 from a negated column must come out +0
      if (i % 7 == 0) s.az = 0;
      const Outputs out = p.process(s, now_us += 10'000);
      const Eigen::Vector3d want = reference_accel(c, mapping, s);
      for (int k = 0; k < 3; ++k) {
        ASSERT_EQ(bits_of(out.accel_g(k)), bits_of(want(k)))
            << "mapping " << mapping << " sample " << i << " axis " << k << ": " << out.accel_g(k)
            << " vs " << want(k);
        zeros += want(k) == 0.0;
      }
    }
  }
  EXPECT_GT(zeros, 1000);
}

TEST(PipelineLanes, HorizonModeClampsAsStdClamp) {
  // Horizon mode: out = std::clamp(raw + offset, -90, 90) on each axis, the offset 0x6013 plus
  // 0x6014 in 0.01 deg when 0x6011 bit 1 scales. Offsets up to +-180 deg push both ways past 90.
  std::mt19937_64 rng(11);
  int clamped = 0;
  for (int run = 0; run < 60; ++run) {
    DeviceConfig c;
    c.angle_mode = 1;  // horizon
    c.pitch_operating = static_cast<std::uint8_t>(rng() & 3);
    c.roll_operating = static_cast<std::uint8_t>(rng() & 3);
    c.pitch_offset_cdeg = static_cast<std::int16_t>(static_cast<int>(rng() % 18001) - 9000);
    c.pitch_diff_offset_cdeg = static_cast<std::int16_t>(static_cast<int>(rng() % 18001) - 9000);
    c.roll_offset_cdeg = static_cast<std::int16_t>(static_cast<int>(rng() % 18001) - 9000);
    c.roll_diff_offset_cdeg = static_cast<std::int16_t>(static_cast<int>(rng() % 18001) - 9000);
    const double pitch_offset =
        (c.pitch_operating & 2) ? (c.pitch_offset_cdeg + c.pitch_diff_offset_cdeg) / 100.0 : 0.0;
    const double roll_offset =
        (c.roll_operating & 2) ? (c.roll_offset_cdeg + c.roll_diff_offset_cdeg) / 100.0 : 0.0;
    Pipeline p;
    p.configure(c);
    std::int64_t now_us = 0;
    for (int i = 0; i < 200; ++i) {
      const RawSample s{static_cast<std::int32_t>(rng() % 2001) - 1000,
                        static_cast<std::int32_t>(rng() % 2001) - 1000,
                        static_cast<std::int32_t>(rng() % 2001) - 1000, std::nullopt};
      const Outputs out = p.process(s, now_us += 10'000);
      if (!out.valid) continue;
      const double want_p = std::clamp(out.pitch_raw_deg + pitch_offset, -90.0, 90.0);
      const double want_r = std::clamp(out.roll_raw_deg + roll_offset, -90.0, 90.0);
      ASSERT_EQ(bits_of(out.pitch_deg), bits_of(want_p))
          << out.pitch_raw_deg << " " << pitch_offset;
      ASSERT_EQ(bits_of(out.roll_deg), bits_of(want_r)) << out.roll_raw_deg << " " << roll_offset;
      clamped += std::fabs(want_p) == 90.0 || std::fabs(want_r) == 90.0;
    }
  }
  EXPECT_GT(clamped, 1000);
}

}  // namespace
}  // namespace inclino::device
