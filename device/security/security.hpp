// Security access of SPEC §4 (0x2300), one channel's (SDO or Modbus) seed-and-key state machine
// with the time passed in (monotonic microseconds), so it is tested without clocks. After ISO
// 14229-1 SecurityAccess (0x27): one seed outstanding at a time, attempts counted, delays.
//
//   event                         condition                              result
//   seed read (0x2300:1)          locked out                             kRateLimited
//                                 a seed outstanding, < 5 s old          the same seed again
//                                 last new seed < 1 s ago                kRateLimited
//                                 otherwise                              a new random 16-byte seed
//   key write (0x2300:2)          locked out                             kRateLimited
//                                 no seed outstanding (or > 5 s old)     kDeviceState
//                                 key != unlock_key(secret, serial, seed) kBadKey; 3rd in a row:
//                                                                        10 s lockout
//                                 right key                              unlocked
//                                 (the seed is consumed by the attempt, right or wrong)
//   protected write               unlocked                               idle timer restarts
//   unlocked(now)                 60 s since the last protected write,   false (relocked)
//                                 or 30 min since the unlock
//   relock()                      0x2300:3 = 0, a store, the end of a    locked, seed dropped
//                                 calibration session, NMT reset
//
// Reads and unprotected writes never extend the unlock: a master polling the bus cannot keep a
// forgotten unlock alive. The key binds the unit's serial (crypto/security_key.hpp), so a
// recorded seed/key pair never opens another unit, and a 128-bit seed never repeats.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>

#include "crypto/secret.hpp"
#include "crypto/security_key.hpp"
#include "protocol/error.hpp"

namespace inclino::device {

using crypto::load_secret_file;
using crypto::Secret;
using crypto::SecretFileError;

class SecurityAccess {
 public:
  static constexpr int kMaxWrongKeys = 3;
  static constexpr std::int64_t kLockoutUs = 10'000'000;
  static constexpr std::int64_t kIdleRelockUs = 60'000'000;
  static constexpr std::int64_t kLifetimeUs = 30 * 60'000'000LL;
  static constexpr std::int64_t kSeedValidUs = 5'000'000;
  static constexpr std::int64_t kSeedIntervalUs = 1'000'000;

  // Fills a seed; returns false when no randomness is available. Default: RAND_bytes.
  using SeedSource = std::function<bool(crypto::Seed& seed)>;

  // `secret` must not be empty (a device without a secret never unlocks: it has no
  // SecurityAccess, every protected write aborts kLocked). `serial` is 0x1018:4.
  SecurityAccess(Secret secret, std::uint32_t serial, SeedSource seeds = {});

  // 0x2300:1 read: the outstanding seed or a new one (table above).
  protocol::Result<crypto::Seed> request_seed(std::int64_t now_us);
  // 0x2300:2 write: Ok and unlocked, or kBadKey, kRateLimited, kDeviceState (no seed),
  // kLengthMismatch (not 16 bytes).
  protocol::Status submit_key(std::span<const std::uint8_t> key, std::int64_t now_us);
  // A protected write of this channel succeeded: restarts the idle timer.
  void protected_write(std::int64_t now_us);
  // Relocks and drops any outstanding seed.
  void relock();
  // Whether protected writes are allowed at now_us.
  bool unlocked(std::int64_t now_us) const;
  // Whether keys and seeds are refused at now_us.
  bool locked_out(std::int64_t now_us) const;
  // Wrong keys received since the start (for the 0x2500:6 counter).
  std::uint64_t bad_keys_total() const { return bad_keys_total_; }
  // The shared secret (the HMAC key of the Raw window MAC too).
  const Secret& secret() const { return secret_; }
  std::uint32_t serial() const { return serial_; }

 private:
  Secret secret_;
  std::uint32_t serial_;
  SeedSource seeds_;
  std::optional<crypto::Seed> outstanding_seed_;
  std::int64_t seed_issued_us_ = 0;
  std::optional<std::int64_t> last_new_seed_us_;
  int wrong_in_a_row_ = 0;
  std::optional<std::int64_t> lockout_until_us_;
  bool unlocked_ = false;
  std::int64_t unlocked_at_us_ = 0;
  std::int64_t last_protected_us_ = 0;
  std::uint64_t bad_keys_total_ = 0;
};

}  // namespace inclino::device
