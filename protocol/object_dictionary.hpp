// The object dictionary of SPEC §4, declared once: the device's SDO server serves it, the
// gateway lists and names it, the DBC, the EDS and docs/protocol.md are generated from it.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "protocol/error.hpp"

namespace inclino::protocol {

// CiA 301 data type codes (as in EDS files).
enum class DataType : std::uint8_t {
  kInteger8 = 0x02,
  kInteger16 = 0x03,
  kInteger32 = 0x04,
  kUnsigned8 = 0x05,
  kUnsigned16 = 0x06,
  kUnsigned32 = 0x07,
  kReal32 = 0x08,
  // Text: a constant (0x1008..0x100A, its bytes OdEntry::text) or a stored string (0x2101:13..15,
  // min..max its length in bytes), of the characters visible_text() accepts.
  kVisibleString = 0x09,
  kOctetString = 0x0A,  // bytes (seed, key, Raw window); min..max is the length in bytes
};

// Access as in CiA 306: const and ro are read-only; wo is write-only.
enum class Access : std::uint8_t { kConst, kRo, kWo, kRw };

// One object dictionary entry (one index:subindex).
struct OdEntry {
  std::uint16_t index;
  std::uint8_t sub;
  std::string_view name;  // unique snake_case name used by `params` and the DBC
  DataType type;
  Access access;
  std::string_view unit;  // ASCII: "ms", "0.01 deg", "g", "g/LSB", "" for none
  double min;             // writable range (inclusive), in the wire unit
  double max;
  double default_value;  // factory default (for ro entries: the typical value)
  bool needs_unlock;     // writes need the security unlock of 0x2300
  bool stored;           // saved by 0x1010:1 and reloaded at start
  bool node_relative;    // default_value is added to the node ID
  bool pdo_mapped;       // the value is also carried by a TPDO
  // The parameter file's key of a stored entry kept as its wire value (device/store/config_json),
  // "" otherwise (not stored, or stored in its own form: the calibration array, the enable bits
  // of the COB-IDs, the Modbus line in baud and N/E/O).
  std::string_view store_key;
  std::uint8_t store_since;  // the parameter file version that added store_key (1..4); 0: none
  std::string_view description;
  std::string_view text = {};  // VISIBLE_STRING entries: the value
};

// One object (an index): its name and whether it has subindexes (a RECORD) or not (a VAR).
struct OdObject {
  std::uint16_t index;
  std::string_view name;
  bool record;
};

// Values that the special entries expect (CiA 301 signatures).
inline constexpr std::uint32_t kStoreSignature = 0x65766173;    // "save", 0x1010:1
inline constexpr std::uint32_t kRestoreSignature = 0x64616F6C;  // "load", 0x1011:1
inline constexpr std::uint32_t kDeviceType = 0x0000019A;        // CiA 410 inclinometer

// The flags column of protocol/od_entries.def.
namespace od_flag {
enum : unsigned {
  kNoFlags = 0,
  kUnlock = 1U << 0,        // OdEntry::needs_unlock
  kStored = 1U << 1,        // OdEntry::stored
  kNodeRelative = 1U << 2,  // OdEntry::node_relative
  kPdoMapped = 1U << 3,     // OdEntry::pdo_mapped
};
}  // namespace od_flag

inline constexpr double kU32Max = 4294967295.0;  // the largest UNSIGNED32

// A named entry of the table (protocol::od::kHeartbeatPeriod): its index, subindex, row and
// factory default, known at compile time, and the table's row itself through entry().
struct OdHandle {
  std::uint16_t index;
  std::uint8_t sub;
  std::uint16_t row;     // position in od_entries()
  double default_value;  // as the row's
  // The table's row.
  const OdEntry& entry() const;
  operator const OdEntry&() const { return entry(); }  // NOLINT: a handle names its row
};

namespace od {

// The row numbers, in the table's order.
enum class Row : std::uint16_t {
#define INCLINO_OD(handle, ...) handle,
#include "protocol/od_entries.def"
#undef INCLINO_OD
  kCount
};

// One handle per entry, named as its row (protocol/od_entries.def).
#define INCLINO_OD(handle, index, sub, name, type, access, unit, min, max, default_value, ...) \
  inline constexpr OdHandle handle{index, sub, static_cast<std::uint16_t>(Row::handle),        \
                                   static_cast<double>(default_value)};
#include "protocol/od_entries.def"
#undef INCLINO_OD

}  // namespace od

// Every entry, sorted by index then subindex.
std::span<const OdEntry> od_entries();
// Every object (index), sorted.
std::span<const OdObject> od_objects();

// The entry at index:sub; kNoObject when the index is unknown, kNoSubindex when only the
// subindex is.
Result<const OdEntry*> find_entry(std::uint16_t index, std::uint8_t sub);
// The entry named `name` (as in OdEntry::name), or nullptr.
const OdEntry* find_entry(std::string_view name);
// The object at `index`, or nullptr.
const OdObject* find_object(std::uint16_t index);

// Size of a value of `type` on the wire, in bytes (0 for VISIBLE_STRING: variable).
std::uint8_t type_size(DataType type);
// CiA 301 type name ("UNSIGNED16").
const char* to_string(DataType type);
// CiA 306 access name ("rw").
const char* to_string(Access access);

// Checks that `entry` may be read (kWriteOnly otherwise).
Status check_read(const OdEntry& entry);
// Checks an expedited download of `size` bytes (0: size not indicated) of `data` (bytes 4..7 as
// little-endian uint32) to `entry`: access, unlock, length, range. Returns the value decoded as
// the entry's type (REAL32 as float widened to double).
Result<double> check_write(const OdEntry& entry, std::uint32_t data, std::uint8_t size,
                           bool unlocked);
// Checks a download of `data` to an OCTET_STRING or a writable VISIBLE_STRING `entry`: access,
// unlock, a length in the entry's min..max bytes (kLengthTooHigh, kLengthTooLow) and, for text,
// visible_text() (kOutOfRange, abort 0x06090030).
Status check_write_bytes(const OdEntry& entry, std::span<const std::uint8_t> data, bool unlocked);
// `text` holds only ISO 646 visible characters, 0x20..0x7E. (CiA 301's VISIBLE_CHAR also allows
// 0x00, which would hide what follows it from a C reader: refused here.)
bool visible_text(std::string_view text);
// Decodes the little-endian value `data` as `type`, without range checks.
double decode_value(DataType type, std::uint32_t data);
// Encodes `value` as `type` into a little-endian uint32 (integers rounded half away from zero and
// saturated to the type's limits; REAL32 narrowed to float).
std::uint32_t encode_value(DataType type, double value);

// CRC-32/IEEE (zlib's crc32) of twelve calibration parameters as little-endian REAL32, in the
// order of 0x2100:1..12 (ACC10 ACC11 ACC12 ACC13 ACC20 ... ACC33): 0x2100:13 and :14.
std::uint32_t calib_crc32(const std::array<float, 12>& params);

}  // namespace inclino::protocol
