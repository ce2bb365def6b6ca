// Kernel SocketCAN raw socket (PF_CAN, SOCK_RAW, CAN_RAW) on one interface, and the decoder of
// the kernel's error message frames into bus events (the table is at the top of socketcan.cpp).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "bus/can_iface.hpp"

namespace inclino::bus {

// Turns SocketCAN error message frames (linux/can/error.h) into bus events, remembering the
// controller's fault-confinement state (ISO 11898-1: error active, error passive, bus off; the
// "warning" level is part of error active) so that each change is reported once. Pure.
class ErrorFrameDecoder {
 public:
  enum class State : std::uint8_t { kErrorActive, kErrorPassive, kBusOff };
  // The events of one error frame: can_id as read (CAN_ERR_FLAG and class bits), its 8 data
  // bytes, its reception time. Frames without CAN_ERR_FLAG give nothing.
  std::vector<BusEvent> decode(std::uint32_t can_id, const std::array<std::uint8_t, 8>& data,
                               std::int64_t time_us);
  // The controller's state as far as the frames decoded so far tell.
  State state() const { return state_; }

 private:
  State state_ = State::kErrorActive;
};

class SocketCan final : public CanIface {
 public:
  // Opens and binds a raw socket on `iface`; throws std::runtime_error naming the interface.
  explicit SocketCan(const std::string& iface);
  ~SocketCan() override;
  SocketCan(const SocketCan&) = delete;
  SocketCan& operator=(const SocketCan&) = delete;

  BusStatus send(const CanFrame& frame) override;
  BusStatus receive(RxFrame& out, int timeout_ms) override;
  BusStatus set_filters(const std::vector<CanFilter>& filters) override;
  std::string name() const override { return iface_; }
  std::string last_error() const override;
  // Subscribes to the controller's error frames (CAN_RAW_ERR_FILTER: CAN_ERR_CRTL,
  // CAN_ERR_BUSOFF, CAN_ERR_RESTARTED) and queues socket queue drops as kRxOverrun.
  BusStatus report_events(bool on) override;
  std::optional<BusEvent> take_event() override;
  // Also receive the frames this socket sent (CAN_RAW_RECV_OWN_MSGS).
  void receive_own(bool on);
  // Frames the kernel dropped because this socket's receive queue was full, as last reported
  // with a received frame (SO_RXQ_OVFL); counted whether or not events are reported.
  std::uint32_t rx_dropped() const { return rx_dropped_.load(); }
  // The file descriptor, for poll() loops.
  int fd() const { return fd_; }

 private:
  void set_error(std::string text);
  void queue_event(const BusEvent& event);

  std::string iface_;
  int fd_ = -1;
  mutable std::mutex error_mutex_;  // send and receive may run in different threads
  std::string last_error_;
  std::atomic<bool> events_on_{false};
  std::atomic<std::uint32_t> rx_dropped_{0};
  ErrorFrameDecoder decoder_;  // used by receive() only
  std::mutex event_mutex_;
  std::deque<BusEvent> events_;
};

}  // namespace inclino::bus
