// device::SdoServer, the SDO server state machine: hand-made request frames in, the expected reply
// bytes out (CiA 301 §7.2.4.3.3-6, the table at the top of device/canopen/sdo_server.hpp), time passed in.
#include "device/canopen/sdo_server.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <map>
#include <optional>
#include <utility>
#include <vector>

namespace inclino::device {
namespace {

namespace P = protocol;
using Bytes8 = std::array<std::uint8_t, 8>;
using Bytes = std::vector<std::uint8_t>;

Bytes text(const char* s) {
  return Bytes(s, s + std::strlen(s));
}

// An object dictionary of byte strings: counts reads, records writes, fails on demand.
class FakeTarget : public SdoTarget {
 public:
  struct Write {
    P::SdoAddress address;
    Bytes data;
    bool size_indicated;
    std::int64_t now_us;
  };

  P::Result<Bytes> sdo_read(P::SdoAddress address, std::int64_t) override {
    ++reads;
    if (read_error) return *read_error;
    const auto it = values.find({address.index, address.sub});
    if (it == values.end()) return P::Error::kNoObject;
    return it->second;
  }
  P::Status sdo_write(P::SdoAddress address, std::span<const std::uint8_t> data,
                      bool size_indicated, std::int64_t now_us) override {
    writes.push_back({address, Bytes(data.begin(), data.end()), size_indicated, now_us});
    if (write_error) return *write_error;
    return P::Ok{};
  }

  std::map<std::pair<std::uint16_t, std::uint8_t>, Bytes> values;
  std::optional<P::Error> read_error;
  std::optional<P::Error> write_error;
  int reads = 0;
  std::vector<Write> writes;
};

P::CanFrame request(Bytes8 bytes, std::uint32_t id = 0x601, std::uint8_t dlc = 8) {
  P::CanFrame f;
  f.id = id;
  f.dlc = dlc;
  f.data = bytes;
  return f;
}

class SdoServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    target_.values[{0x6010, 0}] = {0x2A};
    target_.values[{0x6010, 1}] = {0xD2, 0x04};
    target_.values[{0x6010, 2}] = {0x01, 0x02, 0x03};
    target_.values[{0x1000, 0}] = {0x9A, 0x01, 0x00, 0x00};
    target_.values[{0x1008, 0}] = text("Inclino IT-2 CANopen");  // 20 bytes
    target_.values[{0x1009, 0}] = text("ABCDEFG");               // 7
    target_.values[{0x100A, 0}] = text("ABCDEFGH");              // 8
    target_.values[{0x100A, 1}] = text("ABCDEFGHIJKLMN");        // 14
    target_.values[{0x100A, 2}] = text("ABCDE");                 // 5
    target_.values[{0x100A, 3}] = {};                            // empty
  }

  // Feeds one frame at now_us; the reply's bytes (nullopt when none).
  std::optional<Bytes8> send(Bytes8 bytes, std::int64_t now_us = 0) {
    last_ = server_.on_request(request(bytes), target_, now_us);
    if (!last_.reply) return std::nullopt;
    EXPECT_EQ(last_.reply->id, 0x581u);
    EXPECT_EQ(last_.reply->dlc, 8);
    EXPECT_FALSE(last_.reply->extended);
    EXPECT_EQ(last_.aborted, last_.reply->data[0] == 0x80);
    return last_.reply->data;
  }

  FakeTarget target_;
  SdoServer server_{1};
  SdoServerResult last_;
};

TEST_F(SdoServerTest, ExpeditedUploadOfOneToFourBytes) {
  EXPECT_EQ(send({0x40, 0x10, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes8{0x4F, 0x10, 0x60, 0x00, 0x2A, 0x00, 0x00, 0x00}));
  EXPECT_EQ(send({0x40, 0x10, 0x60, 0x01, 0, 0, 0, 0}),
            (Bytes8{0x4B, 0x10, 0x60, 0x01, 0xD2, 0x04, 0x00, 0x00}));
  EXPECT_EQ(send({0x40, 0x10, 0x60, 0x02, 0, 0, 0, 0}),
            (Bytes8{0x47, 0x10, 0x60, 0x02, 0x01, 0x02, 0x03, 0x00}));
  EXPECT_EQ(send({0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes8{0x43, 0x00, 0x10, 0x00, 0x9A, 0x01, 0x00, 0x00}));
  EXPECT_FALSE(last_.aborted);
  EXPECT_FALSE(server_.busy());
  EXPECT_EQ(target_.reads, 4);
}

TEST_F(SdoServerTest, ExpeditedDownloadOfOneToFourBytesAndUnsized) {
  EXPECT_EQ(send({0x2F, 0x17, 0x10, 0x00, 0x05, 0xEE, 0xEE, 0xEE}, 10),
            (Bytes8{0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}));
  EXPECT_EQ(send({0x2B, 0x17, 0x10, 0x00, 0xF4, 0x01, 0xEE, 0xEE}, 20),
            (Bytes8{0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}));
  EXPECT_EQ(send({0x27, 0x00, 0x24, 0x01, 0x01, 0x02, 0x03, 0xEE}),
            (Bytes8{0x60, 0x00, 0x24, 0x01, 0, 0, 0, 0}));
  EXPECT_EQ(send({0x23, 0x00, 0x24, 0x02, 0x01, 0x02, 0x03, 0x04}),
            (Bytes8{0x60, 0x00, 0x24, 0x02, 0, 0, 0, 0}));
  EXPECT_EQ(send({0x22, 0x00, 0x24, 0x03, 0x0A, 0x0B, 0x0C, 0x0D}),
            (Bytes8{0x60, 0x00, 0x24, 0x03, 0, 0, 0, 0}));
  ASSERT_EQ(target_.writes.size(), 5u);
  EXPECT_EQ(target_.writes[0].address, (P::SdoAddress{0x1017, 0}));
  EXPECT_EQ(target_.writes[0].data, (Bytes{0x05}));
  EXPECT_TRUE(target_.writes[0].size_indicated);
  EXPECT_EQ(target_.writes[0].now_us, 10);
  EXPECT_EQ(target_.writes[1].data, (Bytes{0xF4, 0x01}));
  EXPECT_EQ(target_.writes[1].now_us, 20);
  EXPECT_EQ(target_.writes[2].data, (Bytes{0x01, 0x02, 0x03}));
  EXPECT_EQ(target_.writes[3].data, (Bytes{0x01, 0x02, 0x03, 0x04}));
  EXPECT_EQ(target_.writes[4].address, (P::SdoAddress{0x2400, 3}));
  EXPECT_EQ(target_.writes[4].data, (Bytes{0x0A, 0x0B, 0x0C, 0x0D}));
  EXPECT_FALSE(target_.writes[4].size_indicated);
  EXPECT_FALSE(server_.busy());
}

TEST_F(SdoServerTest, TargetErrorsBecomeAborts) {
  // No such object: 0x06020000.
  EXPECT_EQ(send({0x40, 0x34, 0x12, 0x05, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x34, 0x12, 0x05, 0x00, 0x00, 0x02, 0x06}));
  EXPECT_TRUE(last_.aborted);
  target_.read_error = P::Error::kWriteOnly;
  EXPECT_EQ(send({0x40, 0x10, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x10, 0x60, 0x00, 0x01, 0x00, 0x01, 0x06}));
  target_.write_error = P::Error::kReadOnly;
  EXPECT_EQ(send({0x2B, 0x10, 0x60, 0x00, 0x01, 0x00, 0, 0}),
            (Bytes8{0x80, 0x10, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06}));
  EXPECT_TRUE(last_.aborted);
  // An error a server would not answer (kMalformed maps to no code): general error 0x08000000.
  target_.write_error = P::Error::kMalformed;
  EXPECT_EQ(send({0x2F, 0x10, 0x60, 0x00, 0x01, 0, 0, 0}),
            (Bytes8{0x80, 0x10, 0x60, 0x00, 0x00, 0x00, 0x00, 0x08}));
  EXPECT_FALSE(server_.busy());
}

TEST_F(SdoServerTest, SegmentedUploadOfSevenBytes) {
  EXPECT_EQ(send({0x40, 0x09, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes8{0x41, 0x09, 0x10, 0x00, 0x07, 0x00, 0x00, 0x00}));
  EXPECT_TRUE(server_.busy());
  // t=0, n=0, c=1.
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x01, 'A', 'B', 'C', 'D', 'E', 'F', 'G'}));
  EXPECT_FALSE(server_.busy());
}

TEST_F(SdoServerTest, SegmentedUploadOfFiveAndEightBytes) {
  EXPECT_EQ(send({0x40, 0x0A, 0x10, 0x02, 0, 0, 0, 0}),
            (Bytes8{0x41, 0x0A, 0x10, 0x02, 0x05, 0x00, 0x00, 0x00}));
  // t=0, n=2, c=1: 0x05.
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x05, 'A', 'B', 'C', 'D', 'E', 0, 0}));
  EXPECT_FALSE(server_.busy());

  EXPECT_EQ(send({0x40, 0x0A, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes8{0x41, 0x0A, 0x10, 0x00, 0x08, 0x00, 0x00, 0x00}));
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x00, 'A', 'B', 'C', 'D', 'E', 'F', 'G'}));
  EXPECT_TRUE(server_.busy());
  // t=1, n=6, c=1: 0x1D.
  EXPECT_EQ(send({0x70, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x1D, 'H', 0, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(server_.busy());
}

TEST_F(SdoServerTest, SegmentedUploadOfFourteenBytes) {
  EXPECT_EQ(send({0x40, 0x0A, 0x10, 0x01, 0, 0, 0, 0}),
            (Bytes8{0x41, 0x0A, 0x10, 0x01, 0x0E, 0x00, 0x00, 0x00}));
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x00, 'A', 'B', 'C', 'D', 'E', 'F', 'G'}));
  // t=1, n=0, c=1: 0x11.
  EXPECT_EQ(send({0x70, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x11, 'H', 'I', 'J', 'K', 'L', 'M', 'N'}));
  EXPECT_FALSE(server_.busy());
}

TEST_F(SdoServerTest, SegmentedUploadOfTwentyBytesIsASnapshotReadOnce) {
  EXPECT_EQ(send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes8{0x41, 0x08, 0x10, 0x00, 0x14, 0x00, 0x00, 0x00}));
  target_.values[{0x1008, 0}] = text("changed meanwhile!!!");
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x00, 'I', 'n', 'c', 'l', 'i', 'n', 'o'}));
  EXPECT_EQ(send({0x70, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x10, ' ', 'I', 'T', '-', '2', ' ', 'C'}));
  // t=0, n=1, c=1: 0x03.
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x03, 'A', 'N', 'o', 'p', 'e', 'n', 0}));
  EXPECT_FALSE(server_.busy());
  EXPECT_EQ(target_.reads, 1);
}

TEST_F(SdoServerTest, EmptyValueUploadsSegmentedWithSizeZero) {
  EXPECT_EQ(send({0x40, 0x0A, 0x10, 0x03, 0, 0, 0, 0}),
            (Bytes8{0x41, 0x0A, 0x10, 0x03, 0x00, 0x00, 0x00, 0x00}));
  // t=0, n=7, c=1: 0x0F, no data.
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x0F, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(server_.busy());
}

TEST_F(SdoServerTest, UploadToggleErrorAbortsAndEnds) {
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x00, 'I', 'n', 'c', 'l', 'i', 'n', 'o'}));
  // The second request repeats t=0: 0x05030000 with the transfer's multiplexer.
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05}));
  EXPECT_TRUE(last_.aborted);
  EXPECT_FALSE(server_.busy());
  // First segment request with t=1.
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(send({0x70, 0, 0, 0, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05}));
  EXPECT_FALSE(server_.busy());
}

TEST_F(SdoServerTest, SegmentedDownloadWithSize) {
  // 10 bytes to 0x2F00:1.
  EXPECT_EQ(send({0x21, 0x00, 0x2F, 0x01, 0x0A, 0x00, 0x00, 0x00}, 100),
            (Bytes8{0x60, 0x00, 0x2F, 0x01, 0, 0, 0, 0}));
  EXPECT_TRUE(server_.busy());
  EXPECT_EQ(send({0x00, '0', '1', '2', '3', '4', '5', '6'}, 200),
            (Bytes8{0x20, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_TRUE(target_.writes.empty());  // written once, after the last segment
  // t=1, n=4, c=1: 0x19.
  EXPECT_EQ(send({0x19, '7', '8', '9', 0, 0, 0, 0}, 300), (Bytes8{0x30, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(last_.aborted);
  EXPECT_FALSE(server_.busy());
  ASSERT_EQ(target_.writes.size(), 1u);
  EXPECT_EQ(target_.writes[0].address, (P::SdoAddress{0x2F00, 1}));
  EXPECT_EQ(target_.writes[0].data, text("0123456789"));
  EXPECT_TRUE(target_.writes[0].size_indicated);
  EXPECT_EQ(target_.writes[0].now_us, 300);
}

TEST_F(SdoServerTest, SegmentedDownloadWithoutSize) {
  EXPECT_EQ(send({0x20, 0x00, 0x2F, 0x02, 0, 0, 0, 0}),
            (Bytes8{0x60, 0x00, 0x2F, 0x02, 0, 0, 0, 0}));
  EXPECT_EQ(send({0x00, 'a', 'b', 'c', 'd', 'e', 'f', 'g'}), (Bytes8{0x20, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(send({0x10, 'h', 'i', 'j', 'k', 'l', 'm', 'n'}), (Bytes8{0x30, 0, 0, 0, 0, 0, 0, 0}));
  // t=0, n=5, c=1: 0x0B.
  EXPECT_EQ(send({0x0B, 'o', 'p', 0, 0, 0, 0, 0}), (Bytes8{0x20, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_EQ(target_.writes.size(), 1u);
  EXPECT_EQ(target_.writes[0].data, text("abcdefghijklmnop"));
  EXPECT_FALSE(server_.busy());
}

TEST_F(SdoServerTest, SegmentedDownloadOfExactlySevenAndOfNothing) {
  send({0x21, 0x00, 0x2F, 0x01, 0x07, 0x00, 0x00, 0x00});
  EXPECT_EQ(send({0x01, 'A', 'B', 'C', 'D', 'E', 'F', 'G'}), (Bytes8{0x20, 0, 0, 0, 0, 0, 0, 0}));
  send({0x21, 0x00, 0x2F, 0x01, 0x00, 0x00, 0x00, 0x00});
  EXPECT_EQ(send({0x0F, 0, 0, 0, 0, 0, 0, 0}), (Bytes8{0x20, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_EQ(target_.writes.size(), 2u);
  EXPECT_EQ(target_.writes[0].data, text("ABCDEFG"));
  EXPECT_TRUE(target_.writes[1].data.empty());
}

TEST_F(SdoServerTest, DownloadToggleErrorAbortsAndEnds) {
  send({0x21, 0x00, 0x2F, 0x01, 0x0A, 0x00, 0x00, 0x00});
  // The first segment must carry t=0.
  EXPECT_EQ(send({0x10, '0', '1', '2', '3', '4', '5', '6'}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x00, 0x00, 0x03, 0x05}));
  EXPECT_FALSE(server_.busy());
  send({0x21, 0x00, 0x2F, 0x01, 0x0A, 0x00, 0x00, 0x00});
  send({0x00, '0', '1', '2', '3', '4', '5', '6'});
  EXPECT_EQ(send({0x09, '7', '8', '9', 0, 0, 0, 0}),  // t=0 again
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x00, 0x00, 0x03, 0x05}));
  EXPECT_FALSE(server_.busy());
  EXPECT_TRUE(target_.writes.empty());
}

TEST_F(SdoServerTest, DownloadLengthOtherThanIndicatedAborts) {
  // 10 indicated, 14 sent: 0x06070010 at the segment that passes 10.
  send({0x21, 0x00, 0x2F, 0x01, 0x0A, 0x00, 0x00, 0x00});
  send({0x00, '0', '1', '2', '3', '4', '5', '6'});
  EXPECT_EQ(send({0x10, '7', '8', '9', 'A', 'B', 'C', 'D'}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x10, 0x00, 0x07, 0x06}));
  EXPECT_FALSE(server_.busy());
  // 10 indicated, 9 sent: 0x06070010 at the last segment.
  send({0x21, 0x00, 0x2F, 0x01, 0x0A, 0x00, 0x00, 0x00});
  send({0x00, '0', '1', '2', '3', '4', '5', '6'});
  EXPECT_EQ(send({0x1B, '7', '8', 0, 0, 0, 0, 0}),  // t=1, n=5, c=1
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x10, 0x00, 0x07, 0x06}));
  EXPECT_FALSE(server_.busy());
  EXPECT_TRUE(target_.writes.empty());
}

TEST_F(SdoServerTest, DownloadBeyondTheBufferIsOutOfMemory) {
  // Indicated 257 > 256: refused at the initiate with 0x05040005.
  EXPECT_EQ(send({0x21, 0x00, 0x2F, 0x01, 0x01, 0x01, 0x00, 0x00}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x05, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server_.busy());
  // Without size: 36 segments of 7 (252 bytes) pass, a 37th of 7 (259) does not.
  send({0x20, 0x00, 0x2F, 0x01, 0, 0, 0, 0});
  bool t = false;
  for (int i = 0; i < 36; ++i, t = !t) {
    const auto cs = static_cast<std::uint8_t>(t ? 0x10 : 0x00);
    ASSERT_EQ(send({cs, 1, 2, 3, 4, 5, 6, 7}), (Bytes8{static_cast<std::uint8_t>(0x20 | cs)})) << i;
  }
  EXPECT_EQ(send({0x00, 1, 2, 3, 4, 5, 6, 7}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x05, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server_.busy());
  EXPECT_TRUE(target_.writes.empty());
}

TEST_F(SdoServerTest, DownloadOfExactlyTheBufferIsWritten) {
  // 256 = 0x100 indicated: 36 segments of 7 and a last one of 4 (t=0, n=3, c=1: 0x07).
  send({0x21, 0x00, 0x2F, 0x01, 0x00, 0x01, 0x00, 0x00});
  bool t = false;
  for (int i = 0; i < 36; ++i, t = !t)
    send({static_cast<std::uint8_t>(t ? 0x10 : 0x00), 1, 2, 3, 4, 5, 6, 7});
  EXPECT_EQ(send({0x07, 9, 9, 9, 9, 0, 0, 0}), (Bytes8{0x20, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_EQ(target_.writes.size(), 1u);
  EXPECT_EQ(target_.writes[0].data.size(), 256u);
  EXPECT_EQ(target_.writes[0].data[251], 7);
  EXPECT_EQ(target_.writes[0].data[255], 9);
}

TEST_F(SdoServerTest, SegmentedWriteRefusedByTheTarget) {
  target_.write_error = P::Error::kLengthTooHigh;
  send({0x21, 0x00, 0x2F, 0x01, 0x08, 0x00, 0x00, 0x00});
  send({0x00, '0', '1', '2', '3', '4', '5', '6'});
  // t=1, n=6, c=1: 0x1D; the target refuses: 0x06070012.
  EXPECT_EQ(send({0x1D, '7', 0, 0, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x12, 0x00, 0x07, 0x06}));
  EXPECT_TRUE(last_.aborted);
  EXPECT_FALSE(server_.busy());
  ASSERT_EQ(target_.writes.size(), 1u);
  EXPECT_EQ(target_.writes[0].data, text("01234567"));
}

TEST_F(SdoServerTest, PollAbortsATransferIdleLongerThanTheTimeout) {
  SdoServer server(1, 500'000);
  ASSERT_TRUE(server.on_request(request({0x40, 0x08, 0x10, 0x00}), target_, 1'000).reply);
  EXPECT_FALSE(server.poll(501'000).reply);  // exactly the timeout: not yet
  ASSERT_TRUE(server.on_request(request({0x60}), target_, 400'000).reply);  // activity: restarts
  EXPECT_FALSE(server.poll(900'000).reply);
  EXPECT_TRUE(server.busy());
  const auto r = server.poll(900'001);
  ASSERT_TRUE(r.reply);
  EXPECT_TRUE(r.aborted);
  EXPECT_EQ(r.reply->id, 0x581u);
  EXPECT_EQ(r.reply->data, (Bytes8{0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server.busy());
  EXPECT_FALSE(server.poll(5'000'000).reply);  // idle: nothing to time out
  // A download times out the same way.
  server.on_request(request({0x20, 0x00, 0x2F, 0x01}), target_, 6'000'000);
  EXPECT_EQ(server.poll(6'500'001).reply->data,
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x00, 0x00, 0x04, 0x05}));
  EXPECT_TRUE(target_.writes.empty());
}

TEST_F(SdoServerTest, DefaultTimeoutIsOneSecond) {
  send({0x40, 0x08, 0x10, 0x00}, 0);
  EXPECT_FALSE(server_.poll(1'000'000).reply);
  EXPECT_TRUE(server_.poll(1'000'001).reply);
}

TEST_F(SdoServerTest, ClientAbortEndsTheTransferWithoutReply) {
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  send({0x60, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(send({0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05}), std::nullopt);
  EXPECT_FALSE(last_.aborted);
  EXPECT_FALSE(last_.malformed);
  EXPECT_FALSE(server_.busy());
  EXPECT_FALSE(server_.poll(10'000'000).reply);
  // The next segment request has no transfer.
  EXPECT_EQ(send({0x70, 0, 0, 0, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x00, 0x00, 0x00, 0x01, 0x00, 0x04, 0x05}));
  // Mid-download, and when idle.
  send({0x21, 0x00, 0x2F, 0x01, 0x0A, 0x00, 0x00, 0x00});
  EXPECT_EQ(send({0x80, 0x00, 0x2F, 0x01, 0x00, 0x00, 0x00, 0x08}), std::nullopt);
  EXPECT_FALSE(server_.busy());
  EXPECT_EQ(send({0x80, 0x00, 0x2F, 0x01, 0x00, 0x00, 0x00, 0x08}), std::nullopt);
  EXPECT_TRUE(target_.writes.empty());
}

TEST_F(SdoServerTest, BlockTransferRequestsAreAborted) {
  // Block upload initiate (ccs 5, CRC supported, blksize 127, pst 0).
  EXPECT_EQ(send({0xA4, 0x08, 0x10, 0x00, 0x7F, 0x00, 0x00, 0x00}),
            (Bytes8{0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_TRUE(last_.aborted);
  // Block download initiate (ccs 6, CRC, size 20).
  EXPECT_EQ(send({0xC6, 0x00, 0x2F, 0x01, 0x14, 0x00, 0x00, 0x00}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x01, 0x00, 0x04, 0x05}));
  // Mid-transfer: the transfer's multiplexer, and the transfer ends.
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(send({0xC6, 0x00, 0x2F, 0x01, 0x14, 0x00, 0x00, 0x00}),
            (Bytes8{0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server_.busy());
  EXPECT_EQ(target_.reads, 1);
}

TEST_F(SdoServerTest, UnknownSpecifiersAreAborted) {
  // ccs 7, and an initiate download with reserved bit 4: the frame's multiplexer.
  EXPECT_EQ(send({0xE0, 0x00, 0x24, 0x01, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x00, 0x24, 0x01, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_EQ(send({0x33, 0x00, 0x24, 0x01, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x00, 0x24, 0x01, 0x01, 0x00, 0x04, 0x05}));
  // Mid-transfer: the transfer's multiplexer.
  send({0x20, 0x00, 0x2F, 0x01, 0, 0, 0, 0});
  EXPECT_EQ(send({0xE0, 0x00, 0x24, 0x01, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server_.busy());
  EXPECT_TRUE(target_.writes.empty());
}

TEST_F(SdoServerTest, SegmentWithoutTransferIsAborted) {
  // Upload segment, download segment: 0x05040001, multiplexer 0x0000:0.
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x00, 0x00, 0x00, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_TRUE(last_.aborted);
  EXPECT_EQ(send({0x00, '0', '1', '2', '3', '4', '5', '6'}),
            (Bytes8{0x80, 0x00, 0x00, 0x00, 0x01, 0x00, 0x04, 0x05}));
  // The wrong kind of segment for the transfer in progress: the transfer ends.
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(send({0x00, '0', '1', '2', '3', '4', '5', '6'}),
            (Bytes8{0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server_.busy());
  send({0x20, 0x00, 0x2F, 0x01, 0, 0, 0, 0});
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server_.busy());
  EXPECT_TRUE(target_.writes.empty());
}

TEST_F(SdoServerTest, NewInitiateMidTransferAbortsItAndIsNotServed) {
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  send({0x60, 0, 0, 0, 0, 0, 0, 0});
  // An upload initiate for 0x1000:0: abort of the 0x1008:0 transfer, 0x05040001.
  EXPECT_EQ(send({0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server_.busy());
  EXPECT_EQ(target_.reads, 1);
  // Sent again, it is served.
  EXPECT_EQ(send({0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes8{0x43, 0x00, 0x10, 0x00, 0x9A, 0x01, 0x00, 0x00}));
  // An expedited download during a segmented download: not written.
  send({0x21, 0x00, 0x2F, 0x01, 0x0A, 0x00, 0x00, 0x00});
  EXPECT_EQ(send({0x2F, 0x17, 0x10, 0x00, 0x05, 0, 0, 0}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x01, 0x00, 0x04, 0x05}));
  // A second segmented initiate during a segmented download.
  send({0x21, 0x00, 0x2F, 0x01, 0x0A, 0x00, 0x00, 0x00});
  EXPECT_EQ(send({0x21, 0x00, 0x2F, 0x02, 0x0A, 0x00, 0x00, 0x00}),
            (Bytes8{0x80, 0x00, 0x2F, 0x01, 0x01, 0x00, 0x04, 0x05}));
  EXPECT_FALSE(server_.busy());
  EXPECT_TRUE(target_.writes.empty());
}

TEST_F(SdoServerTest, FramesOtherThanEightBytesAreIgnored) {
  for (std::uint8_t dlc : {0, 1, 4, 7}) {
    const auto r = server_.on_request(request({0x40, 0x10, 0x60, 0x00}, 0x601, dlc), target_, 0);
    EXPECT_FALSE(r.reply) << int(dlc);
    EXPECT_TRUE(r.malformed);
    EXPECT_FALSE(r.aborted);
  }
  EXPECT_EQ(target_.reads, 0);
  // Mid-transfer: ignored, the transfer goes on and its timer is not restarted.
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}, 0);
  EXPECT_TRUE(server_.on_request(request({0x60}, 0x601, 1), target_, 900'000).malformed);
  EXPECT_TRUE(server_.busy());
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}, 950'000),
            (Bytes8{0x00, 'I', 'n', 'c', 'l', 'i', 'n', 'o'}));
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}, 2'000'000);  // abort (new initiate), then restart
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}, 2'000'000);
  EXPECT_TRUE(server_.on_request(request({0x70}, 0x601, 7), target_, 2'900'000).malformed);
  EXPECT_EQ(server_.poll(3'000'001).reply->data,
            (Bytes8{0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05}));
}

TEST_F(SdoServerTest, FramesForAnotherNodeAreIgnored) {
  auto r = server_.on_request(request({0x40, 0x10, 0x60, 0x00}, 0x602), target_, 0);
  EXPECT_FALSE(r.reply);
  EXPECT_TRUE(r.malformed);
  P::CanFrame rtr = request({0x40, 0x10, 0x60, 0x00});
  rtr.rtr = true;
  EXPECT_TRUE(server_.on_request(rtr, target_, 0).malformed);
  EXPECT_EQ(target_.reads, 0);
}

TEST_F(SdoServerTest, ResetAndSetNodeDropTheTransfer) {
  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  server_.reset();
  EXPECT_FALSE(server_.busy());
  EXPECT_FALSE(server_.poll(10'000'000).reply);
  EXPECT_EQ(send({0x60, 0, 0, 0, 0, 0, 0, 0}),
            (Bytes8{0x80, 0x00, 0x00, 0x00, 0x01, 0x00, 0x04, 0x05}));

  send({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  server_.set_node(2);
  EXPECT_FALSE(server_.busy());
  EXPECT_EQ(server_.node(), 2);
  EXPECT_TRUE(server_.on_request(request({0x40, 0x10, 0x60, 0x00}, 0x601), target_, 0).malformed);
  const auto r = server_.on_request(request({0x40, 0x10, 0x60, 0x00}, 0x602), target_, 0);
  ASSERT_TRUE(r.reply);
  EXPECT_EQ(r.reply->id, 0x582u);
  EXPECT_EQ(r.reply->data, (Bytes8{0x4F, 0x10, 0x60, 0x00, 0x2A, 0, 0, 0}));
}

}  // namespace
}  // namespace inclino::device
