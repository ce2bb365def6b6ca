// The batch's shared SDO budget (the model at the top of gateway/sdo_budget.hpp).
#include "gateway/sdo_budget.hpp"

#include <algorithm>
#include <cmath>

namespace inclino::gateway {

SdoBudget::SdoBudget(double limit_bits_per_s, std::int64_t window_ms)
    : limit_bits_per_s_(limit_bits_per_s), window_ms_(window_ms < 1 ? 1 : window_ms) {}

std::int64_t SdoBudget::set_streams(int unit, double bits_per_s, std::int64_t now_ms) {
  double& mine = streams_[unit];
  if (bits_per_s > mine) {
    expire(now_ms);
    const double raised = std::max(streams_max(), streams_total_ + bits_per_s - mine);
    if (const auto wait_ms = wait_for(0, raised, now_ms); wait_ms > 0) return wait_ms;
  }
  streams_total_ += bits_per_s - mine;
  mine = bits_per_s;
  if (!totals_.empty() && totals_.back().first == now_ms)
    totals_.back().second = streams_total_;
  else
    totals_.emplace_back(now_ms, streams_total_);
  return 0;
}

void SdoBudget::expire(std::int64_t now_ms) {
  const std::int64_t start_ms = now_ms - window_ms_;  // the window is (start_ms, now_ms]
  while (!admitted_.empty() && admitted_.front().first <= start_ms) {
    admitted_in_window_ -= admitted_.front().second;
    admitted_.pop_front();
  }
  // A total is still in force at the window's start while the next one came after it.
  while (totals_.size() > 1 && totals_[1].first <= start_ms) totals_.pop_front();
}

double SdoBudget::streams_max() const {
  double m = streams_total_;
  for (const auto& t : totals_) m = std::max(m, t.second);
  return m;
}

int SdoBudget::allowed_beside(double streams_max) const {
  const double window_s = static_cast<double>(window_ms_) / 1000.0;
  return static_cast<int>(std::floor((limit_bits_per_s_ - streams_max) * window_s / kSdoFrameBits));
}

std::int64_t SdoBudget::wait_for(int frames, double streams_max, std::int64_t now_ms) const {
  const int allowed = allowed_beside(streams_max);
  if (admitted_in_window_ + frames <= allowed || admitted_in_window_ == 0) return 0;
  // The earliest time at which enough admitted frames have left the window (all of them when
  // the request is larger than the budget).
  int in_window = admitted_in_window_;
  for (const auto& [at_ms, n] : admitted_) {
    in_window -= n;
    if (in_window + frames <= allowed || in_window == 0)
      return std::max<std::int64_t>(1, at_ms + window_ms_ - now_ms);
  }
  return 1;  // not reached: the loop ends with in_window == 0
}

int SdoBudget::frames_allowed(std::int64_t now_ms) {
  expire(now_ms);
  return allowed_beside(streams_max());
}

std::int64_t SdoBudget::admit(int frames, std::int64_t now_ms) {
  expire(now_ms);
  if (const auto wait_ms = wait_for(frames, streams_max(), now_ms); wait_ms > 0) return wait_ms;
  admitted_.emplace_back(now_ms, frames);
  admitted_in_window_ += frames;
  return 0;
}

}  // namespace inclino::gateway
