// An in-process CAN bus for fast unit tests: every frame sent by one endpoint is delivered to
// every other endpoint whose filters pass it, as on a real bus (no echo to the sender).
// Bus events (can_iface.hpp) are injected by the test with inject_event(); each endpoint that
// reports events gets them in order with its frames, as SocketCan does: receive() returns
// kEvent when it reaches one, then take_event() hands it over.
// Thread-safe; never a substitute for the vcan tests.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <memory>
#include <mutex>
#include <vector>

#include "bus/can_iface.hpp"

namespace inclino::bus {

class MemoryBus {
 public:
  MemoryBus() = default;
  MemoryBus(const MemoryBus&) = delete;
  MemoryBus& operator=(const MemoryBus&) = delete;
  // A new endpoint on this bus. The bus must outlive it.
  std::unique_ptr<CanIface> open();
  // Closes the bus: pending and future receives return kClosed.
  void close();
  // Frames carried so far.
  std::uint64_t frames_sent() const;
  // Queues `event` on every endpoint that reports events (report_events(true)), after the
  // frames already queued there; a time_us of 0 becomes now. Returns how many endpoints got it.
  std::size_t inject_event(const BusEvent& event);

 private:
  class Endpoint;
  friend class Endpoint;
  void deliver(const Endpoint* from, const CanFrame& frame);
  void detach(Endpoint* endpoint);

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Endpoint*> endpoints_;
  bool closed_ = false;
  std::uint64_t frames_ = 0;
};

}  // namespace inclino::bus
