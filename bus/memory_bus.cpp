#include "bus/memory_bus.hpp"

#include <algorithm>
#include <chrono>
#include <variant>

namespace inclino::bus {

namespace {
std::int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool passes(const std::vector<CanFilter>& filters, const CanFrame& frame) {
  if (filters.empty()) return true;
  return std::any_of(filters.begin(), filters.end(),
                     [&](const CanFilter& f) { return (frame.id & f.mask) == (f.id & f.mask); });
}
}  // namespace

class MemoryBus::Endpoint final : public CanIface {
 public:
  explicit Endpoint(MemoryBus& bus) : bus_(bus) {}
  ~Endpoint() override { bus_.detach(this); }

  BusStatus send(const CanFrame& frame) override {
    {
      std::lock_guard lock(bus_.mutex_);
      if (bus_.closed_) return BusStatus::kClosed;
    }
    bus_.deliver(this, frame);
    return BusStatus::kOk;
  }

  BusStatus receive(RxFrame& out, int timeout_ms) override {
    std::unique_lock lock(bus_.mutex_);
    auto ready = [&] { return bus_.closed_ || !queue_.empty(); };
    if (timeout_ms < 0) {
      bus_.cv_.wait(lock, ready);
    } else if (!bus_.cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), ready)) {
      return BusStatus::kTimeout;
    }
    if (queue_.empty()) return BusStatus::kClosed;
    auto item = std::move(queue_.front());
    queue_.pop_front();
    if (auto* event = std::get_if<BusEvent>(&item)) {
      events_.push_back(*event);
      return BusStatus::kEvent;
    }
    out = std::get<RxFrame>(item);
    return BusStatus::kOk;
  }

  BusStatus set_filters(const std::vector<CanFilter>& filters) override {
    std::lock_guard lock(bus_.mutex_);
    filters_ = filters;
    return BusStatus::kOk;
  }

  std::string name() const override { return "mem"; }
  std::string last_error() const override { return {}; }

  BusStatus report_events(bool on) override {
    std::lock_guard lock(bus_.mutex_);
    events_on_ = on;
    if (!on) {
      events_.clear();
      std::erase_if(queue_, [](const Item& i) { return std::holds_alternative<BusEvent>(i); });
    }
    return BusStatus::kOk;
  }

  std::optional<BusEvent> take_event() override {
    std::lock_guard lock(bus_.mutex_);
    if (events_.empty()) return std::nullopt;
    BusEvent e = events_.front();
    events_.pop_front();
    return e;
  }

  // Called with the bus mutex held.
  void push(const CanFrame& frame, std::int64_t time_us) {
    if (passes(filters_, frame)) queue_.push_back(RxFrame{frame, time_us});
  }

  // Called with the bus mutex held; false when this endpoint does not report events.
  bool push_event(const BusEvent& event) {
    if (!events_on_) return false;
    queue_.push_back(event);
    return true;
  }

 private:
  using Item = std::variant<RxFrame, BusEvent>;
  MemoryBus& bus_;
  std::vector<CanFilter> filters_;
  std::deque<Item> queue_;  // frames and events in the order they arrived
  bool events_on_ = false;
  std::deque<BusEvent> events_;  // reached by receive(), not taken yet
};

std::unique_ptr<CanIface> MemoryBus::open() {
  auto endpoint = std::make_unique<Endpoint>(*this);
  std::lock_guard lock(mutex_);
  endpoints_.push_back(endpoint.get());
  return endpoint;
}

void MemoryBus::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
}

std::uint64_t MemoryBus::frames_sent() const {
  std::lock_guard lock(mutex_);
  return frames_;
}

void MemoryBus::deliver(const Endpoint* from, const CanFrame& frame) {
  {
    std::lock_guard lock(mutex_);
    const auto t = now_us();
    for (auto* e : endpoints_)
      if (e != from) e->push(frame, t);
    ++frames_;
  }
  cv_.notify_all();
}

std::size_t MemoryBus::inject_event(const BusEvent& event) {
  std::size_t reached = 0;
  {
    std::lock_guard lock(mutex_);
    BusEvent e = event;
    if (e.time_us == 0) e.time_us = now_us();
    for (auto* endpoint : endpoints_)
      if (endpoint->push_event(e)) ++reached;
  }
  cv_.notify_all();
  return reached;
}

void MemoryBus::detach(Endpoint* endpoint) {
  std::lock_guard lock(mutex_);
  endpoints_.erase(std::remove(endpoints_.begin(), endpoints_.end(), endpoint), endpoints_.end());
}

}  // namespace inclino::bus
