#include "protocol/object_dictionary.hpp"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace inclino::protocol {

Result<const OdEntry*> find_entry(std::uint16_t index, std::uint8_t sub) {
  bool index_seen = false;
  for (const OdEntry& e : od_entries()) {
    if (e.index != index) continue;
    index_seen = true;
    if (e.sub == sub) return &e;
  }
  return index_seen ? Error::kNoSubindex : Error::kNoObject;
}

const OdEntry* find_entry(std::string_view name) {
  for (const OdEntry& e : od_entries())
    if (e.name == name) return &e;
  return nullptr;
}

const OdObject* find_object(std::uint16_t index) {
  for (const OdObject& o : od_objects())
    if (o.index == index) return &o;
  return nullptr;
}

std::uint8_t type_size(DataType type) {
  switch (type) {
    case DataType::kInteger8:
    case DataType::kUnsigned8:
      return 1;
    case DataType::kInteger16:
    case DataType::kUnsigned16:
      return 2;
    case DataType::kInteger32:
    case DataType::kUnsigned32:
    case DataType::kReal32:
      return 4;
    case DataType::kVisibleString:
    case DataType::kOctetString:
      return 0;
  }
  return 4;
}

const char* to_string(DataType type) {
  switch (type) {
    case DataType::kInteger8:
      return "INTEGER8";
    case DataType::kInteger16:
      return "INTEGER16";
    case DataType::kInteger32:
      return "INTEGER32";
    case DataType::kUnsigned8:
      return "UNSIGNED8";
    case DataType::kUnsigned16:
      return "UNSIGNED16";
    case DataType::kUnsigned32:
      return "UNSIGNED32";
    case DataType::kReal32:
      return "REAL32";
    case DataType::kVisibleString:
      return "VISIBLE_STRING";
    case DataType::kOctetString:
      return "OCTET_STRING";
  }
  return "?";
}

const char* to_string(Access access) {
  switch (access) {
    case Access::kConst:
      return "const";
    case Access::kRo:
      return "ro";
    case Access::kWo:
      return "wo";
    case Access::kRw:
      return "rw";
  }
  return "?";
}

double decode_value(DataType type, std::uint32_t data) {
  switch (type) {
    case DataType::kInteger8:
      return static_cast<std::int8_t>(data & 0xFF);
    case DataType::kUnsigned8:
      return data & 0xFF;
    case DataType::kInteger16:
      return static_cast<std::int16_t>(data & 0xFFFF);
    case DataType::kUnsigned16:
      return data & 0xFFFF;
    case DataType::kInteger32:
      return static_cast<std::int32_t>(data);
    case DataType::kUnsigned32:
      return data;
    case DataType::kReal32:
      return std::bit_cast<float>(data);
    case DataType::kVisibleString:
    case DataType::kOctetString:
      return 0;
  }
  return 0;
}

namespace {

// Rounds half away from zero and saturates to [lo, hi]; NaN gives 0.
std::int64_t round_saturate(double v, std::int64_t lo, std::int64_t hi) {
  if (std::isnan(v)) return 0;
  if (v <= static_cast<double>(lo)) return lo;
  if (v >= static_cast<double>(hi)) return hi;
  return static_cast<std::int64_t>(std::round(v));
}

}  // namespace

std::uint32_t encode_value(DataType type, double value) {
  switch (type) {
    case DataType::kInteger8:
      return static_cast<std::uint8_t>(static_cast<std::int8_t>(round_saturate(value, -128, 127)));
    case DataType::kUnsigned8:
      return static_cast<std::uint32_t>(round_saturate(value, 0, 255));
    case DataType::kInteger16:
      return static_cast<std::uint16_t>(
          static_cast<std::int16_t>(round_saturate(value, -32768, 32767)));
    case DataType::kUnsigned16:
      return static_cast<std::uint32_t>(round_saturate(value, 0, 65535));
    case DataType::kInteger32:
      return static_cast<std::uint32_t>(
          static_cast<std::int32_t>(round_saturate(value, INT32_MIN, INT32_MAX)));
    case DataType::kUnsigned32:
      return static_cast<std::uint32_t>(round_saturate(value, 0, UINT32_MAX));
    case DataType::kReal32:
      return std::bit_cast<std::uint32_t>(static_cast<float>(value));
    case DataType::kVisibleString:
    case DataType::kOctetString:
      return 0;
  }
  return 0;
}

Status check_read(const OdEntry& entry) {
  if (entry.access == Access::kWo) return Error::kWriteOnly;
  return Ok{};
}

Result<double> check_write(const OdEntry& entry, std::uint32_t data, std::uint8_t size,
                           bool unlocked) {
  if (entry.access == Access::kRo || entry.access == Access::kConst) return Error::kReadOnly;
  if (entry.needs_unlock && !unlocked) return Error::kLocked;
  const std::uint8_t expected = type_size(entry.type);
  if (expected == 0) return Error::kReadOnly;  // strings are constants here
  if (size == 0) size = expected;
  if (size > 4) return Error::kLengthMismatch;
  if (size > expected) return Error::kLengthTooHigh;
  if (size < expected) return Error::kLengthTooLow;
  const double value = decode_value(entry.type, data);
  if (std::isnan(value)) return Error::kOutOfRange;
  if (value > entry.max) return Error::kTooHigh;
  if (value < entry.min) return Error::kTooLow;
  return value;
}

Status check_write_bytes(const OdEntry& entry, std::span<const std::uint8_t> data, bool unlocked) {
  if (entry.access == Access::kRo || entry.access == Access::kConst) return Error::kReadOnly;
  const bool text = entry.type == DataType::kVisibleString;
  if (!text && entry.type != DataType::kOctetString) return Error::kLengthMismatch;
  if (entry.needs_unlock && !unlocked) return Error::kLocked;
  if (static_cast<double>(data.size()) > entry.max) return Error::kLengthTooHigh;
  if (static_cast<double>(data.size()) < entry.min) return Error::kLengthTooLow;
  if (text && !visible_text({reinterpret_cast<const char*>(data.data()), data.size()}))
    return Error::kOutOfRange;
  return Ok{};
}

bool visible_text(std::string_view text) {
  return std::all_of(text.begin(), text.end(), [](char c) { return c >= 0x20 && c <= 0x7E; });
}

std::uint32_t calib_crc32(const std::array<float, 12>& params) {
  std::array<unsigned char, 48> bytes{};
  for (std::size_t i = 0; i < params.size(); ++i) {
    const auto bits = std::bit_cast<std::uint32_t>(params[i]);
    for (int b = 0; b < 4; ++b) bytes[4 * i + b] = static_cast<unsigned char>(bits >> (8 * b));
  }
  return static_cast<std::uint32_t>(::crc32(0L, bytes.data(), static_cast<uInt>(bytes.size())));
}

}  // namespace inclino::protocol
