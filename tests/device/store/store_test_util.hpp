// Helpers of the store tests: a fresh work folder per test, raw file access, and resealing a store
// file after editing its body (CRC recomputed here with zlib, independently of the store's code).
#pragma once

#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <string>

#include "device/store/param_store.hpp"

namespace inclino::device {
// GoogleTest prints these by name.
inline void PrintTo(StoreFallback f, std::ostream* os) {
  *os << to_string(f);
}
inline void PrintTo(StorePhase p, std::ostream* os) {
  *os << to_string(p);
}
inline void PrintTo(FileStatus s, std::ostream* os) {
  *os << to_string(s);
}
}  // namespace inclino::device

namespace inclino::device::testing {

// An empty folder under the build tree, named after the running test.
inline std::filesystem::path fresh_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const auto dir = std::filesystem::path(INCLINO_BINARY_DIR) / "tests" / "work" / "store" /
                   (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::string read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Replaces the file by a new one (a new inode: ext4 flushes a file truncated in place on close,
// which made the exhaustive tests slow).
inline void write_bytes(const std::filesystem::path& p, const std::string& bytes) {
  std::filesystem::remove(p);
  std::ofstream out(p, std::ios::binary);
  out << bytes;
}

inline std::string crc_hex(const std::string& body) {
  const auto crc =
      crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()));
  char buf[9];
  std::snprintf(buf, sizeof buf, "%08lx", static_cast<unsigned long>(crc));
  return buf;
}

// Rewrites a store file's body through `edit` and writes a header with a correct CRC and length:
// the "tampered but CRC-valid" file.
inline std::string reseal(const std::string& file_bytes,
                          const std::function<void(nlohmann::json&)>& edit) {
  const auto nl = file_bytes.find('\n');
  const std::string header = file_bytes.substr(0, nl);
  auto body = nlohmann::json::parse(file_bytes.substr(nl + 1));
  edit(body);
  const std::string new_body = body.dump(2) + "\n";
  const auto gen_at = header.find(" gen=");
  const auto gen = header.substr(gen_at + 5, header.find(' ', gen_at + 1) - gen_at - 5);
  const std::string version = header.substr(14, header.find(' ', 14) - 14);  // "inclino-store "
  return "inclino-store " + version + " gen=" + gen + " crc32=" + crc_hex(new_body) +
         " len=" + std::to_string(new_body.size()) + "\n" + new_body;
}

}  // namespace inclino::device::testing
