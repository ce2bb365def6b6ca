#include "device/security/security.hpp"

#include <openssl/crypto.h>
#include <openssl/rand.h>

#include <stdexcept>

namespace inclino::device {

using protocol::Error;

namespace {

bool rand_seed(crypto::Seed& seed) {
  return RAND_bytes(seed.data(), static_cast<int>(seed.size())) == 1;
}

}  // namespace

SecurityAccess::SecurityAccess(Secret secret, std::uint32_t serial, SeedSource seeds)
    : secret_(std::move(secret)),
      serial_(serial),
      seeds_(seeds ? std::move(seeds) : SeedSource(rand_seed)) {
  if (secret_.empty()) throw std::invalid_argument("SecurityAccess: empty secret");
  if (!seeds) {
    // OpenSSL sets up its DRBG and fetches SHA-256 on first use: measured 120-180 ms and 10 ms
    // in the emulated test guest (4 ms natively), against 0.1 ms afterwards. Done here, at boot,
    // so that the first seed request is answered in an SDO transfer's time (sixteen units
    // unlocking together used to spend it at once). The seed drawn here is never issued.
    crypto::Seed discard{};
    (void)rand_seed(discard);
    (void)crypto::unlock_key(secret_.bytes(), serial_, discard);
  }
}

bool SecurityAccess::locked_out(std::int64_t now_us) const {
  return lockout_until_us_ && now_us < *lockout_until_us_;
}

protocol::Result<crypto::Seed> SecurityAccess::request_seed(std::int64_t now_us) {
  if (locked_out(now_us)) return Error::kRateLimited;
  if (outstanding_seed_ && now_us - seed_issued_us_ < kSeedValidUs) return *outstanding_seed_;
  outstanding_seed_.reset();
  if (last_new_seed_us_ && now_us - *last_new_seed_us_ < kSeedIntervalUs)
    return Error::kRateLimited;
  crypto::Seed seed{};
  if (!seeds_(seed)) return Error::kGeneral;
  outstanding_seed_ = seed;
  seed_issued_us_ = now_us;
  last_new_seed_us_ = now_us;
  return seed;
}

protocol::Status SecurityAccess::submit_key(std::span<const std::uint8_t> key,
                                            std::int64_t now_us) {
  if (locked_out(now_us)) return Error::kRateLimited;
  if (lockout_until_us_) {  // the lockout has passed: a fresh start
    lockout_until_us_.reset();
    wrong_in_a_row_ = 0;
  }
  if (outstanding_seed_ && now_us - seed_issued_us_ >= kSeedValidUs) outstanding_seed_.reset();
  if (!outstanding_seed_) return Error::kDeviceState;
  const crypto::Seed seed = *outstanding_seed_;
  outstanding_seed_.reset();  // one attempt per seed
  if (key.size() != crypto::kKeyBytes) return Error::kLengthMismatch;

  const auto expected = crypto::unlock_key(secret_.bytes(), serial_, seed);
  if (CRYPTO_memcmp(expected.data(), key.data(), expected.size()) != 0) {
    ++bad_keys_total_;
    if (++wrong_in_a_row_ >= kMaxWrongKeys) lockout_until_us_ = now_us + kLockoutUs;
    return Error::kBadKey;
  }
  wrong_in_a_row_ = 0;
  unlocked_ = true;
  unlocked_at_us_ = now_us;
  last_protected_us_ = now_us;
  return protocol::Ok{};
}

void SecurityAccess::protected_write(std::int64_t now_us) {
  if (unlocked(now_us)) last_protected_us_ = now_us;
}

void SecurityAccess::relock() {
  unlocked_ = false;
  outstanding_seed_.reset();
}

bool SecurityAccess::unlocked(std::int64_t now_us) const {
  return unlocked_ && now_us - last_protected_us_ < kIdleRelockUs &&
         now_us - unlocked_at_us_ < kLifetimeUs;
}

}  // namespace inclino::device
