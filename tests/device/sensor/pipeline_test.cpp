#include "device/sensor/pipeline.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>

#include "calib/mounting.hpp"
#include "device/od/od_binding.hpp"
#include "protocol/object_dictionary.hpp"

namespace inclino::device {
namespace {

RawSample flat_tilted(double pitch_deg, double roll_deg) {
  // Ideal factory part (1 mg/LSB): gravity direction of SPEC section 8.
  const double p = pitch_deg * M_PI / 180, r = roll_deg * M_PI / 180;
  const double gx = -std::sin(p), gy = std::sin(r);
  const double gz = std::sqrt(1 - gx * gx - gy * gy);
  RawSample s;
  s.ax = static_cast<std::int32_t>(std::lround(gx * 1000));
  s.ay = static_cast<std::int32_t>(std::lround(gy * 1000));
  s.az = static_cast<std::int32_t>(std::lround(gz * 1000));
  return s;
}

TEST(Pipeline, FactoryPartReadsItsTilt) {
  Pipeline p;
  Outputs out;
  for (int i = 0; i < 20; ++i) out = p.process(flat_tilted(30, -20), i * 10'000);
  EXPECT_NEAR(out.pitch_deg, 30, 0.1);
  EXPECT_NEAR(out.roll_deg, -20, 0.1);
  EXPECT_TRUE(out.valid);
  EXPECT_FALSE(out.inverted);
  EXPECT_EQ(out.sample_counter, 19);
}

// CiA 410 0x6011/0x6021: value = (bit 0 ? -x : x) + (bit 1 ? offset + differential offset : 0).
// The part sits at pitch 30, roll -20; offsets 0x6013 = +5.00, 0x6014 = +1.00 (pitch) and
// 0x6023 = -2.00, 0x6024 = +0.50 (roll). Expected values worked out by hand per operating value.
TEST(Pipeline, Cia410OperatingParameterInvertsAndScales) {
  struct Case {
    std::uint8_t operating;
    double pitch, roll;
  };
  const Case cases[] = {
      {0, 30, -20},                    // neither: x
      {1, -30, 20},                    // inverted: -x
      {2, 30 + 5 + 1, -20 - 2 + 0.5},  // scaled: x + offset + differential
      {3, -30 + 5 + 1, 20 - 2 + 0.5},  // both: -x + offset + differential
  };
  for (const Case& k : cases) {
    DeviceConfig c;
    c.pitch_operating = c.roll_operating = k.operating;
    c.pitch_offset_cdeg = 500;
    c.pitch_diff_offset_cdeg = 100;
    c.roll_offset_cdeg = -200;
    c.roll_diff_offset_cdeg = 50;
    Pipeline p;
    p.configure(c);
    Outputs out;
    for (int i = 0; i < 20; ++i) out = p.process(flat_tilted(30, -20), i * 10'000);
    EXPECT_NEAR(out.pitch_deg, k.pitch, 0.1) << int(k.operating);
    EXPECT_NEAR(out.roll_deg, k.roll, 0.1) << int(k.operating);
    // What a preset refers to is x after the inversion, before the offsets.
    EXPECT_NEAR(out.pitch_raw_deg, (k.operating & 1) ? -30 : 30, 0.1) << int(k.operating);
  }
}

TEST(Pipeline, ZeroSetOffsetsAndWraps) {
  DeviceConfig c;
  c.pitch_offset_cdeg = 17000;  // +170 deg
  Pipeline p;
  p.configure(c);
  Outputs out;
  for (int i = 0; i < 20; ++i) out = p.process(flat_tilted(20, 0), i * 10'000);
  EXPECT_NEAR(out.pitch_raw_deg, 20, 0.1);
  EXPECT_NEAR(out.pitch_deg, -170, 0.1);  // 190 wraps to -170
}

TEST(Pipeline, MovingAverageSmoothsAStep) {
  DeviceConfig c;
  c.filter_window = 4;
  Pipeline p;
  p.configure(c);
  for (int i = 0; i < 4; ++i) p.process(flat_tilted(0, 0), i);
  const auto out = p.process(flat_tilted(40, 0), 5);  // one of four samples tilted
  EXPECT_GT(out.pitch_deg, 5);
  EXPECT_LT(out.pitch_deg, 15);
}

TEST(Pipeline, FreeFallIsNotAValidTilt) {
  Pipeline p;
  RawSample zero;
  const auto out = p.process(zero, 0);
  EXPECT_FALSE(out.valid);
  EXPECT_TRUE(std::isfinite(out.pitch_deg));
}

TEST(Pipeline, AlarmRaisesAndReportsTheChange) {
  DeviceConfig c;
  c.alarm_pitch_limit_cdeg = 1000;
  c.alarm_debounce_ms = 0;
  c.filter_window = 1;
  Pipeline p;
  p.configure(c);
  EXPECT_FALSE(p.process(flat_tilted(5, 0), 0).alarm_changed);
  const auto out = p.process(flat_tilted(15, 0), 10'000);
  EXPECT_TRUE(out.alarm_changed);
  EXPECT_EQ(out.alarm_bits, 1);
}

// The factory configuration is the object dictionary's defaults, entry by entry: every field
// the binding table ties to an entry, plus the calibration.
// Full mode keeps the branch it had while upright (docs/angles.md): rolled over through 90 to
// 180 deg the part reads roll 180, pitch 0 (the SPEC rule, stateless, read pitch 180, roll 0
// there: a jump of 180 deg in both angles). By hand for g = (0, sin t, cos t) on the roll
// branch: pitch0 = 0 and roll = t (a pure roll rotation reads its angle).
TEST(Pipeline, FullModeRollingOverKeepsTheRollBranch) {
  DeviceConfig c;
  c.filter_window = 1;
  Pipeline p;
  p.configure(c);
  Outputs out;
  for (int deg = 0; deg <= 180; ++deg) {
    const double t = deg * M_PI / 180;
    RawSample s;
    s.ax = 0;
    s.ay = static_cast<std::int32_t>(std::lround(1000 * std::sin(t)));
    s.az = static_cast<std::int32_t>(std::lround(1000 * std::cos(t)));
    out = p.process(s, deg * 10'000);
    ASSERT_NEAR(out.roll_deg, deg, 0.2) << deg;
    ASSERT_NEAR(out.pitch_deg, 0, 0.2) << deg;
  }
  EXPECT_TRUE(out.inverted);
  // A mode change forgets the branch: a stream starting upside down chooses as the SPEC rule
  // (flat upside down: pitch 180, roll 0).
  c.angle_mode = 2;
  p.configure(c);
  c.angle_mode = 0;
  p.configure(c);
  RawSample flat_down;
  flat_down.az = -1000;
  out = p.process(flat_down, 2'000'000);
  EXPECT_NEAR(std::fabs(out.pitch_deg), 180, 1e-9);
  EXPECT_NEAR(out.roll_deg, 0, 1e-9);
}

// One sample through a pipeline of its own with filter window 1.
Outputs one_sample(const DeviceConfig& c, const RawSample& s, int source_mount = 0) {
  Pipeline p;
  p.set_source_mount(source_mount);
  p.configure(c);
  return p.process(s, 0);
}

RawSample raw(int ax, int ay, int az, std::optional<double> t = std::nullopt) {
  RawSample s;
  s.ax = ax;
  s.ay = ay;
  s.az = az;
  s.temperature_c = t;
  return s;
}

// Mounting (docs/mounting.md): a_housing = M a_sensor. Worked by hand:
//  - Z reversed (+x+y-z): the housing lies flat, the sensor reads (0, 0, -1) g. Without the
//    mapping the part reads upside down; with it, level.
//  - Turned 90 deg (+y-x+z: housing X = sensor +y, housing Y = sensor -x): the housing pitched
//    30 deg feels (-0.5, 0, 0.866) g, the sensor M^T of it = (0, -0.5, 0.866). Without the
//    mapping that reads roll -30; with it pitch 30, roll 0.
TEST(Pipeline, MountingMappingTurnsSensorAxesIntoHousingAxes) {
  DeviceConfig c;
  c.filter_window = 1;
  auto o = one_sample(c, raw(0, 0, -1000));
  EXPECT_TRUE(o.inverted);
  c.mounting.mapping = static_cast<std::uint8_t>(*calib::parse_mapping("+x+y-z"));
  o = one_sample(c, raw(0, 0, -1000));
  EXPECT_FALSE(o.inverted);
  EXPECT_NEAR(o.pitch_deg, 0, 1e-9);
  EXPECT_NEAR(o.roll_deg, 0, 1e-9);
  EXPECT_NEAR(o.accel_g.z(), 1.0, 1e-7);  // the gain 0.001 is a float32

  c.mounting.mapping = 0;
  o = one_sample(c, raw(0, -500, 866));
  EXPECT_NEAR(o.pitch_deg, 0, 0.01);
  EXPECT_NEAR(o.roll_deg, -30, 0.01);
  c.mounting.mapping = static_cast<std::uint8_t>(*calib::parse_mapping("+y-x+z"));
  o = one_sample(c, raw(0, -500, 866));
  EXPECT_NEAR(o.pitch_deg, 30, 0.01);
  EXPECT_NEAR(o.roll_deg, 0, 0.01);
}

// The driver's mount matrix (IIO) applies first, then 0x2103:1; the effective mapping is their
// product: Z reversed twice is the identity.
TEST(Pipeline, SourceMountCombinesWithTheConfiguredMapping) {
  DeviceConfig c;
  c.filter_window = 1;
  const int z_reversed = *calib::parse_mapping("+x+y-z");
  Pipeline p;
  p.set_source_mount(z_reversed);
  p.configure(c);
  EXPECT_EQ(p.effective_mapping(), z_reversed);
  EXPECT_FALSE(p.process(raw(0, 0, -1000), 0).inverted);
  c.mounting.mapping = static_cast<std::uint8_t>(z_reversed);
  p.configure(c);
  EXPECT_EQ(p.effective_mapping(), 0);
  EXPECT_TRUE(p.process(raw(0, 0, -1000), 10'000).inverted);
}

// The taught rotation R (0x2103:3..5) after M: a rotation vector of +10 deg about housing Y
// turns a housing pitched 10 deg (gravity (-sin 10, 0, cos 10)) back to level (R g = +Z): about
// Y, x' = x cos t + z sin t = sin(t - 10 deg) = 0 at t = 10 deg.
TEST(Pipeline, TaughtRotationLevelsTheHousing) {
  DeviceConfig c;
  c.filter_window = 1;
  const double a = 10 * M_PI / 180;
  c.mounting.rotation_urad = {0, static_cast<std::int32_t>(std::lround(a * 1e6)), 0};
  const auto o = one_sample(c, raw(static_cast<int>(std::lround(-1000 * std::sin(a))), 0,
                                   static_cast<int>(std::lround(1000 * std::cos(a)))));
  EXPECT_NEAR(o.pitch_deg, 0, 0.05);
  EXPECT_NEAR(o.roll_deg, 0, 0.05);
  EXPECT_NEAR(o.accel_housing_g.x(), -std::sin(a), 1e-3);  // before R: still the housing
  // rotation_urad inverts config_rotation.
  EXPECT_EQ(rotation_urad(config_rotation(c)), c.mounting.rotation_urad);
}

// Temperature compensation (0x2102), by hand: reference 25.00 degC, offset slope of Ax 2 LSB/degC
// and gain slope of Az 1e-4/degC. At 45 degC the part reads Ax = 0 + 2 * 20 = 40 LSB and
// Az = 1000 * (1 + 1e-4 * 20) = 1002 LSB lying flat; compensated it reads (0, 0, 1000) LSB.
// A sample without a temperature is not compensated (Ax 40 mg reads pitch -asin(0.04)).
TEST(Pipeline, TemperatureCompensationUndoesTheDriftByHand) {
  DeviceConfig c;
  c.filter_window = 1;
  c.thermal.reference_cdegc = 2500;
  c.thermal.offset_ulsb_per_c = {2'000'000, 0, 0};
  c.thermal.gain_ppb_per_c = {0, 0, 100'000};
  auto o = one_sample(c, raw(40, 0, 1002, 45.0));
  EXPECT_NEAR(o.accel_g.x(), 0.0, 1e-7);  // the gains 0.001 are float32
  EXPECT_NEAR(o.accel_g.z(), 1.0, 1e-7);
  EXPECT_NEAR(o.pitch_deg, 0.0, 1e-6);
  o = one_sample(c, raw(40, 0, 1002));
  EXPECT_NEAR(o.pitch_deg, -std::asin(40.0 / std::hypot(40.0, 1002.0)) * 180 / M_PI, 1e-6);
  // At the reference temperature nothing changes.
  o = one_sample(c, raw(40, 0, 1002, 25.0));
  EXPECT_NEAR(o.accel_g.x(), 0.040, 1e-7);
}

TEST(DeviceConfig, DefaultsAreTheObjectDictionaryDefaults) {
  const DeviceConfig c;
  auto def = [](const char* name) {
    const auto* e = protocol::find_entry(std::string_view(name));
    EXPECT_NE(e, nullptr) << name;
    return e ? e->default_value : -1;
  };
  int fields = 0;
  for (const OdBinding& b : od_bindings()) {
    if (!b.field) continue;
    const auto e = protocol::find_entry(b.index, b.sub);
    ASSERT_TRUE(e.ok()) << std::hex << b.index << ":" << int(b.sub);
    if (b.read != nullptr) {
      // COB-IDs (0x1014, 0x180x:1): the field is the valid bit, the entry the ID; valid by default
      // when bit 31 of the table's default is clear.
      EXPECT_EQ(b.field->get(c), (*e)->default_value < 0x80000000 ? 1.0 : 0.0) << (*e)->name;
    } else {
      EXPECT_EQ(b.field->get(c), (*e)->default_value) << (*e)->name;
    }
    ++fields;
  }
  EXPECT_GE(fields, 30);  // heartbeat, four TPDOs x 4, alarm x 5, CiA 410 x 6, ...
  // A few written out by hand from protocol/od_entries.def.
  EXPECT_EQ(c.heartbeat_ms, 1000);
  EXPECT_EQ(c.tpdo[0].event_timer_ms, 10);   // Tilt every 10 ms
  EXPECT_EQ(c.tpdo[1].event_timer_ms, 100);  // Accel every 100 ms
  EXPECT_EQ(c.nmt_startup, 0u);              // starts by itself
  const char* calib[] = {"calib_acc10", "calib_acc11", "calib_acc12", "calib_acc13",
                         "calib_acc20", "calib_acc21", "calib_acc22", "calib_acc23",
                         "calib_acc30", "calib_acc31", "calib_acc32", "calib_acc33"};
  for (int i = 0; i < 12; ++i) EXPECT_FLOAT_EQ(c.calibration[i], def(calib[i])) << calib[i];
}

}  // namespace
}  // namespace inclino::device

namespace inclino::device {
namespace {

TEST(Pipeline, Wrap180IsBitForBitTheFmodWrap) {
  // The CiA 410 wrap as first written: fmod, then one step into (-180, 180].
  const auto ref = [](double deg) {
    double w = std::fmod(deg, 360.0);
    if (w > 180.0) w -= 360.0;
    if (w <= -180.0) w += 360.0;
    return w;
  };
  const double below = std::nextafter(-180.0, 0.0), above = std::nextafter(180.0, 1e9);
  for (double d : {0.0, -0.0, 1e-300, -12.5, 179.99, below, -180.0, 180.0, above, 190.0, -190.0,
                   359.99, 360.0, -360.0, 540.0, -540.0, 1e6, -1e300}) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(wrap180(d)), std::bit_cast<std::uint64_t>(ref(d)))
        << d << ": " << wrap180(d) << " vs " << ref(d);
  }
  EXPECT_TRUE(std::isnan(wrap180(NAN)));
}

TEST(Pipeline, AnAlarmClearedByDisablingItIsAChange) {
  DeviceConfig c;
  c.alarm_debounce_ms = 0;
  c.filter_window = 1;
  Pipeline p;
  p.configure(c);
  ASSERT_EQ(p.process(flat_tilted(15, 0), 0).alarm_bits, 1);
  c.alarm_enable = 0;
  p.configure(c);
  const auto out = p.process(flat_tilted(15, 0), 10'000);
  EXPECT_EQ(out.alarm_bits, 0);
  EXPECT_TRUE(out.alarm_changed);  // an Alarm frame announces the clearing
}

}  // namespace
}  // namespace inclino::device
