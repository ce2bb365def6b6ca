// End-to-end protection of the Tilt and Alarm frames (the AUTOSAR E2E Profile 1 idea):
// a 4-bit alive counter 0..14 and a CRC-8/SAE-J1850 over the CAN ID (low byte first) and
// bytes 0..6, carried in byte 7. The receiver-side checker classifies each frame.
#pragma once

#include <cstdint>
#include <map>
#include <span>

#include "protocol/can_frame.hpp"
#include "protocol/e2e_tables.hpp"

namespace inclino::protocol {

// CRC-8/SAE-J1850: poly 0x1D, init 0xFF, xorout 0xFF, no reflection. check("123456789") = 0x4B.
std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes);

// The E2E CRC of a protected frame: CRC-8 over (id & 0xFF), (id >> 8) & 0xFF, data[0..6].
std::uint8_t e2e_crc(std::uint32_t can_id, std::span<const std::uint8_t, 7> data);

// e2e_crc with data[i] = bits 8i..8i+7 of `data_le` (i = 0..6; bits 56..63 ignored): the same
// value from a register, nine independent look-ups in T^9..T^1 (protocol/e2e_tables.hpp) XORed.
inline std::uint8_t e2e_crc_le(std::uint32_t can_id, std::uint64_t data_le) {
  const auto& t = detail::kCrc8Pow;
  const auto at = [data_le](int i) {
    return static_cast<std::size_t>((data_le >> (8 * i)) & 0xFF);
  };
  const std::size_t id_lo = 0xFF ^ (can_id & 0xFF);  // init ^ b_0
  const std::size_t id_hi = (can_id >> 8) & 0xFF;
  const unsigned a = t[8][id_lo] ^ t[7][id_hi] ^ t[6][at(0)];
  const unsigned b = t[5][at(1)] ^ t[4][at(2)] ^ t[3][at(3)];
  const unsigned c = t[2][at(4)] ^ t[1][at(5)] ^ t[0][at(6)];
  return static_cast<std::uint8_t>(a ^ b ^ c ^ 0xFF);
}

// The alive counter runs 0..14 and wraps to 0 (15 is never sent).
inline constexpr std::uint8_t kCounterModulo = 15;
// The counter that follows `counter`: (counter + 1) mod 15, without the division for a counter
// below 14 (every counter a sender keeps is 0..14: counter + 1 or 0).
constexpr std::uint8_t next_counter(std::uint8_t counter) {
  if (counter < kCounterModulo - 1) return static_cast<std::uint8_t>(counter + 1);
  return static_cast<std::uint8_t>((counter + 1) % kCounterModulo);
}

// Fills byte 5 low nibble (counter) and byte 7 (CRC) of an 8-byte protected frame in place.
void e2e_protect(CanFrame& frame, std::uint8_t counter);

// How a received protected frame relates to the stream so far.
enum class E2eStatus : std::uint8_t {
  kOk,         // CRC good, counter is the next one (or first frame of the stream)
  kRepeated,   // CRC good, same counter as the last accepted frame: a stuck or echoed sender
  kLost,       // CRC good, counter jumped: `lost` frames are missing; the checker resyncs
  kCrcError,   // CRC wrong: the frame is discarded, the state is unchanged
  kMalformed,  // not 8 bytes, or counter nibble 15 / high nibble set: discarded
  kTimedOut,   // CRC good but the stream had been silent longer than the timeout: resync
};

// A checker's verdict on one frame.
struct E2eVerdict {
  E2eStatus status = E2eStatus::kOk;
  std::uint8_t lost = 0;  // frames missing before this one (kLost only), 1..modulo - 2
  // Only kOk frames carry data a receiver may use (SPEC §4: reject repeats and jumps).
  bool usable() const { return status == E2eStatus::kOk; }
  friend bool operator==(const E2eVerdict&, const E2eVerdict&) = default;
};

// One stream's alive counter: the counter of its last accepted frame, once it has one.
struct CounterStream {
  bool seen = false;
  std::uint8_t counter = 0;
};

// Classifies the counter c (0..modulo - 1) of a stream's next frame, one whose CRC was good, and
// updates the stream: kOk for its first frame or c = last + 1 (mod modulo); kRepeated for
// c = last (the stream unchanged); otherwise kLost with lost = (c - last - 1) mod modulo, and the
// stream resyncs on c. The one counter check of E2eChecker and of the log decoder.
constexpr E2eVerdict advance_counter(CounterStream& stream, std::uint8_t counter, int modulo) {
  if (!stream.seen) {
    stream = CounterStream{true, counter};
    return {E2eStatus::kOk, 0};
  }
  const int delta = (counter - stream.counter + modulo) % modulo;
  if (delta == 0) return {E2eStatus::kRepeated, 0};
  stream.counter = counter;
  if (delta == 1) return {E2eStatus::kOk, 0};
  return {E2eStatus::kLost, static_cast<std::uint8_t>(delta - 1)};
}

// Receiver-side checker: per CAN ID (so per node and per protected frame) it tracks the last
// counter and the time of the last good frame. Time is passed in, in microseconds.
class E2eChecker {
 public:
  // timeout_us: a stream silent for longer than this is timed out (0 disables timeouts).
  explicit E2eChecker(std::int64_t timeout_us) : timeout_us_(timeout_us) {}

  // Classifies one received protected frame at now_us and updates the stream's state.
  E2eVerdict check(const CanFrame& frame, std::int64_t now_us);
  // True when the stream of `can_id` has had a good frame and none for longer than the timeout.
  bool timed_out(std::uint32_t can_id, std::int64_t now_us) const;
  // Forgets every stream.
  void reset() { streams_.clear(); }

 private:
  struct Stream {
    CounterStream counter;
    std::int64_t last_good_us = 0;
  };
  std::int64_t timeout_us_;
  std::map<std::uint32_t, Stream> streams_;
};

// A short name ("ok", "lost").
const char* to_string(E2eStatus status);

}  // namespace inclino::protocol
