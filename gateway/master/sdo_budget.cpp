// The batch's shared SDO budget (the model at the top of gateway/master/sdo_budget.hpp).
//
// The windows holding t are (s, s + W] for s in [t - W, t). As s grows, a window loses its oldest
// stream bits and admitted frames and gains stream bits after t at the future rate; between two
// events (an admission, a change of the stream total) its content is linear in s, so the fullest
// window is found at the events: on the piece (b_k, b_k+1) the content runs from its value just
// after b_k (b_k's frames left out) to its value just before b_k+1 (b_k+1's frames in).
#include "gateway/master/sdo_budget.hpp"

#include <algorithm>
#include <cmath>

namespace inclino::gateway {

SdoBudget::SdoBudget(double limit_bits_per_s, std::int64_t window_ms)
    : limit_bits_per_s_(limit_bits_per_s), window_ms_(window_ms < 1 ? 1 : window_ms) {}

void SdoBudget::expire(std::int64_t now_ms) {
  const std::int64_t start_ms = now_ms - window_ms_;  // windows holding now start at or after it
  while (!admitted_.empty() && admitted_.front().first <= start_ms) {
    admitted_in_window_ -= admitted_.front().second;
    admitted_.pop_front();
  }
  // A total is still in force at start_ms while the next one came after it.
  while (totals_.size() > 1 && totals_[1].first <= start_ms) totals_.pop_front();
  std::erase_if(stopped_ms_, [&](const auto& u) { return u.second <= start_ms; });
}

double SdoBudget::reserve_bits_of(int units) {
  return static_cast<double>(kReserveFramesPerUnit) * units * kSdoFrameBits;
}

int SdoBudget::reserve_units(int extra) const {
  int n = extra + static_cast<int>(stopped_ms_.size());
  for (const auto& [unit, bits] : streams_) n += bits > 0 ? 1 : 0;
  return n;
}

double SdoBudget::fullest(double future_bits_per_s, int units, std::int64_t now_ms,
                          double threshold_bits, std::int64_t* clear_ms) const {
  const std::int64_t start_ms = now_ms - window_ms_;
  const double reserve_bits = reserve_bits_of(units);
  // Swept from now back to the window's start over the events b (the start, every admission and
  // change of the total after it, now): past_bits = the streams' bits from b to now,
  // frames_from = the frames admitted at or after b.
  double past_bits = 0;
  int frames_from = 0;
  auto adm = admitted_.rbegin();
  auto tot = totals_.rbegin();
  double fullest_bits = 0;
  double before_next = 0;  // the content just before the previous event (its frames in)
  std::int64_t next = now_ms;
  *clear_ms = 0;
  for (std::int64_t b = now_ms;;) {
    int frames_at = 0;
    if (adm != admitted_.rend() && adm->first == b) frames_at = (adm++)->second;
    frames_from += frames_at;
    const double future_bits =
        future_bits_per_s * static_cast<double>(b + window_ms_ - now_ms) / 1000.0;
    const double before = past_bits + future_bits + reserve_bits +
                          static_cast<double>(frames_from) * kSdoFrameBits;  // s -> b from below
    const double after = before - static_cast<double>(frames_at) * kSdoFrameBits;  // s = b
    // The piece (b, next) runs linearly from `after` to before_next; s = now is no window, so at
    // now only the limit from below counts.
    const double piece = b == now_ms ? before : std::max(after, before_next);
    if (piece > threshold_bits && *clear_ms == 0) {
      // The latest offending piece: the windows over the threshold start before s_over; they
      // have all left once now - W reaches it.
      double s_over = static_cast<double>(next);
      if (b != now_ms && before_next <= threshold_bits)
        s_over = static_cast<double>(b) +
                 (after - threshold_bits) / (after - before_next) * static_cast<double>(next - b);
      *clear_ms = static_cast<std::int64_t>(std::ceil(s_over)) + window_ms_;
    }
    fullest_bits = std::max(fullest_bits, piece);
    before_next = before;
    next = b;
    if (b <= start_ms) break;
    // The event before b, and the stream total in force from it to b.
    std::int64_t prev = start_ms;
    if (adm != admitted_.rend()) prev = std::max(prev, adm->first);
    auto t = tot;
    while (t != totals_.rend() && t->first >= b) ++t;
    if (t != totals_.rend()) prev = std::max(prev, t->first);
    while (tot != totals_.rend() && tot->first > prev) ++tot;
    const double rate = tot != totals_.rend() ? tot->second : 0.0;
    past_bits += rate * static_cast<double>(b - prev) / 1000.0;
    b = prev;
  }
  return fullest_bits;
}

std::int64_t SdoBudget::wait_for(int frames, double future_bits_per_s, int units,
                                 std::int64_t now_ms) const {
  const double window_s = static_cast<double>(window_ms_) / 1000.0;
  const double limit_bits = limit_bits_per_s_ * window_s;
  const double threshold = limit_bits - static_cast<double>(frames) * kSdoFrameBits;
  std::int64_t clear_ms = 0;
  if (fullest(future_bits_per_s, units, now_ms, threshold, &clear_ms) <= threshold) return 0;
  // A window wholly after now holds the streams and the reserve: when they alone leave no room,
  // waiting cannot help; the request goes when no other SDO frame is in the window.
  const double later = future_bits_per_s * window_s + reserve_bits_of(units);
  if (later > threshold) {
    if (admitted_in_window_ == 0) return 0;
    return std::max<std::int64_t>(1, admitted_.back().first + window_ms_ - now_ms);
  }
  return std::max<std::int64_t>(1, clear_ms - now_ms);
}

std::int64_t SdoBudget::set_streams(int unit, double bits_per_s, std::int64_t now_ms) {
  expire(now_ms);
  double& mine = streams_[unit];
  if (bits_per_s > mine) {
    const bool counted = mine > 0 || stopped_ms_.contains(unit);
    const double raised = streams_total_ + bits_per_s - mine;
    // The wait assumes the raised streams from now on; each ms of waiting leaves less of them in
    // the windows, so the rise may fit sooner: asked again within kRiseRecheckMs.
    if (const auto wait_ms = wait_for(0, raised, reserve_units(counted ? 0 : 1), now_ms);
        wait_ms > 0)
      return std::min(wait_ms, kRiseRecheckMs);
  }
  if (bits_per_s <= 0 && mine > 0) stopped_ms_[unit] = now_ms;
  if (bits_per_s > 0) stopped_ms_.erase(unit);
  streams_total_ += bits_per_s - mine;
  mine = bits_per_s;
  if (!totals_.empty() && totals_.back().first == now_ms)
    totals_.back().second = streams_total_;
  else
    totals_.emplace_back(now_ms, streams_total_);
  return 0;
}

int SdoBudget::frames_allowed(std::int64_t now_ms) {
  expire(now_ms);
  std::int64_t clear_ms = 0;
  const double used = fullest(streams_total_, reserve_units(0), now_ms, 0, &clear_ms);
  const double limit_bits = limit_bits_per_s_ * static_cast<double>(window_ms_) / 1000.0;
  return static_cast<int>(std::floor((limit_bits - used) / kSdoFrameBits));
}

std::int64_t SdoBudget::admit(int frames, std::int64_t now_ms) {
  expire(now_ms);
  if (const auto wait_ms = wait_for(frames, streams_total_, reserve_units(0), now_ms); wait_ms > 0)
    return wait_ms;
  if (!admitted_.empty() && admitted_.back().first == now_ms)
    admitted_.back().second += frames;
  else
    admitted_.emplace_back(now_ms, frames);
  admitted_in_window_ += frames;
  return 0;
}

}  // namespace inclino::gateway
