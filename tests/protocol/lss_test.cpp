// CiA 305 LSS codec: every frame written out by hand from the standard's byte layouts.
#include "protocol/lss.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>

namespace inclino::protocol {
namespace {

using Bytes = std::array<std::uint8_t, 8>;

CanFrame frame(std::uint32_t id, Bytes data, std::uint8_t dlc = 8) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  f.data = data;
  return f;
}

void expect_request(const CanFrame& f, const Bytes& bytes) {
  EXPECT_EQ(f.id, 0x7E5u);
  EXPECT_FALSE(f.extended);
  EXPECT_FALSE(f.rtr);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data, bytes);
}

void expect_reply(const CanFrame& f, const Bytes& bytes) {
  EXPECT_EQ(f.id, 0x7E4u);
  EXPECT_FALSE(f.extended);
  EXPECT_FALSE(f.rtr);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data, bytes);
}

TEST(ProtoLss, CobIds) {
  EXPECT_EQ(kLssMasterId, 0x7E5u);
  EXPECT_EQ(kLssSlaveId, 0x7E4u);
}

TEST(ProtoLss, BitTimingTable) {
  const std::array<std::uint16_t, 9> kbit{1000, 800, 500, 250, 125, 0, 50, 20, 10};
  for (std::uint8_t i = 0; i < 9; ++i) {
    const auto r = lss_bit_rate_kbit_s(i);
    if (i == 5) {
      ASSERT_FALSE(r.ok());
      EXPECT_EQ(r.error(), Error::kOutOfRange);
      continue;
    }
    ASSERT_TRUE(r.ok()) << int{i};
    EXPECT_EQ(*r, kbit[i]);
    const auto back = lss_bit_timing_index(kbit[i]);
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, i);
  }
  ASSERT_TRUE(lss_bit_rate_kbit_s(9).ok());  // automatic bit rate detection
  EXPECT_EQ(*lss_bit_rate_kbit_s(9), 0);
  EXPECT_FALSE(lss_bit_rate_kbit_s(10).ok());
  EXPECT_FALSE(lss_bit_rate_kbit_s(255).ok());
  EXPECT_FALSE(lss_bit_timing_index(0).ok());
  EXPECT_FALSE(lss_bit_timing_index(100).ok());
  EXPECT_FALSE(lss_bit_timing_index(1001).ok());
}

TEST(ProtoLss, NodeIdRange) {
  EXPECT_FALSE(lss_node_id_valid(0));
  EXPECT_TRUE(lss_node_id_valid(1));
  EXPECT_TRUE(lss_node_id_valid(127));
  EXPECT_FALSE(lss_node_id_valid(128));
  EXPECT_FALSE(lss_node_id_valid(0xFE));
  EXPECT_TRUE(lss_node_id_valid(0xFF));
}

TEST(ProtoLss, FastscanMatchComparesBitsCheckedToThirtyOne) {
  // Own 0x12345678; bit 31..4 equal, bit 3 differs (8 = 1000b vs 0 = 0000b).
  EXPECT_TRUE(lss_fastscan_match(0x12345678, 0x12345670, 4));
  EXPECT_FALSE(lss_fastscan_match(0x12345678, 0x12345670, 3));
  EXPECT_TRUE(lss_fastscan_match(0x12345678, 0x12345678, 0));
  EXPECT_FALSE(lss_fastscan_match(0x12345678, 0x12345679, 0));
  EXPECT_TRUE(lss_fastscan_match(0x80000000, 0x80000000, 31));
  EXPECT_FALSE(lss_fastscan_match(0x80000000, 0x00000000, 31));
  EXPECT_TRUE(lss_fastscan_match(0x7FFFFFFF, 0x00000000, 31));
}

TEST(ProtoLssMaster, SwitchStateGlobal) {
  expect_request(encode_switch_state_global(kLssModeWaiting), {0x04, 0, 0, 0, 0, 0, 0, 0});
  expect_request(encode_switch_state_global(kLssModeConfiguration), {0x04, 1, 0, 0, 0, 0, 0, 0});
}

TEST(ProtoLssMaster, SwitchStateSelectiveFourFrames) {
  const auto f = encode_switch_state_selective({0x11223344, 0x55667788, 0x00010002, 0xA1B2C3D4});
  expect_request(f[0], {0x40, 0x44, 0x33, 0x22, 0x11, 0, 0, 0});
  expect_request(f[1], {0x41, 0x88, 0x77, 0x66, 0x55, 0, 0, 0});
  expect_request(f[2], {0x42, 0x02, 0x00, 0x01, 0x00, 0, 0, 0});
  expect_request(f[3], {0x43, 0xD4, 0xC3, 0xB2, 0xA1, 0, 0, 0});
}

TEST(ProtoLssMaster, ConfigureActivateStore) {
  expect_request(encode_configure_node_id(10), {0x11, 10, 0, 0, 0, 0, 0, 0});
  expect_request(encode_configure_bit_timing(0, 3), {0x13, 0, 3, 0, 0, 0, 0, 0});
  expect_request(encode_activate_bit_timing(0x1234), {0x15, 0x34, 0x12, 0, 0, 0, 0, 0});
  expect_request(encode_store_configuration(), {0x17, 0, 0, 0, 0, 0, 0, 0});
}

TEST(ProtoLssMaster, CommandsWithoutParameters) {
  expect_request(encode_lss_command(kLssInquireVendor), {0x5A, 0, 0, 0, 0, 0, 0, 0});
  expect_request(encode_lss_command(kLssInquireProduct), {0x5B, 0, 0, 0, 0, 0, 0, 0});
  expect_request(encode_lss_command(kLssInquireRevision), {0x5C, 0, 0, 0, 0, 0, 0, 0});
  expect_request(encode_lss_command(kLssInquireSerial), {0x5D, 0, 0, 0, 0, 0, 0, 0});
  expect_request(encode_lss_command(kLssInquireNodeId), {0x5E, 0, 0, 0, 0, 0, 0, 0});
  expect_request(encode_lss_command(kLssIdentifyNonConfigured), {0x4C, 0, 0, 0, 0, 0, 0, 0});
}

TEST(ProtoLssMaster, IdentifyRemoteSlaveSixFrames) {
  const auto f = encode_identify_remote_slave(0x000001A2, 0x00000003, 0x00010000, 0x0001FFFF,
                                              0x00000100, 0x000001FF);
  expect_request(f[0], {0x46, 0xA2, 0x01, 0, 0, 0, 0, 0});
  expect_request(f[1], {0x47, 0x03, 0, 0, 0, 0, 0, 0});
  expect_request(f[2], {0x48, 0x00, 0x00, 0x01, 0x00, 0, 0, 0});
  expect_request(f[3], {0x49, 0xFF, 0xFF, 0x01, 0x00, 0, 0, 0});
  expect_request(f[4], {0x4A, 0x00, 0x01, 0, 0, 0, 0, 0});
  expect_request(f[5], {0x4B, 0xFF, 0x01, 0, 0, 0, 0, 0});
}

TEST(ProtoLssMaster, Fastscan) {
  // node-canopen's first frame: Buffer [0x51, 0, 0, 0, 0, 0x80, 0, 0].
  expect_request(encode_fastscan(0, 0x80, 0, 0), {0x51, 0, 0, 0, 0, 0x80, 0, 0});
  expect_request(encode_fastscan(0xDEADBEEF, 17, 3, 3), {0x51, 0xEF, 0xBE, 0xAD, 0xDE, 17, 3, 3});
  expect_request(encode_fastscan(0x12345678, 0, 3, 0), {0x51, 0x78, 0x56, 0x34, 0x12, 0, 3, 0});
}

TEST(ProtoLssMaster, ParseResponses) {
  auto r = parse_lss_response(frame(0x7E4, {0x44, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->command, 0x44);
  r = parse_lss_response(frame(0x7E4, {0x4F, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->command, 0x4F);
  r = parse_lss_response(frame(0x7E4, {0x50, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->command, 0x50);
  r = parse_lss_response(frame(0x7E4, {0x11, 1, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->command, 0x11);
  EXPECT_EQ(r->error, 1);
  r = parse_lss_response(frame(0x7E4, {0x13, 0xFF, 0x07, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->error, 0xFF);
  EXPECT_EQ(r->spec_error, 7);
  r = parse_lss_response(frame(0x7E4, {0x17, 2, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->error, 2);
  r = parse_lss_response(frame(0x7E4, {0x5D, 0x78, 0x56, 0x34, 0x12, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->command, 0x5D);
  EXPECT_EQ(r->number, 0x12345678u);
  r = parse_lss_response(frame(0x7E4, {0x5E, 0x0A, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->node_id, 10);
}

TEST(ProtoLssMaster, ParseResponseErrors) {
  EXPECT_EQ(parse_lss_response(frame(0x7E5, {0x4F})).error(), Error::kWrongId);
  EXPECT_EQ(parse_lss_response(frame(0x7E4, {0x4F}, 7)).error(), Error::kWrongDlc);
  EXPECT_EQ(parse_lss_response(frame(0x7E4, {0x51})).error(), Error::kInvalidCommand);
  CanFrame ext = frame(0x7E4, {0x4F});
  ext.extended = true;
  EXPECT_EQ(parse_lss_response(ext).error(), Error::kWrongId);
}

TEST(ProtoLssSlave, Replies) {
  expect_reply(encode_lss_reply(kLssSwitchSelectiveResponse), {0x44, 0, 0, 0, 0, 0, 0, 0});
  expect_reply(encode_lss_reply(kLssIdentifySlave), {0x4F, 0, 0, 0, 0, 0, 0, 0});
  expect_reply(encode_lss_reply(kLssIdentifyNonConfiguredSlave), {0x50, 0, 0, 0, 0, 0, 0, 0});
  expect_reply(encode_lss_result(kLssConfigureNodeId, 0), {0x11, 0, 0, 0, 0, 0, 0, 0});
  expect_reply(encode_lss_result(kLssConfigureNodeId, 1), {0x11, 1, 0, 0, 0, 0, 0, 0});
  expect_reply(encode_lss_result(kLssConfigureBitTiming, 1), {0x13, 1, 0, 0, 0, 0, 0, 0});
  expect_reply(encode_lss_result(kLssStoreConfiguration, 2), {0x17, 2, 0, 0, 0, 0, 0, 0});
  expect_reply(encode_lss_result(kLssStoreConfiguration, 255, 9), {0x17, 255, 9, 0, 0, 0, 0, 0});
  expect_reply(encode_inquire_identity_reply(kLssInquireVendor, 0x000001A2),
               {0x5A, 0xA2, 0x01, 0, 0, 0, 0, 0});
  expect_reply(encode_inquire_identity_reply(kLssInquireSerial, 0xA1B2C3D4),
               {0x5D, 0xD4, 0xC3, 0xB2, 0xA1, 0, 0, 0});
  expect_reply(encode_inquire_node_id_reply(0xFF), {0x5E, 0xFF, 0, 0, 0, 0, 0, 0});
}

TEST(ProtoLssSlave, ParseRequests) {
  auto r = parse_lss_request(frame(0x7E5, {0x04, 1, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->command, 0x04);
  EXPECT_EQ(r->mode, 1);

  r = parse_lss_request(frame(0x7E5, {0x43, 0xD4, 0xC3, 0xB2, 0xA1, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->command, 0x43);
  EXPECT_EQ(r->number, 0xA1B2C3D4u);

  r = parse_lss_request(frame(0x7E5, {0x11, 128, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());  // range is the slave's answer (error 1), not a parse error
  EXPECT_EQ(r->node_id, 128);

  r = parse_lss_request(frame(0x7E5, {0x13, 1, 5, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->table_selector, 1);
  EXPECT_EQ(r->table_index, 5);

  r = parse_lss_request(frame(0x7E5, {0x15, 0xE8, 0x03, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->switch_delay_ms, 1000);

  r = parse_lss_request(frame(0x7E5, {0x4B, 0xFF, 0x01, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->number, 0x1FFu);

  r = parse_lss_request(frame(0x7E5, {0x51, 0xEF, 0xBE, 0xAD, 0xDE, 17, 2, 3}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->number, 0xDEADBEEFu);
  EXPECT_EQ(r->bit_checked, 17);
  EXPECT_EQ(r->lss_sub, 2);
  EXPECT_EQ(r->lss_next, 3);

  r = parse_lss_request(frame(0x7E5, {0x51, 0, 0, 0, 0, 0x80, 0, 0}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->bit_checked, 0x80);

  const std::array<std::uint8_t, 7> no_params{0x17, 0x4C, 0x5A, 0x5B, 0x5C, 0x5D, 0x5E};
  for (std::uint8_t cs : no_params) {
    r = parse_lss_request(frame(0x7E5, {cs, 0, 0, 0, 0, 0, 0, 0}));
    ASSERT_TRUE(r.ok()) << int{cs};
    EXPECT_EQ(r->command, cs);
  }
}

TEST(ProtoLssSlave, ParseRequestErrors) {
  EXPECT_EQ(parse_lss_request(frame(0x7E4, {0x04})).error(), Error::kWrongId);
  CanFrame rtr = frame(0x7E5, {0x04});
  rtr.rtr = true;
  EXPECT_EQ(parse_lss_request(rtr).error(), Error::kWrongId);
  EXPECT_EQ(parse_lss_request(frame(0x7E5, {0x04, 1}, 2)).error(), Error::kWrongDlc);
  EXPECT_EQ(parse_lss_request(frame(0x7E5, {0x4F})).error(), Error::kInvalidCommand);
  EXPECT_EQ(parse_lss_request(frame(0x7E5, {0x44})).error(), Error::kInvalidCommand);
  EXPECT_EQ(parse_lss_request(frame(0x7E5, {0x00})).error(), Error::kInvalidCommand);
  EXPECT_EQ(parse_lss_request(frame(0x7E5, {0x04, 2})).error(), Error::kMalformed);
  EXPECT_EQ(parse_lss_request(frame(0x7E5, {0x51, 0, 0, 0, 0, 32, 0, 0})).error(),
            Error::kMalformed);
  EXPECT_EQ(parse_lss_request(frame(0x7E5, {0x51, 0, 0, 0, 0, 0x7F, 0, 0})).error(),
            Error::kMalformed);
  EXPECT_EQ(parse_lss_request(frame(0x7E5, {0x51, 0, 0, 0, 0, 31, 4, 0})).error(),
            Error::kMalformed);
  EXPECT_EQ(parse_lss_request(frame(0x7E5, {0x51, 0, 0, 0, 0, 31, 0, 4})).error(),
            Error::kMalformed);
}

}  // namespace
}  // namespace inclino::protocol
