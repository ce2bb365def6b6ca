#include "gateway/master/nmt_master.hpp"

#include <chrono>

namespace inclino::gateway {

namespace P = protocol;

namespace {

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// The next heartbeat of `node`, or with `pdos` one of its TPDOs (operational) if that comes
// first; none within timeout_ms.
std::optional<P::NmtState> next_state(bus::CanIface& bus, int node, int timeout_ms, bool pdos) {
  const auto deadline = now_ms() + timeout_ms;
  for (;;) {
    const auto left = deadline - now_ms();
    if (left <= 0) return std::nullopt;
    bus::RxFrame rx;
    if (bus.receive(rx, static_cast<int>(left)) != bus::BusStatus::kOk) continue;
    if (pdos)
      for (const auto base : {P::kTiltBase, P::kAccelBase, P::kRawBase, P::kAlarmBase})
        if (P::node_of(base, rx.frame) == node) return P::NmtState::kOperational;
    if (P::node_of(P::kHeartbeatBase, rx.frame) != node) continue;
    if (const auto state = P::decode_heartbeat(node, rx.frame)) return *state;
  }
}

}  // namespace

std::optional<P::NmtState> heartbeat_state(bus::CanIface& bus, int node, int timeout_ms) {
  return next_state(bus, node, timeout_ms, false);
}

std::optional<P::NmtState> observed_state(bus::CanIface& bus, int node, int timeout_ms) {
  return next_state(bus, node, timeout_ms, true);
}

bool send_nmt(bus::CanIface& bus, P::NmtCommand command, int node) {
  return bus.send(P::encode_nmt(command, static_cast<std::uint8_t>(node))) == bus::BusStatus::kOk;
}

std::optional<P::NmtState> ensure_operational(bus::CanIface& bus, int node, int timeout_ms,
                                              bool& started) {
  started = false;
  auto state = observed_state(bus, node, timeout_ms);
  // A boot-up is followed by the state itself: wait for that.
  if (state == P::NmtState::kBootUp) state = observed_state(bus, node, timeout_ms);
  if (state != P::NmtState::kPreOperational) return state;
  if (!send_nmt(bus, P::NmtCommand::kStart, node)) return state;
  started = true;
  const auto deadline = now_ms() + timeout_ms;
  while (now_ms() < deadline) {
    state = heartbeat_state(bus, node, static_cast<int>(deadline - now_ms()));
    if (!state || *state == P::NmtState::kOperational) break;
  }
  return state;
}

}  // namespace inclino::gateway
