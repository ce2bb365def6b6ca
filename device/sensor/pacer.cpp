#include "device/sensor/pacer.hpp"

#include <cerrno>
#include <ctime>
#include <stdexcept>

namespace inclino::device {

Pacer::Pacer(std::int64_t period_us, std::int64_t start_us)
    : period_us_(period_us), next_us_(start_us) {
  if (period_us <= 0) throw std::invalid_argument("Pacer: period must be positive");
}

std::uint64_t Pacer::advance(std::int64_t now_us) {
  ++ticks_;
  next_us_ += period_us_;
  std::uint64_t missed = 0;
  if (now_us >= next_us_) {
    missed = static_cast<std::uint64_t>((now_us - next_us_) / period_us_) + 1;
    next_us_ += static_cast<std::int64_t>(missed) * period_us_;
  }
  skipped_ += missed;
  return missed;
}

std::int64_t monotonic_now_us() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

void sleep_until_monotonic_us(std::int64_t due_us) {
  timespec ts{};
  ts.tv_sec = due_us / 1000000;
  ts.tv_nsec = (due_us % 1000000) * 1000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace inclino::device
