// The Raw-window check (the equation and rules at the top of gateway/calibrate/raw_stream.hpp).
#include "gateway/calibrate/raw_stream.hpp"

#include <fmt/format.h>

#include <array>

namespace inclino::gateway {

std::uint32_t RawStream::add(const protocol::Raw& raw) {
  const auto expected_counter = static_cast<std::uint8_t>(next_seq_);
  const auto delta = static_cast<std::uint8_t>(raw.sample_counter - expected_counter);
  if (any_ && delta == 0xFF) {  // the counter of the last frame again
    ++repeated_, ++window_faults_;
    return next_seq_ - 1;
  }
  lost_ += delta;
  window_faults_ += delta;
  const std::uint32_t seq = next_seq_ + delta;
  next_seq_ = seq + 1;
  any_ = true;
  samples_.push_back({seq, raw.ax_lsb, raw.ay_lsb, raw.az_lsb});
  return seq;
}

bool RawStream::anchor(std::uint32_t end_seq) {
  if (!any_) return false;
  const std::uint32_t newest = next_seq_ - 1;
  const std::uint32_t low = end_seq - 64;
  const std::uint32_t target = low + static_cast<std::uint8_t>(newest - low);
  const std::uint32_t shift = target - newest;  // a multiple of 256
  if (shift == 0) return false;
  for (Sample& sample : samples_) sample.seq += shift;
  next_seq_ += shift;
  if (static_cast<std::int32_t>(shift) > 0) lost_ += shift;
  ++window_faults_;
  return true;
}

std::string RawStream::check_report(std::span<const std::uint8_t> secret, std::uint32_t serial,
                                    std::uint32_t token, std::span<const std::uint8_t> report) {
  if (report.size() != crypto::kRawReportBytes)
    return fmt::format("the Raw window report (0x2200:4) is {} bytes, not {}", report.size(),
                       crypto::kRawReportBytes);
  const auto bytes = report.first<crypto::kRawReportBytes>();
  if (!crypto::verify_report(secret, serial, token, bytes))
    return "the MAC of the Raw window (0x2200:4) is wrong: the Raw stream or its report was "
           "altered or forged";
  const crypto::RawWindow device = crypto::decode_window(bytes.first<crypto::kRawWindowBytes>());
  const std::uint32_t end = device.first_seq + device.count;
  crypto::RawWindow own{window_start_, 0, {}};
  for (const Sample& s : samples_) {
    if (static_cast<std::int32_t>(s.seq - device.first_seq) < 0) continue;
    if (static_cast<std::int32_t>(s.seq - end) >= 0) break;
    crypto::add_sample(own, s.ax, s.ay, s.az);
  }
  std::string why;
  if (device.first_seq != window_start_) {
    why = fmt::format("the device's Raw window starts at sample {}, the gateway's at {}",
                      device.first_seq, window_start_);
  } else if (own.count != device.count || own.sum != device.sum) {
    why = fmt::format(
        "the device sent {} Raw samples (sums {}, {}, {} LSB), the gateway received {} (sums "
        "{}, {}, {} LSB)",
        device.count, device.sum[0], device.sum[1], device.sum[2], own.count, own.sum[0],
        own.sum[1], own.sum[2]);
  }
  if (window_faults_ != 0)
    why += fmt::format("{}{} Raw frames lost, corrupt (CRC) or repeated in this window",
                       why.empty() ? "" : "; ", window_faults_);
  // The next window starts after this one, accepted or not.
  while (!samples_.empty() && static_cast<std::int32_t>(samples_.front().seq - end) < 0)
    samples_.pop_front();
  window_start_ = end;
  window_faults_ = 0;
  return why;
}

}  // namespace inclino::gateway
