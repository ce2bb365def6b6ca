// TPDO scheduler: timelines and frames written out by hand from CiA 301 §7.2.2 and the layouts of
// protocol/frames.hpp. The E2E CRC bytes were computed apart from the code with a separate
// CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF) over [id lo, id hi, bytes 0..6].
#include "device/canopen/pdo_publisher.hpp"

#include <gtest/gtest.h>

namespace inclino::device {
namespace {

using protocol::CanFrame;
using protocol::Error;

constexpr std::int64_t kMs = 1000;

// Frames written out by hand: identifier and payload bytes.
constexpr auto frame = &protocol::make_frame;

// Tilt pitch 1.00 deg, roll -2.50 deg, status 0x01; Accel 0.5 / -0.25 / 1.0 g, 25.00 degC.
PdoSample sample() {
  PdoSample s;
  s.tilt.pitch_deg = 1.0;
  s.tilt.roll_deg = -2.5;
  s.tilt.status = 0x01;
  s.accel = {0.5, -0.25, 1.0, 25.0};
  return s;
}
PdoSample with_raw(std::uint8_t sample_counter) {
  PdoSample s = sample();
  s.raw = protocol::Raw{100, -1, 16384, sample_counter};
  return s;
}
PdoSample with_alarm(std::uint8_t bits, double pitch_deg = 5.0) {
  PdoSample s = sample();
  protocol::Alarm a;
  a.bits = bits;
  a.pitch_deg = pitch_deg;
  s.alarm_change = a;
  return s;
}

// Node 5 with only `tpdo` valid, configured to `comm` (COB-ID: its default), schedules at 0.
PdoPublisher only(int tpdo, TpdoComm comm) {
  PdoPublisher p(5);
  for (int t = 0; t < kTpdoCount; ++t) {
    TpdoComm c = PdoPublisher::default_comm(t, 5);
    c.cob_id |= PdoPublisher::kCobIdInvalid;
    p.configure(t, c, 0);
  }
  if (comm.cob_id == 0) comm.cob_id = PdoPublisher::default_comm(tpdo, 5).cob_id;
  EXPECT_TRUE(p.check_change(tpdo, comm).ok());
  p.configure(tpdo, comm, 0);
  p.reset(0);
  return p;
}

TpdoComm event(std::uint16_t event_ms, std::uint16_t inhibit_100us = 0) {
  TpdoComm c;
  c.transmission_type = 254;
  c.event_timer_ms = event_ms;
  c.inhibit_100us = inhibit_100us;
  return c;
}
TpdoComm sync(std::uint8_t type, std::uint8_t start = 0) {
  TpdoComm c;
  c.transmission_type = type;
  c.sync_start = start;
  return c;
}

// Feeds a sample every step_ms from from_ms to to_ms (inclusive); returns the times of frames.
std::vector<std::int64_t> run(PdoPublisher& p, const PdoSample& s, std::int64_t from_ms,
                              std::int64_t to_ms, std::int64_t step_ms = 1) {
  std::vector<std::int64_t> at;
  for (std::int64_t t = from_ms; t <= to_ms; t += step_ms)
    for (const CanFrame& f : p.on_sample(s, t * kMs)) {
      (void)f;
      at.push_back(t);
    }
  return at;
}

TEST(PdoPublisher, Defaults) {
  EXPECT_EQ(PdoPublisher::default_comm(kTpdoTilt, 5), (TpdoComm{0x185, 254, 0, 10, 0}));
  EXPECT_EQ(PdoPublisher::default_comm(kTpdoAccel, 5), (TpdoComm{0x285, 254, 0, 100, 0}));
  EXPECT_EQ(PdoPublisher::default_comm(kTpdoRaw, 5), (TpdoComm{0x385, 254, 0, 0, 0}));
  EXPECT_EQ(PdoPublisher::default_comm(kTpdoAlarm, 5), (TpdoComm{0x485, 254, 0, 0, 0}));
  PdoPublisher p(5);
  EXPECT_EQ(p.comm(kTpdoTilt), PdoPublisher::default_comm(kTpdoTilt, 5));
}

TEST(PdoPublisher, DefaultsSendTiltAndAccelOnTheirTimers) {
  PdoPublisher p(5);
  p.reset(0);
  // The first sample: Tilt and Accel (timers due at reset), no Raw (not streaming), no Alarm.
  EXPECT_EQ(p.on_sample(sample(), 0),
            (std::vector<CanFrame>{
                frame(0x185, {0x64, 0x00, 0x06, 0xFF, 0x01, 0x00, 0x00, 0xAF}),
                frame(0x285, {0x88, 0x13, 0x3C, 0xF6, 0x10, 0x27, 0xC4, 0x09}),
            }));
  EXPECT_TRUE(p.on_sample(sample(), 9 * kMs).empty());
  EXPECT_EQ(p.on_sample(sample(), 10 * kMs),
            std::vector<CanFrame>{frame(0x185, {0x64, 0x00, 0x06, 0xFF, 0x01, 0x01, 0x00, 0xE3})});
  EXPECT_EQ(p.on_sample(sample(), 20 * kMs),
            std::vector<CanFrame>{frame(0x185, {0x64, 0x00, 0x06, 0xFF, 0x01, 0x02, 0x00, 0x37})});
}

TEST(PdoPublisher, EventTimerOnItsGridWithoutBursts) {
  PdoPublisher p = only(kTpdoTilt, event(10));
  EXPECT_EQ(run(p, sample(), 0, 30), (std::vector<std::int64_t>{0, 10, 20, 30}));
  // The caller is 25 ms late (next sample at 65 ms): one frame, then 75, 85.
  EXPECT_EQ(run(p, sample(), 65, 90), (std::vector<std::int64_t>{65, 75, 85}));
}

TEST(PdoPublisher, EventTimerZeroSendsNoTilt) {
  PdoPublisher p = only(kTpdoTilt, event(0));
  EXPECT_TRUE(run(p, sample(), 0, 100).empty());
}

TEST(PdoPublisher, RawEverySampleOnlyWhileStreaming) {
  PdoPublisher p = only(kTpdoRaw, event(0));
  EXPECT_TRUE(p.on_sample(sample(), 0).empty());
  // Byte 6 the counter, byte 7 CRC-8/SAE-J1850 (poly 0x1D, init and xorout 0xFF) over the ID low
  // byte first (85 03) and bytes 0..6: 0xC4, computed with a separate Python bit loop.
  EXPECT_EQ(p.on_sample(with_raw(0x34), 1 * kMs),
            std::vector<CanFrame>{frame(0x385, {0x64, 0x00, 0xFF, 0xFF, 0x00, 0x40, 0x34, 0xC4})});
  EXPECT_EQ(p.on_sample(with_raw(0x35), 2 * kMs).size(), 1u);
  EXPECT_TRUE(p.on_sample(sample(), 3 * kMs).empty());  // session over
}

TEST(PdoPublisher, RawEventTimerDoesNotSendOutsideASession) {
  PdoPublisher p = only(kTpdoRaw, event(5));
  EXPECT_TRUE(run(p, sample(), 0, 20).empty());
}

TEST(PdoPublisher, AlarmOnChangeOnly) {
  PdoPublisher p = only(kTpdoAlarm, event(0));
  EXPECT_TRUE(run(p, sample(), 0, 50).empty());
  EXPECT_EQ(p.on_sample(with_alarm(0x01), 51 * kMs),
            std::vector<CanFrame>{frame(0x485, {0xF4, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x08})});
  EXPECT_TRUE(run(p, sample(), 52, 100).empty());
}

TEST(PdoPublisher, AlarmCounterWrapsFrom14To0) {
  PdoPublisher p = only(kTpdoAlarm, event(0));
  for (int i = 0; i < 16; ++i) {
    const auto out = p.on_sample(with_alarm(i % 2 ? 0x00 : 0x01), i * kMs);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].data[5], i % 15) << i;  // 0, 1, .. 14, 0
    EXPECT_TRUE(protocol::decode_alarm(5, out[0]).ok());
  }
  EXPECT_EQ(p.alarm_counter(), 1);
}

TEST(PdoPublisher, TiltCounterWrapsFrom14To0) {
  PdoPublisher p = only(kTpdoTilt, event(1));
  for (int i = 0; i < 16; ++i) {
    const auto out = p.on_sample(sample(), i * kMs);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].data[5], i % 15) << i;
  }
}

TEST(PdoPublisher, InhibitTimeHoldsAChangeBack) {
  PdoPublisher p = only(kTpdoAlarm, event(0, 100));  // 10 ms
  EXPECT_EQ(p.on_sample(with_alarm(0x01), 0).size(), 1u);
  EXPECT_TRUE(p.on_sample(with_alarm(0x00), 3 * kMs).empty());  // held back
  EXPECT_TRUE(p.on_sample(with_alarm(0x02, -7.0), 6 * kMs).empty());
  EXPECT_TRUE(run(p, sample(), 7, 9).empty());
  // At 10 ms the latest alarm goes: bits 0x02, pitch -7.00 deg (-700 = 0xFD44), counter 1.
  const auto out = p.on_sample(sample(), 10 * kMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].id, 0x485u);
  EXPECT_EQ(std::vector<std::uint8_t>(out[0].data.begin(), out[0].data.begin() + 7),
            (std::vector<std::uint8_t>{0x44, 0xFD, 0x00, 0x00, 0x02, 0x01, 0x00}));
  EXPECT_TRUE(protocol::decode_alarm(5, out[0]).ok());
  EXPECT_TRUE(run(p, sample(), 11, 40).empty());
}

TEST(PdoPublisher, InhibitTimeCapsTheEventTimer) {
  PdoPublisher p = only(kTpdoTilt, event(2, 50));  // every 2 ms, but 5 ms apart at least
  EXPECT_EQ(run(p, sample(), 0, 20), (std::vector<std::int64_t>{0, 5, 10, 15, 20}));
}

TEST(PdoPublisher, AChangeRestartsTheEventTimer) {
  PdoPublisher p = only(kTpdoAlarm, event(50));
  EXPECT_EQ(run(p, sample(), 0, 19), (std::vector<std::int64_t>{0}));  // timer due at reset
  EXPECT_EQ(p.on_sample(with_alarm(0x01), 20 * kMs).size(), 1u);
  EXPECT_EQ(run(p, sample(), 21, 130), (std::vector<std::int64_t>{70, 120}));
}

TEST(PdoPublisher, SynchronousCyclicEveryThirdSync) {
  PdoPublisher p = only(kTpdoTilt, sync(3));
  std::vector<std::int64_t> at;
  for (std::int64_t t = 1; t <= 100; ++t) {
    EXPECT_TRUE(p.on_sample(sample(), t * kMs).empty());  // samples never send a sync TPDO
    if (t % 10 == 0)
      for (const CanFrame& f : p.on_sync(0, t * kMs)) {
        EXPECT_EQ(f.id, 0x185u);
        at.push_back(t);
      }
  }
  EXPECT_EQ(at, (std::vector<std::int64_t>{30, 60, 90}));
}

TEST(PdoPublisher, SynchronousCyclicCarriesTheLatestSample) {
  PdoPublisher p = only(kTpdoAccel, sync(1));
  EXPECT_TRUE(p.on_sync(0, 0).empty());  // no sample yet
  PdoSample s = sample();
  p.on_sample(s, 1 * kMs);
  s.accel.ax_g = -0.5;  // -5000 = 0xEC78
  p.on_sample(s, 2 * kMs);
  EXPECT_EQ(p.on_sync(0, 3 * kMs),
            std::vector<CanFrame>{frame(0x285, {0x78, 0xEC, 0x3C, 0xF6, 0x10, 0x27, 0xC4, 0x09})});
  EXPECT_EQ(p.on_sync(0, 4 * kMs).size(), 1u);
}

TEST(PdoPublisher, SyncStartWaitsForTheMatchingCounter) {
  PdoPublisher p = only(kTpdoTilt, sync(3, 2));
  p.on_sample(sample(), 0);
  std::vector<int> sent_on;
  for (std::uint8_t counter = 1; counter <= 11; ++counter)
    if (!p.on_sync(counter, counter * 10 * kMs).empty()) sent_on.push_back(counter);
  // Counter 2 is SYNC 1: frames on SYNC 3, 6, 9 from there = counters 4, 7, 10.
  EXPECT_EQ(sent_on, (std::vector<int>{4, 7, 10}));
}

TEST(PdoPublisher, SyncStartWithTypeOneSendsFromTheMatch) {
  PdoPublisher p = only(kTpdoTilt, sync(1, 3));
  p.on_sample(sample(), 0);
  std::vector<int> sent_on;
  for (std::uint8_t counter : {1, 2, 3, 4, 5, 1, 2})
    if (!p.on_sync(counter, 0).empty()) sent_on.push_back(counter);
  EXPECT_EQ(sent_on, (std::vector<int>{3, 4, 5, 1, 2}));
}

TEST(PdoPublisher, SyncStartIgnoredWhenTheSyncHasNoCounter) {
  PdoPublisher p = only(kTpdoTilt, sync(2, 7));
  p.on_sample(sample(), 0);
  std::vector<int> sent_on;
  for (int n = 1; n <= 6; ++n)
    if (!p.on_sync(0, n * 10 * kMs).empty()) sent_on.push_back(n);
  EXPECT_EQ(sent_on, (std::vector<int>{2, 4, 6}));
}

TEST(PdoPublisher, SynchronousAcyclicAlarmOnTheSyncAfterAChange) {
  PdoPublisher p = only(kTpdoAlarm, sync(0));
  p.on_sample(sample(), 0);
  EXPECT_TRUE(p.on_sync(0, 10 * kMs).empty());  // no change yet
  EXPECT_TRUE(p.on_sample(with_alarm(0x01), 12 * kMs).empty());
  EXPECT_TRUE(p.on_sample(sample(), 15 * kMs).empty());
  EXPECT_EQ(p.on_sync(0, 20 * kMs),
            std::vector<CanFrame>{frame(0x485, {0xF4, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x08})});
  EXPECT_TRUE(p.on_sync(0, 30 * kMs).empty());
}

TEST(PdoPublisher, SynchronousAcyclicTiltWhenThePayloadChanges) {
  PdoPublisher p = only(kTpdoTilt, sync(0));
  p.on_sample(sample(), 0);
  EXPECT_EQ(p.on_sync(0, 10 * kMs).size(), 1u);  // the first one after reset
  p.on_sample(sample(), 11 * kMs);
  EXPECT_TRUE(p.on_sync(0, 20 * kMs).empty());  // same angles and status
  PdoSample s = sample();
  s.tilt.status = 0x03;
  p.on_sample(s, 21 * kMs);
  const auto out = p.on_sync(0, 30 * kMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].data[4], 0x03);
  EXPECT_EQ(out[0].data[5], 0x01);  // second frame: counter 1
}

TEST(PdoPublisher, SynchronousRawOnlyWhileStreaming) {
  PdoPublisher p = only(kTpdoRaw, sync(1));
  p.on_sample(sample(), 0);
  EXPECT_TRUE(p.on_sync(0, 1 * kMs).empty());
  p.on_sample(with_raw(7), 2 * kMs);
  // CRC-8/SAE-J1850 over 85 03 64 00 FF FF 00 40 07: 0xA9 (the same Python bit loop as above).
  EXPECT_EQ(p.on_sync(0, 3 * kMs),
            std::vector<CanFrame>{frame(0x385, {0x64, 0x00, 0xFF, 0xFF, 0x00, 0x40, 0x07, 0xA9})});
}

TEST(PdoPublisher, EventDrivenTpdosIgnoreSync) {
  PdoPublisher p = only(kTpdoTilt, event(10));
  p.on_sample(sample(), 0);
  EXPECT_TRUE(p.on_sync(0, 1 * kMs).empty());
  EXPECT_TRUE(p.on_sync(5, 2 * kMs).empty());
}

TEST(PdoPublisher, InvalidCobIdSuppressesThePdo) {
  PdoPublisher p(5);
  TpdoComm tilt = p.comm(kTpdoTilt);
  tilt.cob_id |= PdoPublisher::kCobIdInvalid;
  ASSERT_TRUE(p.check_change(kTpdoTilt, tilt).ok());
  p.configure(kTpdoTilt, tilt, 0);
  TpdoComm accel = p.comm(kTpdoAccel);
  accel.cob_id |= PdoPublisher::kCobIdInvalid;
  accel.transmission_type = 1;
  p.configure(kTpdoAccel, accel, 0);
  p.reset(0);
  int alarms = 0;
  for (int t = 0; t <= 50; ++t) {
    for (const CanFrame& f : p.on_sample(with_alarm(t % 2), t * kMs)) {
      EXPECT_EQ(f.id, 0x485u);
      ++alarms;
    }
    EXPECT_TRUE(p.on_sync(0, t * kMs).empty());
  }
  EXPECT_EQ(alarms, 51);  // only the valid Alarm TPDO, on every change
}

TEST(PdoPublisher, ConfiguredCobIdCarriesItsOwnCrc) {
  PdoPublisher p = only(kTpdoTilt, event(10));
  TpdoComm c = p.comm(kTpdoTilt);
  c.cob_id |= PdoPublisher::kCobIdInvalid;  // the CAN-ID changes only while invalid
  ASSERT_TRUE(p.check_change(kTpdoTilt, c).ok());
  p.configure(kTpdoTilt, c, 0);
  c.cob_id = 0x800001A0u;
  ASSERT_TRUE(p.check_change(kTpdoTilt, c).ok());
  p.configure(kTpdoTilt, c, 0);
  c.cob_id = 0x1A0u;
  ASSERT_TRUE(p.check_change(kTpdoTilt, c).ok());
  p.configure(kTpdoTilt, c, 0);
  EXPECT_EQ(p.on_sample(sample(), 0),
            std::vector<CanFrame>{frame(0x1A0, {0x64, 0x00, 0x06, 0xFF, 0x01, 0x00, 0x00, 0x7F})});
}

TEST(PdoPublisher, DefaultCobIdsFollowTheNodeId) {
  PdoPublisher p(5);
  TpdoComm raw = p.comm(kTpdoRaw);
  raw.cob_id = 0x80000390u;
  p.configure(kTpdoRaw, raw, 0);
  p.set_node(9);
  EXPECT_EQ(p.comm(kTpdoTilt).cob_id, 0x189u);
  EXPECT_EQ(p.comm(kTpdoAccel).cob_id, 0x289u);
  EXPECT_EQ(p.comm(kTpdoRaw).cob_id, 0x80000390u);  // configured: stays
  EXPECT_EQ(p.comm(kTpdoAlarm).cob_id, 0x489u);
  p.reset(0);
  const auto out = p.on_sample(sample(), 0);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].id, 0x189u);
  EXPECT_TRUE(protocol::decode_tilt(9, out[0]).ok());
}

TEST(PdoPublisher, CheckRefusesBadValues) {
  TpdoComm c = PdoPublisher::default_comm(kTpdoTilt, 5);
  EXPECT_TRUE(PdoPublisher::check(kTpdoTilt, c).ok());
  EXPECT_EQ(PdoPublisher::check(4, c).error(), Error::kNoObject);
  EXPECT_EQ(PdoPublisher::check(-1, c).error(), Error::kNoObject);
  for (int type : {0, 1, 120, 240, 254, 255}) {
    c.transmission_type = static_cast<std::uint8_t>(type);
    EXPECT_TRUE(PdoPublisher::check(kTpdoTilt, c).ok()) << type;
  }
  for (int type : {241, 245, 251, 252, 253}) {  // reserved, and RTR-only (unsupported)
    c.transmission_type = static_cast<std::uint8_t>(type);
    EXPECT_EQ(PdoPublisher::check(kTpdoTilt, c).error(), Error::kOutOfRange) << type;
  }
  c = PdoPublisher::default_comm(kTpdoTilt, 5);
  c.sync_start = 240;
  EXPECT_TRUE(PdoPublisher::check(kTpdoTilt, c).ok());
  c.sync_start = 241;
  EXPECT_EQ(PdoPublisher::check(kTpdoTilt, c).error(), Error::kOutOfRange);
  c = PdoPublisher::default_comm(kTpdoTilt, 5);
  const auto cob = [&](std::uint32_t v) {
    c.cob_id = v;
    return PdoPublisher::check(kTpdoTilt, c);
  };
  EXPECT_TRUE(cob(0x40000185u).ok());                       // no RTR: fine
  EXPECT_TRUE(cob(0xC0000185u).ok());                       // invalid, no RTR
  EXPECT_EQ(cob(0x20000185u).error(), Error::kOutOfRange);  // 29-bit
  EXPECT_EQ(cob(0x00000985u).error(), Error::kOutOfRange);  // bit 11
  EXPECT_EQ(cob(0x00000000u).error(), Error::kOutOfRange);  // NMT
  EXPECT_EQ(cob(0x00000585u).error(), Error::kOutOfRange);  // SDO tx
  EXPECT_EQ(cob(0x00000705u).error(), Error::kOutOfRange);  // heartbeat
  EXPECT_TRUE(cob(0x80000705u).ok());                       // parked while invalid
}

TEST(PdoPublisher, CheckChangeGuardsAValidPdo) {
  PdoPublisher p(5);
  TpdoComm c = p.comm(kTpdoTilt);
  c.cob_id = 0x1A0;
  EXPECT_EQ(p.check_change(kTpdoTilt, c).error(), Error::kDeviceState);
  c = p.comm(kTpdoTilt);
  c.inhibit_100us = 10;
  EXPECT_EQ(p.check_change(kTpdoTilt, c).error(), Error::kDeviceState);
  c = p.comm(kTpdoTilt);
  c.sync_start = 1;
  EXPECT_EQ(p.check_change(kTpdoTilt, c).error(), Error::kDeviceState);
  c = p.comm(kTpdoTilt);
  c.transmission_type = 1;  // type and event timer may change while valid
  c.event_timer_ms = 20;
  EXPECT_TRUE(p.check_change(kTpdoTilt, c).ok());
  c = p.comm(kTpdoTilt);
  c.transmission_type = 252;
  EXPECT_EQ(p.check_change(kTpdoTilt, c).error(), Error::kOutOfRange);
  // Invalid first, then anything goes.
  c = p.comm(kTpdoTilt);
  c.cob_id |= PdoPublisher::kCobIdInvalid;
  p.configure(kTpdoTilt, c, 0);
  c.cob_id = 0x1A0;
  c.inhibit_100us = 10;
  c.sync_start = 1;
  EXPECT_TRUE(p.check_change(kTpdoTilt, c).ok());
}

TEST(PdoPublisher, AllFourTpdosDueAtOnceComeInTpdoOrder) {
  // The defaults, all four due in the first call: Tilt and Accel on their timers, Raw (a session
  // streams) and Alarm (a change) on change. One frame each, in TPDO order (bytes as in the
  // tests above: the same data, every counter 0).
  PdoPublisher p(5);
  p.reset(0);
  PdoSample s = with_alarm(0x01);
  s.raw = protocol::Raw{100, -1, 16384, 0x34};
  EXPECT_EQ(p.on_sample(s, 0), (std::vector<CanFrame>{
                                   frame(0x185, {0x64, 0x00, 0x06, 0xFF, 0x01, 0x00, 0x00, 0xAF}),
                                   frame(0x285, {0x88, 0x13, 0x3C, 0xF6, 0x10, 0x27, 0xC4, 0x09}),
                                   frame(0x385, {0x64, 0x00, 0xFF, 0xFF, 0x00, 0x40, 0x34, 0xC4}),
                                   frame(0x485, {0xF4, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x08}),
                               }));
}

TEST(PdoPublisher, ResetRestartsSchedulesButKeepsCounters) {
  PdoPublisher p = only(kTpdoTilt, event(10));
  EXPECT_EQ(run(p, sample(), 0, 25), (std::vector<std::int64_t>{0, 10, 20}));
  p.reset(27 * kMs);
  const auto out = p.on_sample(sample(), 27 * kMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].data[5], 3);
  EXPECT_EQ(run(p, sample(), 28, 50), (std::vector<std::int64_t>{37, 47}));
}

}  // namespace
}  // namespace inclino::device
