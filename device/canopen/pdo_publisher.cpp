#include "device/canopen/pdo_publisher.hpp"

#include <algorithm>

#include "protocol/e2e.hpp"
#include "protocol/nmt.hpp"

namespace inclino::device {

namespace P = protocol;

namespace {

constexpr std::uint32_t kCanIdMask = 0x7FF;
constexpr std::uint32_t kExtendedBit = 0x20000000u;
constexpr std::uint32_t kReservedMask = 0x1FFFF800u;  // bits 11..28 (11-bit CAN-ID)
constexpr std::uint8_t kTypeSyncAcyclic = 0;
constexpr std::uint8_t kTypeSyncMax = 240;
constexpr std::uint8_t kTypeEventLow = 254;

constexpr std::array<std::uint32_t, kTpdoCount> kBase = {P::kTiltBase, P::kAccelBase, P::kRawBase,
                                                         P::kAlarmBase};
constexpr std::array<std::uint16_t, kTpdoCount> kDefaultEventMs = {10, 100, 0, 0};

bool valid_tpdo(int tpdo) {
  return tpdo >= 0 && tpdo < kTpdoCount;
}

std::uint32_t default_can_id(int tpdo, int node) {
  return kBase[static_cast<std::size_t>(tpdo)] + static_cast<std::uint32_t>(node & 0x7F);
}

}  // namespace

PdoPublisher::PdoPublisher(int node) : node_(node) {
  for (int t = 0; t < kTpdoCount; ++t) comm_[t] = default_comm(t, node);
}

TpdoComm PdoPublisher::default_comm(int tpdo, int node) {
  TpdoComm c;
  if (!valid_tpdo(tpdo)) return c;
  c.cob_id = default_can_id(tpdo, node);
  c.transmission_type = kTypeEventLow;
  c.event_timer_ms = kDefaultEventMs[static_cast<std::size_t>(tpdo)];
  return c;
}

void PdoPublisher::set_node(int node) {
  for (int t = 0; t < kTpdoCount; ++t) {
    std::uint32_t& cob = comm_[t].cob_id;
    if ((cob & kCanIdMask) == default_can_id(t, node_))
      cob = (cob & ~kCanIdMask) | default_can_id(t, node);
  }
  node_ = node;
}

P::Status PdoPublisher::check(int tpdo, const TpdoComm& comm) {
  if (!valid_tpdo(tpdo)) return P::Error::kNoObject;
  if (comm.cob_id & (kExtendedBit | kReservedMask)) return P::Error::kOutOfRange;
  if ((comm.cob_id & kCobIdInvalid) == 0 && P::restricted_can_id(comm.cob_id & kCanIdMask))
    return P::Error::kOutOfRange;
  if (comm.transmission_type > kTypeSyncMax && comm.transmission_type < kTypeEventLow)
    return P::Error::kOutOfRange;
  if (comm.sync_start > kTypeSyncMax) return P::Error::kOutOfRange;
  return P::Ok{};
}

P::Status PdoPublisher::check_change(int tpdo, const TpdoComm& next) const {
  if (auto s = check(tpdo, next); !s) return s;
  const TpdoComm& now = comm_[tpdo];
  const bool both_valid = valid(tpdo) && (next.cob_id & kCobIdInvalid) == 0;
  if (both_valid && ((next.cob_id & kCanIdMask) != (now.cob_id & kCanIdMask) ||
                     next.inhibit_100us != now.inhibit_100us || next.sync_start != now.sync_start))
    return P::Error::kDeviceState;
  return P::Ok{};
}

void PdoPublisher::configure(int tpdo, const TpdoComm& comm, std::int64_t now_us) {
  if (!valid_tpdo(tpdo)) return;
  comm_[tpdo] = comm;
  sched_[tpdo] = Schedule{};
  sched_[tpdo].next_event_us = now_us;
}

void PdoPublisher::reset(std::int64_t now_us) {
  for (Schedule& s : sched_) {
    s = Schedule{};
    s.next_event_us = now_us;
  }
}

bool PdoPublisher::has_data(int tpdo) const {
  if ((paused_ >> tpdo) & 1u) return false;
  return has_sample_ && (tpdo != kTpdoRaw || raw_.has_value());
}

bool PdoPublisher::changed(int tpdo, const PdoSample& sample) const {
  switch (tpdo) {
    case kTpdoRaw:
      return sample.raw.has_value();
    case kTpdoAlarm:
      return sample.alarm_change.has_value();
    default: {  // Tilt, Accel: only synchronous acyclic TPDOs look at the payload
      if (comm_[tpdo].transmission_type != kTypeSyncAcyclic) return false;
      const auto& last = sched_[tpdo].last_data;
      if (!last) return true;
      const P::CanFrame f = build(tpdo);
      const std::size_t n = tpdo == kTpdoTilt ? 5 : 8;  // Tilt: angles and status, not E2E
      return !std::equal(f.data.begin(), f.data.begin() + n, last->begin());
    }
  }
}

P::CanFrame PdoPublisher::build(int tpdo) const {
  P::CanFrame f;
  switch (tpdo) {
    case kTpdoTilt: {
      P::Tilt t = tilt_;
      t.counter = tilt_counter_;
      f = P::encode_tilt(node_, t);
      break;
    }
    case kTpdoAccel:
      f = P::encode_accel(node_, accel_);
      break;
    case kTpdoRaw:
      f = P::encode_raw(node_, raw_.value_or(P::Raw{}));
      break;
    default: {
      P::Alarm a = alarm_;
      a.counter = alarm_counter_;
      f = P::encode_alarm(node_, a);
      break;
    }
  }
  const std::uint32_t id = comm_[tpdo].cob_id & kCanIdMask;
  if (f.id != id) {
    f.id = id;
    if (tpdo == kTpdoTilt) P::e2e_protect(f, tilt_counter_);
    if (tpdo == kTpdoAlarm) P::e2e_protect(f, alarm_counter_);
  }
  return f;
}

P::CanFrame PdoPublisher::send(int tpdo, std::int64_t now_us) {
  const P::CanFrame f = build(tpdo);
  if (tpdo == kTpdoTilt) tilt_counter_ = P::next_counter(tilt_counter_);
  if (tpdo == kTpdoAlarm) alarm_counter_ = P::next_counter(alarm_counter_);
  Schedule& s = sched_[tpdo];
  s.last_data = f.data;
  s.last_sent_us = now_us;
  s.pending = false;
  return f;
}

PdoFrames PdoPublisher::on_sample(const PdoSample& sample, std::int64_t now_us) {
  tilt_ = sample.tilt;
  accel_ = sample.accel;
  raw_ = sample.raw;
  paused_ = sample.paused;
  if (sample.alarm_change) alarm_ = *sample.alarm_change;
  has_sample_ = true;

  PdoFrames out;
  for (int t = 0; t < kTpdoCount; ++t) {
    if (!valid(t)) continue;
    const TpdoComm& c = comm_[t];
    Schedule& s = sched_[t];
    const bool change = changed(t, sample);
    if (c.transmission_type <= kTypeSyncMax) {
      if (c.transmission_type == kTypeSyncAcyclic && change) s.pending = true;
      continue;
    }
    // Event-driven (254, 255).
    if (!has_data(t)) {  // Raw outside a calibration session
      s.pending = false;
      continue;
    }
    const std::int64_t event_us = static_cast<std::int64_t>(c.event_timer_ms) * 1000;
    const bool timer_due = event_us > 0 && now_us >= s.next_event_us;
    if (change || timer_due) s.pending = true;
    if (!s.pending) continue;
    const std::int64_t inhibit_us = static_cast<std::int64_t>(c.inhibit_100us) * 100;
    if (s.last_sent_us && now_us - *s.last_sent_us < inhibit_us) continue;
    out.push_back(send(t, now_us));
    if (event_us > 0) {
      if (timer_due) {  // on the timer's grid; a late caller skips, never bursts
        s.next_event_us += event_us;
        if (s.next_event_us <= now_us) s.next_event_us = now_us + event_us;
      } else {  // a change restarts the maximum interval
        s.next_event_us = now_us + event_us;
      }
    }
  }
  return out;
}

PdoFrames PdoPublisher::on_sync(std::uint8_t counter, std::int64_t now_us) {
  PdoFrames out;
  for (int t = 0; t < kTpdoCount; ++t) {
    const TpdoComm& c = comm_[t];
    if (!valid(t) || c.transmission_type > kTypeSyncMax) continue;
    Schedule& s = sched_[t];
    if (c.transmission_type == kTypeSyncAcyclic) {
      if (s.pending && has_data(t)) out.push_back(send(t, now_us));
      s.pending = false;
      continue;
    }
    if (!s.sync_started) {
      if (c.sync_start != 0 && counter != 0 && counter != c.sync_start) continue;
      s.sync_started = true;
      s.sync_count = 0;
    }
    if (++s.sync_count < c.transmission_type) continue;
    s.sync_count = 0;
    if (has_data(t)) out.push_back(send(t, now_us));
  }
  return out;
}

}  // namespace inclino::device
