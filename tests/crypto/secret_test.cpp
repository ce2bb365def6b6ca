#include "crypto/secret.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>

#include "tests/device/file_test_util.hpp"

namespace inclino::crypto {
namespace {

using device::testing::fresh_dir;

const std::string k16 = "00112233445566778899aabbccddeeff";

// Writes a secret file readable by its owner only (0600), as a secret file must be.
void put(const std::filesystem::path& path, const std::string& text, mode_t mode = 0600) {
  device::testing::put(path, text);
  ASSERT_EQ(::chmod(path.c_str(), mode), 0) << path;
}

std::string error_of(const std::string& path) {
  try {
    (void)load_secret_file(path);
  } catch (const SecretFileError& e) {
    return e.what();
  }
  return "";
}

TEST(SecretFile, ReadsSixteenBytesWithTrailingNewline) {
  const auto f = (fresh_dir() / "secret.hex").string();
  put(f, k16 + "\n");
  const auto s = load_secret_file(f);
  ASSERT_EQ(s.bytes().size(), 16u);
  EXPECT_EQ(s.bytes()[0], 0x00);
  EXPECT_EQ(s.bytes()[1], 0x11);
  EXPECT_EQ(s.bytes()[15], 0xff);
}

TEST(SecretFile, ToleratesTrailingWhitespaceAndUpperCase) {
  const auto f = (fresh_dir() / "secret.hex").string();
  put(f, "00112233445566778899AABBCCDDEEFF \t\r\n\n");
  const auto s = load_secret_file(f);
  ASSERT_EQ(s.bytes().size(), 16u);
  EXPECT_EQ(s.bytes()[10], 0xaa);
}

TEST(SecretFile, AcceptsSixtyFourBytes) {
  const auto f = (fresh_dir() / "secret.hex").string();
  put(f, k16 + k16 + k16 + k16);
  EXPECT_EQ(load_secret_file(f).bytes().size(), 64u);
}

TEST(SecretFile, ErrorsNameTheFileButNeverTheSecret) {
  const auto dir = fresh_dir();
  const auto f = (dir / "secret.hex").string();
  struct Case {
    std::string content;
    std::string says;
  };
  const std::vector<Case> cases = {
      {k16.substr(0, 30) + "\n", "too short: 15 bytes"},
      {k16 + k16 + k16 + k16 + "00", "too long: 65 bytes"},
      {k16 + "0", "odd number of hex digits (33)"},
      {k16.substr(0, 10) + "zz" + k16.substr(12), "offending character at offset 10"},
      {k16.substr(0, 16) + "\n" + k16.substr(16), "not hexadecimal text on one line"},
      {" " + k16, "offset 0"},
      {"", "empty"},
      {"\n", "empty"},
      {std::string(1000, 'a'), "too long"},
  };
  for (const auto& c : cases) {
    put(f, c.content);
    const auto e = error_of(f);
    EXPECT_EQ(e.rfind("secret file " + f + ": ", 0), 0u) << e;
    EXPECT_NE(e.find(c.says), std::string::npos) << e;
    EXPECT_EQ(e.find("00112233"), std::string::npos) << e;  // no secret text in the message
    EXPECT_EQ(e.find("8899aabb"), std::string::npos) << e;
  }
  const auto missing = (dir / "nope.hex").string();
  const auto e = error_of(missing);
  EXPECT_EQ(e.rfind("secret file " + missing + ": cannot open", 0), 0u) << e;
}

TEST(SecretFile, RefusesAFileOtherUsersCanReadOrWrite) {
  const auto f = (fresh_dir() / "secret.hex").string();
  struct Case {
    mode_t mode;
    std::string says;
  };
  // Other users' read (0004) or write (0002) bit set: refused with the mode and the fix.
  for (const Case& c : {Case{0644, "readable by other users (mode 0644)"},
                        Case{0604, "readable by other users (mode 0604)"},
                        Case{0602, "writable by other users (mode 0602)"},
                        Case{0666, "readable by other users (mode 0666)"}}) {
    put(f, k16 + "\n", c.mode);
    const auto e = error_of(f);
    EXPECT_EQ(e.rfind("secret file " + f + ": ", 0), 0u) << e;
    EXPECT_NE(e.find(c.says), std::string::npos) << e;
    EXPECT_NE(e.find("chmod 600 " + f), std::string::npos) << e;
    EXPECT_EQ(e.find("00112233"), std::string::npos) << e;
  }
  // Owner only, or owner and group: accepted.
  for (const mode_t mode : {0600, 0400, 0640}) {
    put(f, k16 + "\n", mode);
    EXPECT_EQ(load_secret_file(f).bytes().size(), 16u) << std::oct << mode;
  }
}

TEST(SecretFile, RefusesAnAllZeroSecret) {
  const auto f = (fresh_dir() / "secret.hex").string();
  for (const std::size_t bytes : {16u, 32u, 64u}) {
    put(f, std::string(2 * bytes, '0') + "\n");
    const auto e = error_of(f);
    EXPECT_EQ(e.rfind("secret file " + f + ": all " + std::to_string(bytes) + " bytes are zero", 0),
              0u)
        << e;
  }
  // One nonzero bit anywhere makes it a (weak, but not placeholder) secret.
  put(f, std::string(63, '0') + "1");
  EXPECT_EQ(load_secret_file(f).bytes()[31], 0x01);
}

TEST(SecretFile, MovedFromSecretIsEmpty) {
  Secret a(std::vector<std::uint8_t>(16, 7));
  Secret b(std::move(a));
  EXPECT_EQ(b.bytes().size(), 16u);
  EXPECT_TRUE(a.empty());  // NOLINT(bugprone-use-after-move): the wipe is the point
}

}  // namespace
}  // namespace inclino::crypto
