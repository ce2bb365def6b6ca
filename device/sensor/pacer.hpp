// Deadline pacing for the sensor loop: tick k is due at start + k * period on CLOCK_MONOTONIC,
// so the schedule never drifts however long each iteration takes. An iteration that overruns by
// more than a whole period skips the missed ticks (counted) instead of bursting to catch up.
#pragma once

#include <cstdint>

namespace inclino::device {

class Pacer {
 public:
  // period_us > 0; start_us is the monotonic time of tick 0.
  Pacer(std::int64_t period_us, std::int64_t start_us);
  // The monotonic time at which the next tick is due.
  std::int64_t next_due_us() const { return next_us_; }
  // Call once the due time has passed (now_us >= next_due_us()); advances the schedule and
  // returns how many ticks were skipped because the caller was late by whole periods.
  std::uint64_t advance(std::int64_t now_us);
  std::uint64_t ticks() const { return ticks_; }
  std::uint64_t skipped() const { return skipped_; }

 private:
  std::int64_t period_us_;
  std::int64_t next_us_;
  std::uint64_t ticks_ = 0;
  std::uint64_t skipped_ = 0;
};

// Sleeps until the monotonic time due_us (absolute, clock_nanosleep TIMER_ABSTIME).
void sleep_until_monotonic_us(std::int64_t due_us);
// The current CLOCK_MONOTONIC time in microseconds.
std::int64_t monotonic_now_us();

}  // namespace inclino::device
