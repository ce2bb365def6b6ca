// NMT and SYNC frames: bytes written out from CiA 301 §7.2.8.3.1 and §7.2.5.3.1.
#include "protocol/nmt.hpp"

#include <gtest/gtest.h>

namespace inclino::protocol {
namespace {

// Frames written out by hand: identifier and payload bytes.
constexpr auto frame = &make_frame;

TEST(NmtFrame, EncodesCommandAndNode) {
  EXPECT_EQ(encode_nmt(NmtCommand::kStart, 5), frame(0x000, {0x01, 0x05}));
  EXPECT_EQ(encode_nmt(NmtCommand::kStop, 0), frame(0x000, {0x02, 0x00}));
  EXPECT_EQ(encode_nmt(NmtCommand::kEnterPreOperational, 127), frame(0x000, {0x80, 0x7F}));
  EXPECT_EQ(encode_nmt(NmtCommand::kResetNode, 1), frame(0x000, {0x81, 0x01}));
  EXPECT_EQ(encode_nmt(NmtCommand::kResetCommunication, 0), frame(0x000, {0x82, 0x00}));
}

TEST(NmtFrame, ParsesEveryCommand) {
  EXPECT_EQ(*parse_nmt(frame(0x000, {0x01, 0x05})), (NmtRequest{NmtCommand::kStart, 5}));
  EXPECT_EQ(*parse_nmt(frame(0x000, {0x02, 0x00})), (NmtRequest{NmtCommand::kStop, 0}));
  EXPECT_EQ(*parse_nmt(frame(0x000, {0x80, 0x7F})),
            (NmtRequest{NmtCommand::kEnterPreOperational, 127}));
  EXPECT_EQ(*parse_nmt(frame(0x000, {0x81, 0x01})), (NmtRequest{NmtCommand::kResetNode, 1}));
  EXPECT_EQ(*parse_nmt(frame(0x000, {0x82, 0x00})),
            (NmtRequest{NmtCommand::kResetCommunication, 0}));
}

TEST(NmtFrame, RefusesWrongFrames) {
  EXPECT_EQ(parse_nmt(frame(0x000, {0x01})).error(), Error::kWrongDlc);
  EXPECT_EQ(parse_nmt(frame(0x000, {0x01, 0x05, 0x00})).error(), Error::kWrongDlc);
  EXPECT_EQ(parse_nmt(frame(0x000, {})).error(), Error::kWrongDlc);
  EXPECT_EQ(parse_nmt(frame(0x001, {0x01, 0x05})).error(), Error::kWrongId);
  CanFrame rtr = frame(0x000, {0x01, 0x05});
  rtr.rtr = true;
  EXPECT_EQ(parse_nmt(rtr).error(), Error::kWrongId);
  CanFrame ext = frame(0x000, {0x01, 0x05});
  ext.extended = true;
  EXPECT_EQ(parse_nmt(ext).error(), Error::kWrongId);
  EXPECT_EQ(parse_nmt(frame(0x000, {0x03, 0x05})).error(), Error::kMalformed);
  EXPECT_EQ(parse_nmt(frame(0x000, {0x00, 0x05})).error(), Error::kMalformed);
  EXPECT_EQ(parse_nmt(frame(0x000, {0x01, 0x80})).error(), Error::kMalformed);
}

TEST(SyncFrame, EncodesWithAndWithoutCounter) {
  EXPECT_EQ(encode_sync(std::nullopt), frame(0x080, {}));
  EXPECT_EQ(encode_sync(std::uint8_t{1}), frame(0x080, {0x01}));
  EXPECT_EQ(encode_sync(std::uint8_t{240}, 0x090), frame(0x090, {0xF0}));
}

TEST(SyncFrame, ParsesCounterRange) {
  EXPECT_EQ(*parse_sync(frame(0x080, {})), Sync{});
  EXPECT_EQ(parse_sync(frame(0x080, {0x01}))->counter, std::optional<std::uint8_t>(1));
  EXPECT_EQ(parse_sync(frame(0x080, {0xF0}))->counter, std::optional<std::uint8_t>(240));
  EXPECT_EQ(parse_sync(frame(0x080, {0x00})).error(), Error::kOutOfRange);
  EXPECT_EQ(parse_sync(frame(0x080, {0xF1})).error(), Error::kOutOfRange);
  EXPECT_EQ(parse_sync(frame(0x080, {0x01, 0x00})).error(), Error::kWrongDlc);
  EXPECT_EQ(parse_sync(frame(0x081, {})).error(), Error::kWrongId);  // EMCY of node 1
  EXPECT_EQ(parse_sync(frame(0x090, {0x07}), 0x090)->counter, std::optional<std::uint8_t>(7));
  // 0x1005 with bit 30 (generate) set still names CAN-ID 0x080.
  EXPECT_TRUE(parse_sync(frame(0x080, {}), 0x40000080u).ok());
}

TEST(RestrictedCanId, MatchesCiA301Table) {
  for (std::uint32_t id : {0x000u, 0x001u, 0x07Fu, 0x101u, 0x180u, 0x581u, 0x5FFu, 0x601u, 0x67Fu,
                           0x6E0u, 0x6FFu, 0x701u, 0x77Fu, 0x780u, 0x7FFu})
    EXPECT_TRUE(restricted_can_id(id)) << std::hex << id;
  for (std::uint32_t id :
       {0x080u, 0x081u, 0x100u, 0x181u, 0x1FFu, 0x481u, 0x580u, 0x600u, 0x680u, 0x6DFu, 0x700u})
    EXPECT_FALSE(restricted_can_id(id)) << std::hex << id;
}

}  // namespace
}  // namespace inclino::protocol
