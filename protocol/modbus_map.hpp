// The Modbus RTU register map of SPEC §6, declared once: the device's Modbus server, the tests
// and docs/protocol.md use it. Addresses are 0-based (PLC 3xxxx/4xxxx numbers are these + 1).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "protocol/error.hpp"
#include "protocol/object_dictionary.hpp"

namespace inclino::protocol {

enum class RegisterKind : std::uint8_t {
  kInput,    // function 04, read-only
  kHolding,  // functions 03 (read), 06 and 16 (write)
};

// How the 16-bit words encode the value.
enum class RegisterType : std::uint8_t {
  kInt16,
  kUint16,
  kUint32,   // 2 words, high word first
  kFloat32,  // 2 words, IEEE 754, high word first (ABCD)
};

// Access, range, default and unlock of a register.
struct RegisterLimits {
  Access access;  // ro, wo, rw (input registers are ro)
  double min;     // writable raw range (inclusive)
  double max;
  double default_value;  // raw
  bool needs_unlock;     // writes need the security unlock (registers 16..20 or SDO 0x2300)
};

struct ModbusRegister {
  RegisterKind kind;
  std::uint16_t address;  // first word
  std::string_view name;  // unique snake_case name
  RegisterType type;
  double scale;           // physical = raw * scale (1 for enumerations and floats)
  std::string_view unit;  // physical unit
  // The object dictionary entry the register mirrors: its value is the entry's wire value, and
  // its access, range, default and unlock are the entry's (register_limits). 0: none.
  std::uint16_t od_index;
  std::uint8_t od_sub;
  RegisterLimits own;  // only for a register without an OD entry
  std::string_view description;
};

// The register's limits: its OD entry's, or its own when it mirrors none.
RegisterLimits register_limits(const ModbusRegister& r);

// Every register, inputs then holdings, each sorted by address.
std::span<const ModbusRegister> modbus_registers();
// Number of 16-bit words of `type`.
std::uint8_t word_count(RegisterType type);
// The register covering `address` of `kind` (a 2-word register covers two addresses);
// kNoObject (exception 02) when there is none.
Result<const ModbusRegister*> find_register(RegisterKind kind, std::uint16_t address);
// The register named `name`, or nullptr.
const ModbusRegister* find_register(std::string_view name);

// Checks a read of `count` words from `address` of `kind` (function 03/04): every address
// exists (kNoObject) and none is write-only (kWriteOnly); 1..125 words (kLengthMismatch).
Status check_register_read(RegisterKind kind, std::uint16_t address, std::uint16_t count);
// Checks a write of `values` starting at holding `address` (function 06 or 16) as a whole:
// every address exists and is writable, 2-word registers are written whole, every value is in
// range, unlock where needed. Nothing may be applied unless this returns Ok.
Status check_holding_write(std::uint16_t address, std::span<const std::uint16_t> values,
                           bool unlocked);

// Modbus command register values (holding 12).
inline constexpr std::uint16_t kModbusCommandStore = 1;    // as 0x1010:1 "save"
inline constexpr std::uint16_t kModbusCommandRestore = 2;  // as 0x1011:1 "load"

// Float32 <-> two registers, high word first (ABCD).
std::array<std::uint16_t, 2> float_to_words(float value);
float words_to_float(std::uint16_t high, std::uint16_t low);
// Uint32 <-> two registers, high word first.
std::array<std::uint16_t, 2> u32_to_words(std::uint32_t value);
std::uint32_t words_to_u32(std::uint16_t high, std::uint16_t low);

// CRC-16/MODBUS (poly 0xA001 reflected, init 0xFFFF) of an RTU frame without its CRC.
std::uint16_t modbus_crc16(std::span<const std::uint8_t> bytes);

}  // namespace inclino::protocol
