#include "protocol/modbus_map.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace inclino::protocol {
namespace {

TEST(ProtoModbusMap, InputRegistersAreSpecSection6) {
  struct Want {
    std::uint16_t address;
    std::string_view name;
    RegisterType type;
    double scale;
  };
  const Want wants[] = {
      {0, "pitch", RegisterType::kInt16, 0.01},
      {1, "roll", RegisterType::kInt16, 0.01},
      {2, "status", RegisterType::kUint16, 1},
      {3, "alarm_bits", RegisterType::kUint16, 1},
      {4, "temperature", RegisterType::kInt16, 0.01},
      {5, "sample_counter", RegisterType::kUint16, 1},
      {6, "pitch_float", RegisterType::kFloat32, 1},
      {8, "roll_float", RegisterType::kFloat32, 1},
      {10, "ax1", RegisterType::kInt16, 0.0001},
      {11, "ay1", RegisterType::kInt16, 0.0001},
      {12, "az1", RegisterType::kInt16, 0.0001},
  };
  int inputs = 0;
  for (const ModbusRegister& r : modbus_registers())
    if (r.kind == RegisterKind::kInput) ++inputs;
  EXPECT_EQ(inputs, 11);
  for (const Want& w : wants) {
    auto r = find_register(RegisterKind::kInput, w.address);
    ASSERT_TRUE(r.ok()) << w.address;
    EXPECT_EQ((*r)->address, w.address);
    EXPECT_EQ((*r)->name, w.name);
    EXPECT_EQ((*r)->type, w.type);
    EXPECT_DOUBLE_EQ((*r)->scale, w.scale);
    EXPECT_EQ(register_limits(**r).access, Access::kRo);
  }
  EXPECT_EQ((*find_register(RegisterKind::kInput, 7))->name, "pitch_float");  // second word
  EXPECT_EQ(find_register(RegisterKind::kInput, 13).error(), Error::kNoObject);
}

TEST(ProtoModbusMap, HoldingRegistersCarryTheConfiguration) {
  for (const char* name : {"slave_address", "baud_rate", "parity", "angle_mode", "filter_window",
                           "alarm_pitch_limit", "alarm_roll_limit", "alarm_hysteresis",
                           "alarm_debounce", "pitch_preset", "roll_preset", "command"}) {
    const ModbusRegister* r = find_register(name);
    ASSERT_NE(r, nullptr) << name;
    EXPECT_EQ(r->kind, RegisterKind::kHolding) << name;
  }
  EXPECT_EQ(register_limits(*find_register("slave_address")).default_value, 1);
  EXPECT_EQ(register_limits(*find_register("baud_rate")).default_value, 1);  // 19200
  EXPECT_EQ(register_limits(*find_register("parity")).default_value, 1);     // even: 8E1
}

TEST(ProtoModbusMap, NamesUniqueNoOverlapsAndOdMirrorsAgree) {
  std::set<std::string> names;
  std::set<std::pair<int, int>> words;
  for (const ModbusRegister& r : modbus_registers()) {
    EXPECT_TRUE(names.insert(std::string(r.name)).second) << r.name;
    for (int w = 0; w < word_count(r.type); ++w)
      EXPECT_TRUE(words.insert({static_cast<int>(r.kind), r.address + w}).second) << r.name;
    EXPECT_FALSE(r.description.empty());
    if (r.od_index == 0) continue;
    // A register mirrors an entry whose wire value fits its words.
    auto e = find_entry(r.od_index, r.od_sub);
    ASSERT_TRUE(e.ok()) << r.name;
    EXPECT_LE(type_size((*e)->type), 2 * word_count(r.type)) << r.name;
    EXPECT_EQ((*e)->type == DataType::kReal32, r.type == RegisterType::kFloat32) << r.name;
  }
}

TEST(ProtoModbusMap, LimitsComeFromTheObjectDictionary) {
  // Written out from protocol/od_table.cpp: 0x2400:1 is 1..18000, default 1000, protected.
  const RegisterLimits pitch_limit = register_limits(*find_register("alarm_pitch_limit"));
  EXPECT_EQ(pitch_limit.min, 1);
  EXPECT_EQ(pitch_limit.max, 18000);
  EXPECT_EQ(pitch_limit.default_value, 1000);
  EXPECT_TRUE(pitch_limit.needs_unlock);
  EXPECT_EQ(pitch_limit.access, Access::kRw);
  // An input register is read-only whatever its entry.
  EXPECT_EQ(register_limits(*find_register("pitch")).access, Access::kRo);
  // The one register without an entry keeps its own: the command, 1..2, protected.
  const RegisterLimits command = register_limits(*find_register("command"));
  EXPECT_EQ(command.min, 1);
  EXPECT_EQ(command.max, 2);
  EXPECT_TRUE(command.needs_unlock);
}

TEST(ProtoModbusMap, ReadsChecked) {
  EXPECT_TRUE(check_register_read(RegisterKind::kInput, 0, 13).ok());
  EXPECT_EQ(check_register_read(RegisterKind::kInput, 0, 14).error(), Error::kNoObject);
  EXPECT_EQ(check_register_read(RegisterKind::kInput, 0, 0).error(), Error::kLengthMismatch);
  EXPECT_TRUE(check_register_read(RegisterKind::kHolding, 0, 13).ok());
  EXPECT_EQ(check_register_read(RegisterKind::kHolding, 12, 2).error(), Error::kNoObject);  // gap
  EXPECT_TRUE(check_register_read(RegisterKind::kHolding, 16, 2).ok());
  EXPECT_EQ(check_register_read(RegisterKind::kHolding, 18, 2).error(), Error::kWriteOnly);
  EXPECT_EQ(check_register_read(RegisterKind::kHolding, 0xFFFF, 2).error(), Error::kNoObject);
}

TEST(ProtoModbusMap, WritesCheckedAsAWhole) {
  const std::vector<std::uint16_t> ok{2, 1, 1, 1, 10};
  EXPECT_TRUE(check_holding_write(3, std::span(ok).subspan(3), false).ok());
  EXPECT_TRUE(check_holding_write(0, ok, false).ok());
  std::vector<std::uint16_t> bad = ok;
  bad[4] = 101;  // filter window too long: nothing applies
  EXPECT_EQ(check_holding_write(0, bad, false).error(), Error::kOutOfRange);
  EXPECT_EQ(check_holding_write(0, std::vector<std::uint16_t>{0}, false).error(),
            Error::kOutOfRange);  // slave address 0
  EXPECT_EQ(check_holding_write(5, std::vector<std::uint16_t>{1500}, false).error(),
            Error::kLocked);
  EXPECT_TRUE(check_holding_write(5, std::vector<std::uint16_t>{1500}, true).ok());
  EXPECT_EQ(check_holding_write(13, std::vector<std::uint16_t>{1}, true).error(), Error::kNoObject);
  EXPECT_EQ(check_holding_write(16, std::vector<std::uint16_t>{1, 2}, true).error(),
            Error::kReadOnly);
  EXPECT_EQ(check_holding_write(18, std::vector<std::uint16_t>{1}, true).error(),
            Error::kLengthMismatch);  // half a key
  EXPECT_EQ(check_holding_write(19, std::vector<std::uint16_t>{1}, true).error(),
            Error::kLengthMismatch);
  EXPECT_TRUE(check_holding_write(18, std::vector<std::uint16_t>{0xDEAD, 0xBEEF}, false).ok());
  const auto preset = static_cast<std::uint16_t>(static_cast<std::int16_t>(-18000));
  EXPECT_TRUE(check_holding_write(10, std::vector<std::uint16_t>{preset}, true).ok());
  const auto too_low = static_cast<std::uint16_t>(static_cast<std::int16_t>(-18001));
  EXPECT_EQ(check_holding_write(10, std::vector<std::uint16_t>{too_low}, true).error(),
            Error::kOutOfRange);
  EXPECT_EQ(check_holding_write(12, std::vector<std::uint16_t>{kModbusCommandStore}, false).error(),
            Error::kLocked);
  EXPECT_TRUE(
      check_holding_write(12, std::vector<std::uint16_t>{kModbusCommandRestore}, true).ok());
  EXPECT_EQ(check_holding_write(12, std::vector<std::uint16_t>{3}, true).error(),
            Error::kOutOfRange);
  EXPECT_EQ(check_holding_write(20, std::vector<std::uint16_t>{1}, false).error(),
            Error::kOutOfRange);
  EXPECT_EQ(check_holding_write(0, {}, false).error(), Error::kLengthMismatch);
}

TEST(ProtoModbusWords, FloatAbcdAndU32) {
  EXPECT_EQ(float_to_words(1.0f), (std::array<std::uint16_t, 2>{0x3F80, 0x0000}));
  EXPECT_EQ(float_to_words(-12.5f), (std::array<std::uint16_t, 2>{0xC148, 0x0000}));
  EXPECT_EQ(words_to_float(0x42F6, 0xE979), 123.456f);
  EXPECT_EQ(u32_to_words(0x12345678), (std::array<std::uint16_t, 2>{0x1234, 0x5678}));
  EXPECT_EQ(words_to_u32(0x1234, 0x5678), 0x12345678u);
  for (float f : {0.0f, -0.0f, 179.99f, -180.0f, 1e-7f}) {
    const auto w = float_to_words(f);
    EXPECT_EQ(words_to_float(w[0], w[1]), f);
  }
}

TEST(ProtoModbusCrc, CheckValueAndFrame) {
  const std::string check = "123456789";
  EXPECT_EQ(
      modbus_crc16(std::span(reinterpret_cast<const std::uint8_t*>(check.data()), check.size())),
      0x4B37);
  // Read input registers 0..1 of slave 1: 01 04 00 00 00 02, CRC 71 CB (low byte first).
  const std::vector<std::uint8_t> request{0x01, 0x04, 0x00, 0x00, 0x00, 0x02};
  EXPECT_EQ(modbus_crc16(request), 0xCB71);
}

}  // namespace
}  // namespace inclino::protocol
