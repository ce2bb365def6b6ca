// The power-cut-safe parameter store (SPEC §4 0x1010, issue 5): DeviceConfig in a versioned,
// CRC-checked file, the previous generation kept beside it.
//
// File format (v2; v1 files, which lack the CANopen communication settings, are read too),
// human-inspectable:
//
//   inclino-store v2 gen=<G> crc32=<8 hex digits> len=<L>\n
//   <body: exactly L bytes of JSON, ending in \n>
//
//   G is the generation (decimal, 1 for the first store, +1 for each store). crc32 is zlib's
//   crc32 (CRC-32/IEEE) of the L body bytes. The body is {"generation": G, "config": {...}} with
//   the fields of device/config_json.hpp; G must match the header. Every field is range checked
//   on load, so a tampered but CRC-valid file with an out-of-range value is refused.
//
// Files: FILE (newest), FILE.prev (the generation before it), FILE.tmp and FILE.prev.tmp
// (scratch). store(): write FILE.tmp and fsync; if FILE is valid, copy it to FILE.prev.tmp, fsync
// and rename it over FILE.prev; rename FILE.tmp over FILE; fsync the directory. A kill at any
// instant leaves FILE old or new (rename is atomic) and FILE.prev valid or absent, never a mix.
//
// load(): the valid file of the highest generation among FILE and FILE.prev; if neither exists,
// a first start (factory defaults, no fault); if files exist but none is valid, factory defaults
// with store_fault set (the device sets Tilt status bit 5 and sends an EMCY).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "device/config.hpp"

namespace inclino::device {

inline constexpr int kStoreFormatVersion = 2;  // v1 files are read too (older fields only)

// What was found in one store file.
enum class FileStatus : std::uint8_t {
  kValid,
  kMissing,      // does not exist
  kUnreadable,   // exists but cannot be read (permissions, I/O error, too large)
  kTruncated,    // empty, header line incomplete, or body shorter than len
  kBadMagic,     // does not start with "inclino-store "
  kBadVersion,   // a version other than v1 or v2
  kCrcMismatch,  // body CRC-32 differs from the header's
  kParseError,   // malformed header, body not JSON, missing/unknown field, wrong type
  kOutOfRange,   // a field outside its range
};

// Short name for logs and JSON ("crc_mismatch").
const char* to_string(FileStatus status);

// The verdict on one store file.
struct FileCheck {
  std::string path;
  FileStatus status = FileStatus::kMissing;
  std::string error;                        // "FILE: why", empty when valid or missing
  std::optional<std::uint64_t> generation;  // from the header, when it parsed
  DeviceConfig config;                      // the content, when valid
  std::optional<nlohmann::json> body;       // the parsed JSON body, when it parsed
  bool valid() const { return status == FileStatus::kValid; }
};

// Validates the store file at `path` (no side effects).
FileCheck check_store_file(const std::string& path);

// The bytes of a current-format store file holding `config` as generation `generation`.
std::string encode_store_file(const DeviceConfig& config, std::uint64_t generation);

// What the device starts with.
struct LoadResult {
  DeviceConfig config;             // the config to run with
  std::string used_path;           // the file it came from; empty for factory defaults
  std::uint64_t generation = 0;    // its generation; 0 for factory defaults
  bool first_start = false;        // no store file at all: defaults, not a fault
  bool store_fault = false;        // store files exist but none is valid: defaults in use
  std::vector<FileCheck> checked;  // FILE, then FILE.prev
  // The files that exist but were refused, each with its reason.
  std::vector<FileCheck> rejected() const;
  // One line for the log: which file was used and why others were refused.
  std::string summary() const;
};

// The outcome of store(): ok with the generation written, or the error (naming the file).
struct StoreOutcome {
  bool ok = false;
  std::uint64_t generation = 0;
  std::string error;
};

class ParamStore {
 public:
  explicit ParamStore(std::string path);

  const std::string& path() const { return path_; }
  std::string prev_path() const { return path_ + ".prev"; }
  std::string tmp_path() const { return path_ + ".tmp"; }

  // Chooses the configuration at start (see the top of this file).
  LoadResult load() const;
  // Stores `config` as the next generation, durably (fsyncs) before returning ok. Refuses an
  // out-of-range config. Blocks for the fsyncs (milliseconds): keep it off the sample thread.
  StoreOutcome store(const DeviceConfig& config) const;

 private:
  std::string path_;
};

// --check-store FILE: prints the verdict on `path` and its content as JSON to `out`; returns the
// process exit status, 0 valid, 1 not.
int check_store_main(const std::string& path, std::ostream& out);

}  // namespace inclino::device
