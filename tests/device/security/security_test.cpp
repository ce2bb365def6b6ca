// SecurityAccess (device/security/security.hpp), one channel's seed-and-key state machine with the time
// passed in, and the keys of crypto/security_key.hpp against independently computed vectors.
//
// Sources: RFC 2104 HMAC; Python's hmac/hashlib modules (/usr/bin/python3) and OpenSSL's command
// line for the vectors; ISO 14229-1 SecurityAccess (0x27) practice for the seed/attempt/delay
// rules the table at the top of device/security/security.hpp states.
#include "device/security/security.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>

#include "crypto/security_key.hpp"
#include "protocol/error.hpp"

namespace inclino::device {
namespace {

using protocol::Error;

std::vector<std::uint8_t> hex(const std::string& h) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < h.size(); i += 2) {
    out.push_back(static_cast<std::uint8_t>(std::stoul(h.substr(i, 2), nullptr, 16)));
  }
  return out;
}
std::string to_hex(std::span<const std::uint8_t> bytes) {
  std::string out;
  char b[3];
  for (const auto v : bytes) {
    std::snprintf(b, sizeof b, "%02x", v);
    out += b;
  }
  return out;
}

const std::string kSecretHex = "000102030405060708090a0b0c0d0e0f";
constexpr std::uint32_t kSerial = 0x12345678;

// Vectors computed independently of this code with OpenSSL's command line, e.g. for the first:
//   printf '\x78\x56\x34\x12' | openssl dgst -sha256 -mac HMAC
//       -macopt hexkey:000102030405060708090a0b0c0d0e0f
//   -> 7a2c1f9186dd4215...: key bytes 7a 2c 1f 91 on the wire, UNSIGNED32 0x911f2c7a.
// (The seed 0x12345678 goes on the wire little-endian: 78 56 34 12.) The legacy 32-bit key.
TEST(SecurityKey, MatchesOpensslCommandLineVectors) {
  EXPECT_EQ(crypto::security_key(hex(kSecretHex), 0x12345678u), 0x911f2c7au);
  // 64-byte secret ff fe .. c0, seed 0: printf '\x00\x00\x00\x00' | openssl dgst ... -> 169cfab7
  std::vector<std::uint8_t> s64;
  for (int i = 0; i < 64; ++i) s64.push_back(static_cast<std::uint8_t>(255 - i));
  EXPECT_EQ(crypto::security_key(s64, 0u), 0xb7fa9c16u);
  // 17-byte secret 0123456789abcdef0123456789abcdef01, seed 0xffffffff -> 3b6a03de
  EXPECT_EQ(crypto::security_key(hex("0123456789abcdef0123456789abcdef01"), 0xffffffffu),
            0xde036a3bu);
}

// unlock_key against /usr/bin/python3, run once by hand:
//   s = bytes.fromhex('00112233445566778899aabbccddeeff'*2); seed = bytes(range(16))
//   hmac.new(s, b'inclino-unlock-v2' + struct.pack('<I', serial) + seed,
//            hashlib.sha256).digest()[:16].hex()
// serial 0x12345678 -> 0eadbf8c4e99d1b00ecce439e0ec40c3, 0x12345679 -> 398b9b984a5721a1...
TEST(SecurityKey, UnlockKeyMatchesPythonHmacVectors) {
  const auto secret =
      hex("00112233445566778899aabbccddeeff"
          "00112233445566778899aabbccddeeff");
  crypto::Seed seed{};
  for (std::size_t i = 0; i < seed.size(); ++i) seed[i] = static_cast<std::uint8_t>(i);
  EXPECT_EQ(to_hex(crypto::unlock_key(secret, 0x12345678u, seed)),
            "0eadbf8c4e99d1b00ecce439e0ec40c3");
  EXPECT_EQ(to_hex(crypto::unlock_key(secret, 0x12345679u, seed)),
            "398b9b984a5721a128aa7f239ce79af9");
}

TEST(SecurityKey, WireBytesAreLittleEndian) {
  EXPECT_EQ(crypto::le_bytes(0x12345678u), (std::array<std::uint8_t, 4>{0x78, 0x56, 0x34, 0x12}));
  const std::array<std::uint8_t, 4> b{0x78, 0x56, 0x34, 0x12};
  EXPECT_EQ(crypto::from_le_bytes(b), 0x12345678u);
}

// The seed whose 16 bytes are all `v`.
crypto::Seed seed_of(std::uint8_t v) {
  crypto::Seed s;
  s.fill(v);
  return s;
}

// A seed source handing out seed_of(1), seed_of(2), ... in turn, counting its draws.
SecurityAccess::SeedSource counting(std::shared_ptr<int> draws) {
  return [draws](crypto::Seed& seed) {
    ++*draws;
    seed = seed_of(static_cast<std::uint8_t>(*draws));
    return true;
  };
}

SecurityAccess make(std::shared_ptr<int> draws = std::make_shared<int>(0)) {
  return SecurityAccess(Secret(hex(kSecretHex)), kSerial, counting(std::move(draws)));
}

crypto::Key key_for(const crypto::Seed& seed, std::uint32_t serial = kSerial) {
  return crypto::unlock_key(hex(kSecretHex), serial, seed);
}

constexpr std::int64_t kS = 1'000'000;  // one second in microseconds

TEST(Security, RightKeyUnlocks) {
  auto sec = make();
  EXPECT_FALSE(sec.unlocked(0));
  const auto seed = sec.request_seed(0);
  ASSERT_TRUE(seed.ok());
  EXPECT_EQ(*seed, seed_of(1));
  EXPECT_TRUE(sec.submit_key(key_for(*seed), 1000).ok());
  EXPECT_TRUE(sec.unlocked(1000));
}

// End to end against Python's hmac module, run now: the seed from the state machine's own
// randomness (RAND_bytes), the key computed by /usr/bin/python3 from the seed and serial bytes.
TEST(Security, KeyFromPythonHmacUnlocks) {
  if (!std::filesystem::exists("/usr/bin/python3")) GTEST_SKIP() << "no /usr/bin/python3";
  SecurityAccess sec(Secret(hex(kSecretHex)), kSerial);
  const auto seed = sec.request_seed(0);
  ASSERT_TRUE(seed.ok());
  const std::string cmd =
      "/usr/bin/python3 -c \"import hmac,hashlib,struct;"
      "print(hmac.new(bytes.fromhex('" +
      kSecretHex + "'),b'inclino-unlock-v2'+struct.pack('<I'," + std::to_string(kSerial) +
      ")+bytes.fromhex('" + to_hex(*seed) + "'),hashlib.sha256).digest()[:16].hex())\"";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char line[80] = {};
  ASSERT_NE(std::fgets(line, sizeof line, p), nullptr);
  ASSERT_EQ(::pclose(p), 0);
  const auto key = hex(std::string(line).substr(0, 32));
  ASSERT_EQ(key.size(), 16u);
  EXPECT_TRUE(sec.submit_key(key, 1).ok());
  EXPECT_TRUE(sec.unlocked(1));
}

// The key binds the serial: a key computed for another unit is refused.
TEST(Security, AKeyForAnotherSerialIsRefused) {
  auto sec = make();
  const auto seed = sec.request_seed(0);
  ASSERT_TRUE(seed.ok());
  EXPECT_EQ(sec.submit_key(key_for(*seed, kSerial + 1), 0).error(), Error::kBadKey);
  EXPECT_FALSE(sec.unlocked(0));
}

TEST(Security, AKeyOfAnotherLengthIsRefused) {
  auto sec = make();
  const auto seed = sec.request_seed(0);
  const auto key = key_for(*seed);
  EXPECT_EQ(sec.submit_key(std::span<const std::uint8_t>(key).first(4), 0).error(),
            Error::kLengthMismatch);
  EXPECT_FALSE(sec.unlocked(0));
}

// Was: a fresh seed on every read (so a poller could spend the randomness and spoil the key in
// flight). Now the outstanding seed repeats for 5 s, and new seeds come at most every second.
TEST(Security, TheOutstandingSeedRepeatsUntilTriedOrFiveSecondsOld) {
  auto draws = std::make_shared<int>(0);
  auto sec = make(draws);
  ASSERT_EQ(*sec.request_seed(0), seed_of(1));
  for (std::int64_t t = 0; t < 5 * kS; t += kS / 4) EXPECT_EQ(*sec.request_seed(t), seed_of(1));
  EXPECT_EQ(*draws, 1);
  // 5 s after it was issued it is gone: a key for it is refused, a read draws a new one.
  EXPECT_EQ(sec.submit_key(key_for(seed_of(1)), 5 * kS).error(), Error::kDeviceState);
  EXPECT_EQ(*sec.request_seed(5 * kS), seed_of(2));
  EXPECT_TRUE(sec.submit_key(key_for(seed_of(2)), 5 * kS + 1).ok());
}

TEST(Security, ANewSeedAtMostEverySecond) {
  auto draws = std::make_shared<int>(0);
  auto sec = make(draws);
  ASSERT_EQ(*sec.request_seed(0), seed_of(1));
  ASSERT_EQ(sec.submit_key(crypto::Key{}, 0).error(), Error::kBadKey);  // consumes it
  EXPECT_EQ(sec.request_seed(kS - 1).error(), Error::kRateLimited);
  EXPECT_EQ(*sec.request_seed(kS), seed_of(2));
  // 20 000 back-to-back reads in the next 4 s: the one outstanding seed, one draw in all.
  for (int i = 0; i < 20'000; ++i) ASSERT_EQ(*sec.request_seed(kS + i * 200), seed_of(2)) << i;
  EXPECT_EQ(*draws, 2);
}

TEST(Security, WrongKeyIsRefusedAndDoesNotUnlock) {
  auto sec = make();
  ASSERT_EQ(*sec.request_seed(0), seed_of(1));
  auto key = key_for(seed_of(1));
  key[15] ^= 1;
  const auto st = sec.submit_key(key, 0);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error(), Error::kBadKey);
  EXPECT_FALSE(sec.unlocked(0));
  EXPECT_EQ(sec.bad_keys_total(), 1u);
}

TEST(Security, KeyWithoutAnIssuedSeedIsRefused) {
  auto sec = make();
  const auto st = sec.submit_key(key_for(seed_of(1)), 0);  // seed never requested
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error(), Error::kDeviceState);
  EXPECT_FALSE(sec.unlocked(0));
}

TEST(Security, ASeedIsGoodForOneAttemptOnly) {
  auto sec = make();
  ASSERT_TRUE(sec.request_seed(0).ok());
  ASSERT_TRUE(sec.submit_key(key_for(seed_of(1)), 0).ok());
  sec.relock();
  const auto replay = sec.submit_key(key_for(seed_of(1)), 0);  // the same key again
  ASSERT_FALSE(replay.ok());
  EXPECT_EQ(replay.error(), Error::kDeviceState);
  EXPECT_FALSE(sec.unlocked(0));
}

// Was: a second read replaced the first seed (its key then refused). Now the second read is the
// same seed, so a key computed for the first read still unlocks.
TEST(Security, ASecondReadWhileOutstandingIsTheSameSeed) {
  auto sec = make();
  ASSERT_EQ(*sec.request_seed(0), seed_of(1));
  ASSERT_EQ(*sec.request_seed(10), seed_of(1));
  EXPECT_TRUE(sec.submit_key(key_for(seed_of(1)), 20).ok());
  EXPECT_TRUE(sec.unlocked(20));
}

TEST(Security, ThreeWrongKeysLockOutForTenSeconds) {
  auto sec = make();
  std::int64_t t = 5 * kS;
  for (int i = 0; i < 3; ++i) {
    t += kS;  // a new seed at most every second
    ASSERT_TRUE(sec.request_seed(t).ok());
    const auto st = sec.submit_key(crypto::Key{}, t);
    ASSERT_FALSE(st.ok());
    EXPECT_EQ(st.error(), Error::kBadKey);
  }
  EXPECT_TRUE(sec.locked_out(t));
  const std::int64_t lock_start = t;
  // During the lockout even a right key is refused, with its own error.
  auto seed = sec.request_seed(lock_start + 9 * kS);
  ASSERT_FALSE(seed.ok());
  EXPECT_EQ(seed.error(), Error::kRateLimited);
  const auto st = sec.submit_key(crypto::Key{}, lock_start + 9'999'999);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error(), Error::kRateLimited);
  EXPECT_NE(protocol::sdo_abort_code(Error::kRateLimited),
            protocol::sdo_abort_code(Error::kBadKey));
  // After 10 s: seeds again, and a right key unlocks.
  seed = sec.request_seed(lock_start + 10 * kS);
  ASSERT_TRUE(seed.ok());
  EXPECT_TRUE(sec.submit_key(key_for(*seed), lock_start + 10 * kS).ok());
  EXPECT_TRUE(sec.unlocked(lock_start + 10 * kS));
  EXPECT_EQ(sec.bad_keys_total(), 3u);
}

TEST(Security, TheCountStartsAfreshAfterTheLockoutAndAfterARightKey) {
  auto sec = make();
  std::int64_t t = 0;
  auto wrong = [&] {
    t += kS;
    ASSERT_TRUE(sec.request_seed(t).ok());
    ASSERT_EQ(sec.submit_key(crypto::Key{}, t).error(), Error::kBadKey);
  };
  auto right = [&] {
    t += kS;
    const auto seed = sec.request_seed(t);
    ASSERT_TRUE(seed.ok());
    ASSERT_TRUE(sec.submit_key(key_for(*seed), t).ok());
  };
  wrong();
  wrong();
  right();
  wrong();
  wrong();
  EXPECT_FALSE(sec.locked_out(t));  // 2 + 2 wrong keys with a right one between
  wrong();
  EXPECT_TRUE(sec.locked_out(t));
  t += 10 * kS - kS;  // wrong() adds the last second: 10 s after the lockout began
  wrong();
  wrong();
  EXPECT_FALSE(sec.locked_out(t));  // two wrong after the lockout: not yet again
  wrong();
  EXPECT_TRUE(sec.locked_out(t));
}

TEST(Security, RelockLocksAndDropsTheSeed) {
  auto sec = make();
  ASSERT_TRUE(sec.request_seed(0).ok());
  ASSERT_TRUE(sec.submit_key(key_for(seed_of(1)), 0).ok());
  ASSERT_TRUE(sec.unlocked(0));
  sec.relock();
  EXPECT_FALSE(sec.unlocked(0));
  ASSERT_EQ(*sec.request_seed(2 * kS), seed_of(2));
  sec.relock();
  EXPECT_EQ(sec.submit_key(key_for(seed_of(2)), 2 * kS).error(), Error::kDeviceState);
}

// Was: any SDO request (touch) kept the unlock alive. Now only protected writes restart the
// 60 s idle timer.
TEST(Security, SixtySecondsWithoutAProtectedWriteRelock) {
  auto sec = make();
  ASSERT_TRUE(sec.request_seed(0).ok());
  ASSERT_TRUE(sec.submit_key(key_for(seed_of(1)), 0).ok());
  // Protected writes every 50 s keep it unlocked well past 60 s in total.
  for (std::int64_t t = 50 * kS; t <= 200 * kS; t += 50 * kS) {
    ASSERT_TRUE(sec.unlocked(t)) << t;
    sec.protected_write(t);
  }
  EXPECT_TRUE(sec.unlocked(259'999'999));
  EXPECT_FALSE(sec.unlocked(260 * kS));  // 60 s after the last protected write
  // A write arriving after the silence does not revive the unlock.
  sec.protected_write(261 * kS);
  EXPECT_FALSE(sec.unlocked(261 * kS));
}

TEST(Security, TheUnlockEndsThirtyMinutesAfterItBeganWhateverTheWrites) {
  auto sec = make();
  const std::int64_t t0 = 7 * kS;
  ASSERT_TRUE(sec.request_seed(t0).ok());
  ASSERT_TRUE(sec.submit_key(key_for(seed_of(1)), t0).ok());
  for (std::int64_t t = t0; t < t0 + 1800 * kS; t += 30 * kS) {
    ASSERT_TRUE(sec.unlocked(t)) << t;
    sec.protected_write(t);
  }
  sec.protected_write(t0 + 1800 * kS - 1);
  EXPECT_TRUE(sec.unlocked(t0 + 1800 * kS - 1));
  EXPECT_FALSE(sec.unlocked(t0 + 1800 * kS));
}

TEST(Security, FailingRandomnessRefusesTheSeed) {
  SecurityAccess sec(Secret(hex(kSecretHex)), kSerial, [](crypto::Seed&) { return false; });
  const auto seed = sec.request_seed(0);
  ASSERT_FALSE(seed.ok());
  EXPECT_EQ(seed.error(), Error::kGeneral);
}

TEST(Security, AnEmptySecretIsRefused) {
  EXPECT_THROW(SecurityAccess(Secret{}, kSerial), std::invalid_argument);
}

}  // namespace
}  // namespace inclino::device
