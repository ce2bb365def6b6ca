// CiA 305 LSS master; the fastscan steps, the timing rule and the sources are at the top of
// lss_master.hpp.
#include "gateway/master/lss_master.hpp"

#include <algorithm>

#include "gateway/common.hpp"
#include "protocol/frames.hpp"
#include "protocol/object_dictionary.hpp"

namespace inclino::gateway {

namespace P = protocol;

// --- Fastscan: the pure state machine -----------------------------------------------------------

Fastscan::Fastscan(FastscanPlan plan) : plan_(plan) {}

void Fastscan::emit(std::uint8_t bit_checked, std::uint8_t lss_next) {
  request_ = P::encode_fastscan(id_number_, bit_checked, sub_, lss_next);
  ++steps_;
}

P::CanFrame Fastscan::start() {
  steps_ = 0;
  found_ = {};
  sub_ = 0;
  id_number_ = 0;
  phase_ = Phase::kConfirm;
  emit(P::kLssFastscanConfirm, 0);
  return request_;
}

void Fastscan::begin_number(std::uint8_t sub) {
  sub_ = sub;
  const auto next = static_cast<std::uint8_t>((sub + 1) % 4);
  if (plan_[sub]) {
    id_number_ = *plan_[sub];
    phase_ = Phase::kCheck;
    emit(0, next);
    return;
  }
  id_number_ = 0;
  bit_ = 31;
  phase_ = Phase::kScan;
  emit(bit_, sub);
}

Fastscan::Status Fastscan::step(bool answered) {
  switch (phase_) {
    case Phase::kConfirm:
      if (!answered) {
        phase_ = Phase::kDone;
        return Status::kNoneFound;
      }
      begin_number(0);
      return Status::kSend;
    case Phase::kScan:
      if (!answered) id_number_ |= 1u << bit_;  // nobody has a 0 here: the bit is 1
      if (bit_ == 0) {
        phase_ = Phase::kCheck;
        emit(0, static_cast<std::uint8_t>((sub_ + 1) % 4));
      } else {
        --bit_;
        emit(bit_, sub_);
      }
      return Status::kSend;
    case Phase::kCheck:
      if (!answered) {
        phase_ = Phase::kDone;
        return Status::kLost;
      }
      found_[sub_] = id_number_;
      if (sub_ == 3) {
        phase_ = Phase::kDone;
        return Status::kFound;
      }
      begin_number(static_cast<std::uint8_t>(sub_ + 1));
      return Status::kSend;
    case Phase::kDone:
      break;
  }
  return Status::kNoneFound;
}

std::string lss_result_text(P::LssCommand command, const LssResult& result) {
  if (!result.answered) return "no answer";
  if (result.error == P::kLssOk) return "ok";
  std::string meaning = "unknown error";
  if (result.error == P::kLssImplementationError) {
    meaning = "implementation specific error " + std::to_string(result.spec_error);
  } else if (command == P::kLssConfigureNodeId && result.error == P::kLssNodeIdOutOfRange) {
    meaning = "node-ID out of range";
  } else if (command == P::kLssConfigureBitTiming && result.error == P::kLssBitTimingNotSupported) {
    meaning = "bit rate not supported";
  } else if (command == P::kLssStoreConfiguration && result.error == P::kLssStoreNotSupported) {
    meaning = "store configuration not supported";
  } else if (command == P::kLssStoreConfiguration && result.error == P::kLssStoreAccessError) {
    meaning = "storage media access error";
  }
  return "error " + std::to_string(result.error) + " (" + meaning + ")";
}

// --- LssMaster: the services over the bus -------------------------------------------------------

LssMaster::LssMaster(bus::CanIface& bus, int timeout_ms, Clock clock)
    : bus_(bus), timeout_ms_(timeout_ms), clock_(std::move(clock)) {
  // LSS answers and boot-ups (0x700..0x77F: mask 0x780).
  bus_.set_filters({{P::kLssSlaveId, 0x7FF}, {P::kHeartbeatBase, 0x780}});
}

std::int64_t LssMaster::now_us() const {
  return clock_ ? clock_() : steady_us();
}

void LssMaster::note_frame(const bus::RxFrame& rx) {
  const int node = P::node_of(P::kHeartbeatBase, rx.frame);
  if (node != 0 && rx.frame.dlc == 1 && rx.frame.data[0] == 0x00) boot_ups_.push_back(node);
}

void LssMaster::drain() {
  for (;;) {
    bus::RxFrame rx;
    const auto s = bus_.receive(rx, 0);
    if (s == bus::BusStatus::kEvent) {
      while (bus_.take_event()) {
      }
      continue;
    }
    if (s != bus::BusStatus::kOk) return;
    if (rx.frame.id == P::kLssSlaveId)
      ++stale_answers_;
    else
      note_frame(rx);
  }
}

bool LssMaster::send(const P::CanFrame& frame) {
  drain();
  ++requests_;
  if (bus_.send(frame) == bus::BusStatus::kOk) return true;
  last_error_ = "send failed on " + bus_.name() + ": " + bus_.last_error();
  return false;
}

std::vector<P::LssResponse> LssMaster::collect(std::int64_t deadline_us,
                                               std::optional<std::uint8_t> stop_at) {
  std::vector<P::LssResponse> answers;
  for (;;) {
    const auto left_us = deadline_us - now_us();
    if (left_us <= 0) break;
    bus::RxFrame rx;
    const auto s = bus_.receive(rx, static_cast<int>((left_us + 999) / 1000));
    if (s == bus::BusStatus::kEvent) {
      while (bus_.take_event()) {
      }
      continue;
    }
    if (s == bus::BusStatus::kTimeout) continue;  // the loop's clock check ends the window
    if (s != bus::BusStatus::kOk) {
      last_error_ = "receive failed on " + bus_.name() + ": " + bus_.last_error();
      break;
    }
    if (rx.frame.id != P::kLssSlaveId) {
      note_frame(rx);
      continue;
    }
    const auto r = P::parse_lss_response(rx.frame);
    if (!r) continue;
    answers.push_back(*r);
    if (stop_at && r->command == *stop_at) break;
  }
  return answers;
}

std::optional<P::LssResponse> LssMaster::exchange(const P::CanFrame& request, std::uint8_t reply,
                                                  int timeout_ms) {
  if (!send(request)) return std::nullopt;
  const auto answers = collect(now_us() + std::int64_t{timeout_ms} * 1000, reply);
  for (const auto& a : answers)
    if (a.command == reply) return a;
  return std::nullopt;
}

FastscanOutcome LssMaster::fastscan(const FastscanPlan& plan) {
  Fastscan scan(plan);
  P::CanFrame request = scan.start();
  FastscanOutcome out;
  for (;;) {
    bool answered = false;
    if (send(request)) {
      // The whole window, whoever answers first: later copies belong to this step too.
      for (const auto& a : collect(now_us() + timeout_ms_ * 1000LL, std::nullopt))
        answered = answered || a.command == P::kLssIdentifySlave;
    }
    const auto status = scan.step(answered);
    if (status == Fastscan::Status::kSend) {
      request = scan.request();
      continue;
    }
    out.status = status;
    out.steps = scan.steps();
    out.address = scan.found();
    out.lost_at_sub = scan.lss_sub();
    return out;
  }
}

bool LssMaster::switch_global(P::LssMode mode) {
  return send(P::encode_switch_state_global(mode));
}

bool LssMaster::switch_selective(const P::LssNumbers& address) {
  const auto frames = P::encode_switch_state_selective(address);
  for (std::size_t i = 0; i + 1 < frames.size(); ++i)
    if (!send(frames[i])) return false;
  return exchange(frames[3], P::kLssSwitchSelectiveResponse, timeout_ms_).has_value();
}

LssResult LssMaster::configure_node_id(std::uint8_t node_id) {
  LssResult r;
  if (const auto a =
          exchange(P::encode_configure_node_id(node_id), P::kLssConfigureNodeId, timeout_ms_))
    r = {true, a->error, a->spec_error};
  return r;
}

LssResult LssMaster::store_configuration() {
  LssResult r;
  if (const auto a =
          exchange(P::encode_store_configuration(), P::kLssStoreConfiguration, store_timeout_ms_))
    r = {true, a->error, a->spec_error};
  return r;
}

std::vector<std::uint32_t> LssMaster::inquire(P::LssCommand command) {
  std::vector<std::uint32_t> values;
  if (!send(P::encode_lss_command(command))) return values;
  for (const auto& a : collect(now_us() + timeout_ms_ * 1000LL, std::nullopt)) {
    if (a.command != command) continue;
    values.push_back(command == P::kLssInquireNodeId ? a.node_id : a.number);
  }
  return values;
}

bool LssMaster::wait_boot_up(int node, int timeout_ms) {
  drain();
  const std::int64_t deadline_us = now_us() + std::int64_t{timeout_ms} * 1000;
  for (;;) {
    const auto it = std::find(boot_ups_.begin(), boot_ups_.end(), node);
    if (it != boot_ups_.end()) {
      boot_ups_.erase(it);
      return true;
    }
    if (now_us() >= deadline_us) return false;
    (void)collect(std::min<std::int64_t>(deadline_us, now_us() + 10000), std::nullopt);
  }
}

bool LssMaster::send_nmt(P::NmtCommand command, int node) {
  drain();
  if (bus_.send(P::encode_nmt(command, static_cast<std::uint8_t>(node))) == bus::BusStatus::kOk)
    return true;
  last_error_ = "send failed on " + bus_.name() + ": " + bus_.last_error();
  return false;
}

// --- the procedures -----------------------------------------------------------------------------

namespace {

const char* kNumberNames[4] = {"vendor-ID", "product-code", "revision-number", "serial-number"};

std::string lost_text(const FastscanOutcome& f, int timeout_ms) {
  return std::string("fastscan lost the slave at the check of its ") +
         kNumberNames[f.lost_at_sub & 3] + " (an answer later than the window of " +
         std::to_string(timeout_ms) +
         " ms, or a unit left the bus): retry with a longer --timeout-ms";
}

}  // namespace

AssignOutcome assign(LssMaster& master, int first_node, const FastscanPlan& plan,
                     int boot_timeout_ms,
                     const std::function<void(const LssAssignment&)>& on_unit) {
  AssignOutcome out;
  for (int node = first_node;; ++node) {
    const auto f = master.fastscan(plan);
    out.steps += f.steps;
    if (f.status == Fastscan::Status::kNoneFound) break;
    if (f.status == Fastscan::Status::kLost) {
      master.switch_global(P::kLssModeWaiting);
      out.ok = false;
      out.error = lost_text(f, master.timeout_ms());
      break;
    }
    const auto id = static_cast<std::uint8_t>(node);
    const auto configured = master.configure_node_id(id);
    LssResult stored;
    if (configured.ok()) stored = master.store_configuration();
    // Back to waiting in any case; with a node-ID configured the unit now boots with it.
    master.switch_global(P::kLssModeWaiting);
    if (!configured.ok() || !stored.ok()) {
      out.ok = false;
      out.error = "unit with serial " + std::to_string(f.address[3]) +
                  (configured.ok() ? ": store configuration: " +
                                         lss_result_text(P::kLssStoreConfiguration, stored)
                                   : ": configure node-ID " + std::to_string(node) + ": " +
                                         lss_result_text(P::kLssConfigureNodeId, configured));
      break;
    }
    LssAssignment a{f.address, node, master.wait_boot_up(node, boot_timeout_ms)};
    out.assigned.push_back(a);
    if (on_unit) on_unit(a);
    if (!a.booted) {
      out.ok = false;
      out.error = "node " + std::to_string(node) + " (serial " + std::to_string(f.address[3]) +
                  ") sent no boot-up within " + std::to_string(boot_timeout_ms) + " ms";
    }
  }
  return out;
}

std::vector<P::LssNumbers> scan_all(LssMaster& master, const FastscanPlan& plan, bool& lost,
                                    int& steps,
                                    const std::function<void(const P::LssNumbers&)>& on_unit) {
  std::vector<P::LssNumbers> found;
  lost = false;
  steps = 0;
  for (;;) {
    const auto f = master.fastscan(plan);
    steps += f.steps;
    if (f.status != Fastscan::Status::kFound) {
      lost = f.status == Fastscan::Status::kLost;
      break;
    }
    found.push_back(f.address);
    if (on_unit) on_unit(f.address);
  }
  if (!found.empty() || lost) master.switch_global(P::kLssModeWaiting);
  return found;
}

SetIdOutcome set_node_id(LssMaster& master, const P::LssNumbers& address, int node,
                         int boot_timeout_ms) {
  SetIdOutcome out;
  if (!master.switch_selective(address)) {
    out.error = "no unit answered switch state selective for serial " + std::to_string(address[3]) +
                " (vendor, product, revision as given)";
    return out;
  }
  const auto old = master.inquire(P::kLssInquireNodeId);
  if (old.size() == 1) out.old_node = static_cast<int>(old[0]);
  const auto configured = master.configure_node_id(static_cast<std::uint8_t>(node));
  LssResult stored;
  if (configured.ok()) stored = master.store_configuration();
  master.switch_global(P::kLssModeWaiting);
  if (!configured.ok()) {
    out.error = "configure node-ID " + std::to_string(node) + ": " +
                lss_result_text(P::kLssConfigureNodeId, configured);
    return out;
  }
  if (!stored.ok()) {
    out.error = "store configuration: " + lss_result_text(P::kLssStoreConfiguration, stored);
    return out;
  }
  if (out.old_node == node) {
    out.ok = true;  // nothing changes: no reset, no boot-up
    return out;
  }
  if (out.old_node >= 1 && out.old_node <= 127) {
    // A configured unit applies the new node-ID at its next reset communication.
    out.reset_sent = master.send_nmt(P::NmtCommand::kResetCommunication, out.old_node);
  }
  out.booted = master.wait_boot_up(node, boot_timeout_ms);
  out.ok = out.booted;
  if (!out.booted)
    out.error = "no boot-up of node " + std::to_string(node) + " within " +
                std::to_string(boot_timeout_ms) + " ms";
  return out;
}

FastscanPlan inclino_identity_plan() {
  auto id = [](const protocol::OdHandle& h) { return static_cast<std::uint32_t>(h.default_value); };
  return {id(protocol::od::kVendorId), id(protocol::od::kProductCode), id(protocol::od::kRevision),
          std::nullopt};
}

}  // namespace inclino::gateway
