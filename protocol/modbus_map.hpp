// The Modbus RTU register map of SPEC §6, declared once: the device's Modbus server, the tests
// and docs/protocol.md use it. Addresses are 0-based (PLC 3xxxx/4xxxx numbers are these + 1).
//
// Request checks, in the order of the server state diagrams of the Modbus Application Protocol
// Specification v1.1b3 (modbus.org, 2012): §6.3/§6.4 read holding/input registers, quantity
// 1..125 (0x7D) else exception 03, then the address range else 02; §6.6 write single register,
// the address else 02, then the value else 03; §6.12 write multiple registers, quantity 1..123
// (0x7B) and byte count = 2 x quantity else 03, then the address range else 02, then the values.
// An unsupported function code answers 01 (§7).
//
// The security registers (holding 24..39) are 8-word OCTET_STRING registers mirroring the
// 16-byte 0x2300:1 seed and 0x2300:2 key, byte 2i in the high byte of word i (Modbus is
// big-endian, §4.2). They exist only as a whole: a read or write whose range covers part of one
// (a read of 24..27, an FC06 to 32, an FC16 to 32..35) answers exception 02, as an address range
// that is not valid (§6.3, §6.12), so no read ever issues a part of a seed. The key is written
// with one FC16 of 8 words at 32 (address 32, quantity 8, byte count 16).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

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
  kUint32,    // 2 words, in the word order of 0x2600:4 (holding 15)
  kFloat32,   // 2 words, IEEE 754, in the word order of 0x2600:4 (ABCD or CDAB)
  kOctets16,  // 8 words, a 16-byte OCTET_STRING: word i = byte[2i] << 8 | byte[2i+1]; whole only
};

// Bytes of a kOctets16 register.
inline constexpr std::size_t kOctetRegisterBytes = 16;

// The order of the two words of a 32-bit register (float32 and uint32), 0x2600:4: bytes A B C D
// of the big-endian value, ABCD high word first (the default), CDAB low word first. Each word is
// big-endian either way (§4.2).
enum class WordOrder : std::uint8_t { kAbcd = 0, kCdab = 1 };

// Access, range, default and unlock of a register.
struct RegisterLimits {
  Access access;  // ro, wo, rw (input registers are ro)
  double min;     // writable raw range (inclusive); an OCTET_STRING: its length in bytes
  double max;
  double default_value;  // raw
  bool needs_unlock;     // writes need the security unlock (holdings 24..39 or SDO 0x2300)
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

// Checks a read of `count` words from `address` of `kind` (function 03/04): 1..125 words
// (kLengthMismatch, exception 03), then every address exists and an OCTET_STRING register is
// covered whole (kNoObject, 02), and none is write-only (kWriteOnly, 02).
Status check_register_read(RegisterKind kind, std::uint16_t address, std::uint16_t count);
// Checks a write of `values` starting at holding `address` (function 06 or 16) as a whole:
// 1..123 words (kLengthMismatch, 03); then every address exists, is writable, and an
// OCTET_STRING register is written whole and alone (kNoObject/kReadOnly, 02), 2-word registers
// start at their first word (kLengthMismatch, 03); then the unlock where needed (kLocked, 01)
// and every value in range (kOutOfRange, 03). Nothing may be applied unless this returns Ok.
// 32-bit values are read in `order`.
Status check_holding_write(std::uint16_t address, std::span<const std::uint16_t> values,
                           bool unlocked, WordOrder order = WordOrder::kAbcd);

// A Modbus RTU line rate and its code in holding 1 (baud_rate) and 0x2600:2 (modbus_baud).
struct ModbusBaud {
  std::uint16_t code;
  std::uint32_t baud;
};
// Every rate the line supports, by code: the common rates first (0 9600 .. 4 115200), then the
// slow ones (5 1200, 6 2400, 7 4800), so that the codes of the common rates never change. The
// store keeps the rate itself (modbus_baud in baud); the OD entry and the register carry the code.
inline constexpr std::array<ModbusBaud, 8> kModbusBauds{
    {{0, 9600}, {1, 19200}, {2, 38400}, {3, 57600}, {4, 115200}, {5, 1200}, {6, 2400}, {7, 4800}}};
// The rate of `code`; kOutOfRange for a code without one.
Result<std::uint32_t> modbus_baud_of_code(std::uint16_t code);
// The code of `baud`; kOutOfRange for a rate the line does not support.
Result<std::uint16_t> modbus_code_of_baud(std::uint32_t baud);

// Modbus command register values (holding 12).
inline constexpr std::uint16_t kModbusCommandStore = 1;    // as 0x1010:1 "save"
inline constexpr std::uint16_t kModbusCommandRestore = 2;  // as 0x1011:1 "load"
// Applies the line settings (holding 0..2, 0x2600:1..3) now: the reply goes out on the old
// settings, then the line is reopened with the new ones.
inline constexpr std::uint16_t kModbusCommandApplyLine = 3;

// Float32 <-> two registers, high word first (ABCD).
std::array<std::uint16_t, 2> float_to_words(float value);
float words_to_float(std::uint16_t high, std::uint16_t low);
// Uint32 <-> two registers, high word first.
std::array<std::uint16_t, 2> u32_to_words(std::uint32_t value);
std::uint32_t words_to_u32(std::uint16_t high, std::uint16_t low);
// Uint32 (or float32 bits) <-> two registers in `order`: the words as they go on the wire.
std::array<std::uint16_t, 2> u32_to_words(std::uint32_t value, WordOrder order);
std::uint32_t words_to_u32(std::uint16_t first, std::uint16_t second, WordOrder order);

// OCTET_STRING bytes <-> registers: word i = bytes[2i] << 8 | bytes[2i+1] (an odd last byte
// goes into a high byte, its low byte 0).
std::vector<std::uint16_t> octets_to_words(std::span<const std::uint8_t> bytes);
std::vector<std::uint8_t> words_to_octets(std::span<const std::uint16_t> words);

// The wait before reopening a dead serial line after `failures` failed attempts in a row
// (0: the line has just died): 100 ms doubling up to 5 s.
std::int64_t modbus_reopen_delay_ms(unsigned failures);

// CRC-16/MODBUS (poly 0xA001 reflected, init 0xFFFF) of an RTU frame without its CRC.
std::uint16_t modbus_crc16(std::span<const std::uint8_t> bytes);

}  // namespace inclino::protocol
