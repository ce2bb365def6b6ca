// EMCY producer and error history: frames written out from CiA 301 §7.2.7.3.1
// (0x080+n: code LE, error register, 5 manufacturer bytes) and 0x1003 entries (code | info << 16).
#include "device/canopen/emcy.hpp"

#include <gtest/gtest.h>

namespace inclino::device {
namespace {

using protocol::CanFrame;
using protocol::Error;

// Frames written out by hand: identifier and payload bytes.
constexpr auto frame = &protocol::make_frame;

TEST(EmcyCodes, AreCiA301Table21) {
  EXPECT_EQ(emcy_code::kErrorReset, 0x0000);
  EXPECT_EQ(emcy_code::kDeviceHardware, 0x5000);
  EXPECT_EQ(emcy_code::kDataSet, 0x6300);
  EXPECT_EQ(emcy_code::kCommunication, 0x8100);
  EXPECT_EQ(emcy_code::kCanOverrun, 0x8110);
  EXPECT_EQ(emcy_code::kErrorPassive, 0x8120);
  EXPECT_EQ(emcy_code::kBusOffRecovered, 0x8140);
}

TEST(Emcy, RaiseSendsCodeRegisterAndManufacturerBytes) {
  Emcy e(5);
  EXPECT_EQ(e.cob_id(), 0x085u);
  EXPECT_EQ(e.error_register(), 0x00);
  EXPECT_TRUE(e.raise(0x5000, kErrRegManufacturer, {0x11, 0x22, 0x33, 0x44, 0x55}));
  EXPECT_EQ(e.error_register(), 0x81);
  EXPECT_EQ(e.poll(0), frame(0x085, {0x00, 0x50, 0x81, 0x11, 0x22, 0x33, 0x44, 0x55}));
  EXPECT_FALSE(e.poll(1));
}

TEST(Emcy, GenericBitAloneAndReservedBitNeverSet) {
  Emcy e(1);
  e.raise(0x6300, 0);
  EXPECT_EQ(e.error_register(), 0x01);
  e.raise(0x8110, kErrRegCommunication | 0x40);
  EXPECT_EQ(e.error_register(), 0x11);
  EXPECT_EQ(e.poll(0), frame(0x081, {0x00, 0x63, 0x01, 0, 0, 0, 0, 0}));
  EXPECT_EQ(e.poll(0), frame(0x081, {0x10, 0x81, 0x11, 0, 0, 0, 0, 0}));
}

TEST(Emcy, RaisingAnActiveConditionDoesNothing) {
  Emcy e(5);
  EXPECT_TRUE(e.raise(0x5000, 0));
  EXPECT_FALSE(e.raise(0x5000, kErrRegTemperature));
  EXPECT_EQ(e.error_register(), 0x01);
  EXPECT_EQ(e.pending(), 1u);
  EXPECT_EQ(*e.read_history(0), 1u);
}

TEST(Emcy, ClearSendsErrorResetWithTheRemainingRegister) {
  Emcy e(5);
  e.raise(0x5000, kErrRegManufacturer);
  e.raise(0x8120, kErrRegCommunication);
  EXPECT_EQ(e.error_register(), 0x91);
  EXPECT_TRUE(e.clear(0x5000));
  EXPECT_FALSE(e.active(0x5000));
  EXPECT_TRUE(e.active(0x8120));
  EXPECT_EQ(e.error_register(), 0x11);
  EXPECT_TRUE(e.clear(0x8120));
  EXPECT_EQ(e.error_register(), 0x00);
  EXPECT_FALSE(e.clear(0x8120));  // not active any more: nothing
  EXPECT_EQ(e.poll(0), frame(0x085, {0x00, 0x50, 0x81, 0, 0, 0, 0, 0}));
  EXPECT_EQ(e.poll(0), frame(0x085, {0x20, 0x81, 0x91, 0, 0, 0, 0, 0}));
  EXPECT_EQ(e.poll(0), frame(0x085, {0x00, 0x00, 0x11, 0, 0, 0, 0, 0}));
  EXPECT_EQ(e.poll(0), frame(0x085, {0x00, 0x00, 0x00, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(e.poll(0));
  // History keeps the errors, not the resets.
  EXPECT_EQ(*e.read_history(0), 2u);
}

TEST(Emcy, HistoryNewestFirstUpToEight) {
  Emcy e(5);
  e.raise(0x5000, 0, {0xAB, 0xCD, 0, 0, 0});
  EXPECT_EQ(*e.read_history(0), 1u);
  EXPECT_EQ(*e.read_history(1), 0xCDAB5000u);
  e.raise(0x6300, 0);
  EXPECT_EQ(*e.read_history(0), 2u);
  EXPECT_EQ(*e.read_history(1), 0x00006300u);
  EXPECT_EQ(*e.read_history(2), 0xCDAB5000u);
  EXPECT_EQ(e.read_history(3).error(), Error::kNoSubindex);
  // Raise and clear codes 0xFF01..0xFF09: the history holds the eight newest.
  for (std::uint16_t code = 0xFF01; code <= 0xFF09; ++code) {
    e.raise(code, 0);
    e.clear(code);
  }
  EXPECT_EQ(*e.read_history(0), 8u);
  EXPECT_EQ(*e.read_history(1), 0xFF09u);
  EXPECT_EQ(*e.read_history(8), 0xFF02u);
  EXPECT_EQ(e.read_history(9).error(), Error::kNoSubindex);
}

TEST(Emcy, HistoryWrites) {
  Emcy e(5);
  e.raise(0x5000, 0);
  e.raise(0x6300, 0);
  EXPECT_EQ(e.write_history(0, 1).error(), Error::kOutOfRange);  // SDO abort 0x06090030
  EXPECT_EQ(e.write_history(1, 0).error(), Error::kReadOnly);
  EXPECT_EQ(e.write_history(9, 0).error(), Error::kNoSubindex);
  EXPECT_EQ(*e.read_history(0), 2u);
  EXPECT_TRUE(e.write_history(0, 0).ok());
  EXPECT_EQ(*e.read_history(0), 0u);
  EXPECT_EQ(e.read_history(1).error(), Error::kNoSubindex);
  // Clearing the history does not clear the conditions.
  EXPECT_EQ(e.error_register(), 0x01);
  EXPECT_TRUE(e.active(0x5000));
}

TEST(Emcy, InhibitTimeSpacesFramesAndLosesNone) {
  Emcy e(5);
  e.set_inhibit_100us(50);  // 5 ms
  e.raise(0x5000, 0);
  e.raise(0x6300, 0);
  e.raise(0x8110, kErrRegCommunication);
  EXPECT_EQ(e.poll(1'000), frame(0x085, {0x00, 0x50, 0x01, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(e.poll(1'000));
  EXPECT_FALSE(e.poll(5'999));
  EXPECT_EQ(e.poll(6'000), frame(0x085, {0x00, 0x63, 0x01, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(e.poll(10'999));
  EXPECT_EQ(e.poll(20'000), frame(0x085, {0x10, 0x81, 0x11, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(e.poll(21'000));
  // Inhibit counts from the last frame: a new error 3 ms after it waits 2 ms more.
  e.raise(0x8120, kErrRegCommunication);
  EXPECT_FALSE(e.poll(23'000));
  EXPECT_EQ(e.poll(25'000), frame(0x085, {0x20, 0x81, 0x11, 0, 0, 0, 0, 0}));
}

TEST(Emcy, QueueOverflowDropsTheNewestAndCountsIt) {
  Emcy e(5);
  for (std::uint16_t code = 0xFF01; code <= 0xFF0A; ++code) e.raise(code, 0);  // 10 frames
  EXPECT_EQ(e.pending(), Emcy::kQueueDepth);
  EXPECT_EQ(e.dropped(), 2u);
  for (std::uint16_t code = 0xFF01; code <= 0xFF08; ++code) {
    const auto f = e.poll(0);
    ASSERT_TRUE(f);
    EXPECT_EQ(f->data[0], code & 0xFF);
    EXPECT_EQ(f->data[1], 0xFF);
  }
  EXPECT_FALSE(e.poll(0));
  EXPECT_TRUE(e.active(0xFF0A));           // still recorded
  EXPECT_EQ(*e.read_history(1), 0xFF0Au);  // and in the history
}

TEST(Emcy, InvalidCobIdSuppressesFramesButKeepsTheState) {
  Emcy e(5);
  e.raise(0x5000, 0);
  ASSERT_TRUE(e.set_cob_id(0x80000085u).ok());
  EXPECT_EQ(e.cob_id(), 0x80000085u);
  EXPECT_FALSE(e.poll(0));  // the waiting frame is gone with the producer
  e.raise(0x6300, 0);
  EXPECT_EQ(e.pending(), 0u);
  EXPECT_FALSE(e.poll(0));
  EXPECT_EQ(e.error_register(), 0x01);
  EXPECT_EQ(*e.read_history(0), 2u);
  // A new CAN-ID while invalid, then valid again.
  ASSERT_TRUE(e.set_cob_id(0x800000A0u).ok());
  ASSERT_TRUE(e.set_cob_id(0x000000A0u).ok());
  e.clear(0x6300);
  EXPECT_EQ(e.poll(0), frame(0x0A0, {0x00, 0x00, 0x01, 0, 0, 0, 0, 0}));
}

TEST(Emcy, CobIdRules) {
  Emcy e(5);
  EXPECT_EQ(Emcy::check_cob_id(0x40000085u).error(), Error::kOutOfRange);  // bit 30 reserved
  EXPECT_EQ(Emcy::check_cob_id(0x20000085u).error(), Error::kOutOfRange);  // 29-bit
  EXPECT_EQ(Emcy::check_cob_id(0x00000885u).error(), Error::kOutOfRange);  // bit 11
  EXPECT_EQ(Emcy::check_cob_id(0x00000000u).error(), Error::kOutOfRange);  // NMT
  EXPECT_EQ(Emcy::check_cob_id(0x00000705u).error(), Error::kOutOfRange);  // heartbeat
  EXPECT_EQ(Emcy::check_cob_id(0x00000605u).error(), Error::kOutOfRange);  // SDO rx
  EXPECT_TRUE(Emcy::check_cob_id(0x80000705u).ok());  // invalid: any CAN-ID may be parked
  EXPECT_TRUE(Emcy::check_cob_id(0x00000085u).ok());
  // A new CAN-ID while valid: refused, the old one stays.
  EXPECT_EQ(e.set_cob_id(0x000000A0u).error(), Error::kDeviceState);
  EXPECT_EQ(e.cob_id(), 0x085u);
  EXPECT_TRUE(e.set_cob_id(0x00000085u).ok());  // the same one: fine
}

TEST(Emcy, DefaultCobIdFollowsTheNodeId) {
  Emcy e(5);
  e.set_node(9);
  EXPECT_EQ(e.cob_id(), 0x089u);
  e.raise(0x5000, 0);
  EXPECT_EQ(e.poll(0), frame(0x089, {0x00, 0x50, 0x01, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(e.set_cob_id(0x800000A0u).ok());
  ASSERT_TRUE(e.set_cob_id(0x000000A0u).ok());
  e.set_node(10);
  EXPECT_EQ(e.cob_id(), 0x0A0u);  // a configured COB-ID stays
}

}  // namespace
}  // namespace inclino::device
