// CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF, MSB first), one byte at a time:
//   crc' = T[crc ^ b],  T[v] = v * x^8 mod P(x)   (GF(2) polynomials, P = x^8 + x^4 + x^3 + x^2 +
//   1)
// T is linear over GF(2) (T[a ^ b] = T[a] ^ T[b]), so after n bytes b_0..b_(n-1) from init I:
//   crc_n = T^n[I ^ b_0] ^ T^(n-1)[b_1] ^ ... ^ T^1[b_(n-1)]
// with T^k the table applied k times. The E2E CRC's nine bytes (ID low, ID high, data 0..6) are
// nine independent look-ups in T^9..T^1 XORed together, instead of a chain of nine dependent
// ones: the same value (tests/protocol/e2e_crc_table_test.cpp pins it to a bit-serial reference).
#include "protocol/e2e.hpp"

#include <array>

// The tables are protocol/e2e_tables.hpp's (shared with e2e_crc_le, the register form).

namespace inclino::protocol {

namespace {

constexpr const auto& kCrc8Table = detail::kCrc8Pow[0];  // T
constexpr const auto& kPow = detail::kCrc8Pow;           // kPow[k - 1] = T^k

}  // namespace

std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes) {
  std::uint8_t crc = 0xFF;
  for (const std::uint8_t byte : bytes) crc = kCrc8Table[crc ^ byte];
  return static_cast<std::uint8_t>(crc ^ 0xFF);
}

std::uint8_t e2e_crc(std::uint32_t can_id, std::span<const std::uint8_t, 7> data) {
  // crc8_sae_j1850 over (id & 0xFF), (id >> 8) & 0xFF, data[0..6], as nine independent look-ups.
  const auto id_lo = static_cast<std::uint8_t>(0xFF ^ (can_id & 0xFF));  // I ^ b_0
  const auto id_hi = static_cast<std::uint8_t>((can_id >> 8) & 0xFF);
  const auto a = static_cast<std::uint8_t>(kPow[8][id_lo] ^ kPow[7][id_hi] ^ kPow[6][data[0]]);
  const auto b = static_cast<std::uint8_t>(kPow[5][data[1]] ^ kPow[4][data[2]] ^ kPow[3][data[3]]);
  const auto c = static_cast<std::uint8_t>(kPow[2][data[4]] ^ kPow[1][data[5]] ^ kPow[0][data[6]]);
  return static_cast<std::uint8_t>(a ^ b ^ c ^ 0xFF);
}

void e2e_protect(CanFrame& frame, std::uint8_t counter) {
  frame.dlc = 8;
  frame.data[5] = static_cast<std::uint8_t>(counter % kCounterModulo);
  frame.data[7] = e2e_crc(frame.id, std::span<const std::uint8_t, 7>(frame.data.data(), 7));
}

E2eVerdict E2eChecker::check(const CanFrame& frame, std::int64_t now_us) {
  if (frame.dlc != 8 || frame.rtr || frame.extended) return {E2eStatus::kMalformed, 0};
  const std::uint8_t counter = frame.data[5];
  if (counter >= kCounterModulo) return {E2eStatus::kMalformed, 0};
  if (e2e_crc(frame.id, std::span<const std::uint8_t, 7>(frame.data.data(), 7)) != frame.data[7])
    return {E2eStatus::kCrcError, 0};

  const auto [it, first] = streams_.try_emplace(frame.id);
  Stream& s = it->second;
  if (!first && timeout_us_ > 0 && now_us - s.last_good_us > timeout_us_) {
    s = Stream{CounterStream{true, counter}, now_us};
    return {E2eStatus::kTimedOut, 0};
  }
  const E2eVerdict verdict = advance_counter(s.counter, counter, kCounterModulo);
  if (verdict.status != E2eStatus::kRepeated) s.last_good_us = now_us;  // a repeat: unchanged
  return verdict;
}

bool E2eChecker::timed_out(std::uint32_t can_id, std::int64_t now_us) const {
  const auto it = streams_.find(can_id);
  return timeout_us_ > 0 && it != streams_.end() && now_us - it->second.last_good_us > timeout_us_;
}

const char* to_string(E2eStatus status) {
  switch (status) {
    case E2eStatus::kOk:
      return "ok";
    case E2eStatus::kRepeated:
      return "repeated";
    case E2eStatus::kLost:
      return "lost";
    case E2eStatus::kCrcError:
      return "crc-error";
    case E2eStatus::kMalformed:
      return "malformed";
    case E2eStatus::kTimedOut:
      return "timed-out";
  }
  return "unknown";
}

}  // namespace inclino::protocol
