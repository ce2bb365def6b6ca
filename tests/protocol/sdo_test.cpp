#include "protocol/sdo.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "protocol/frames.hpp"

namespace inclino::protocol {
namespace {

const SdoAddress kAddr{0x2100, 3};

TEST(ProtoSdoClient, UploadRequestBytes) {
  const CanFrame f = sdo_upload_request(5, kAddr);
  EXPECT_EQ(f.id, 0x605u);
  EXPECT_EQ(f.dlc, 8);
  const std::array<std::uint8_t, 8> expected{0x40, 0x00, 0x21, 0x03, 0, 0, 0, 0};
  EXPECT_EQ(f.data, expected);
}

TEST(ProtoSdoClient, DownloadRequestCommandBySize) {
  const std::array<std::uint8_t, 5> cs{0, 0x2F, 0x2B, 0x27, 0x23};
  for (std::uint8_t size = 1; size <= 4; ++size) {
    const CanFrame f = sdo_download_request(1, kAddr, 0xAABBCCDD, size);
    EXPECT_EQ(f.data[0], cs[size]);
    for (int i = 0; i < 4; ++i)
      EXPECT_EQ(f.data[4 + i], i < size ? (0xAABBCCDDu >> (8 * i)) & 0xFF : 0u) << i;
    auto req = parse_sdo_request(1, f);
    ASSERT_TRUE(req.ok());
    EXPECT_EQ(req->kind, SdoRequest::Kind::kDownload);
    EXPECT_EQ(req->address, kAddr);
    EXPECT_EQ(req->size, size);
    EXPECT_EQ(req->data, size == 4 ? 0xAABBCCDDu : 0xAABBCCDDu & ((1u << (8 * size)) - 1));
  }
}

TEST(ProtoSdoServer, UploadResponseCommandBySizeAndRoundTrip) {
  const std::array<std::uint8_t, 5> cs{0, 0x4F, 0x4B, 0x47, 0x43};
  for (std::uint8_t size = 1; size <= 4; ++size) {
    const CanFrame f = sdo_upload_response(9, kAddr, 0x12345678, size);
    EXPECT_EQ(f.id, 0x589u);
    EXPECT_EQ(f.data[0], cs[size]);
    auto rsp = parse_sdo_response(9, f);
    ASSERT_TRUE(rsp.ok());
    EXPECT_EQ(rsp->kind, SdoResponse::Kind::kUploadData);
    EXPECT_EQ(rsp->size, size);
    EXPECT_EQ(rsp->address, kAddr);
    EXPECT_EQ(rsp->data, size == 4 ? 0x12345678u : 0x12345678u & ((1u << (8 * size)) - 1));
  }
}

TEST(ProtoSdoServer, DownloadResponseAndAbort) {
  const CanFrame ack = sdo_download_response(1, kAddr);
  EXPECT_EQ(ack.data[0], 0x60);
  auto r = parse_sdo_response(1, ack);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, SdoResponse::Kind::kDownloadAck);

  const CanFrame abort = sdo_server_abort(1, kAddr, 0x06090030);
  const std::array<std::uint8_t, 8> expected{0x80, 0x00, 0x21, 0x03, 0x30, 0x00, 0x09, 0x06};
  EXPECT_EQ(abort.data, expected);
  r = parse_sdo_response(1, abort);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, SdoResponse::Kind::kAbort);
  EXPECT_EQ(r->data, 0x06090030u);
}

TEST(ProtoSdoServer, ParsesUploadsAbortsAndUnsizedDownloads) {
  auto up = parse_sdo_request(1, sdo_upload_request(1, {0x1017, 0}));
  ASSERT_TRUE(up.ok());
  EXPECT_EQ(up->kind, SdoRequest::Kind::kUpload);
  EXPECT_EQ(up->address, (SdoAddress{0x1017, 0}));

  auto ab = parse_sdo_request(1, sdo_client_abort(1, kAddr, 0x05040000));
  ASSERT_TRUE(ab.ok());
  EXPECT_EQ(ab->kind, SdoRequest::Kind::kAbort);
  EXPECT_EQ(ab->data, 0x05040000u);

  CanFrame f = sdo_download_request(1, kAddr, 0x01020304, 4);
  f.data[0] = 0x22;
  auto unsized = parse_sdo_request(1, f);
  ASSERT_TRUE(unsized.ok());
  EXPECT_EQ(unsized->size, 0);
  EXPECT_EQ(unsized->data, 0x01020304u);
}

TEST(ProtoSdoServer, RefusesWhatItDoesNotSupport) {
  CanFrame f = sdo_download_request(1, kAddr, 0, 4);
  // segmented download initiate, download segment, upload segment, block download/upload,
  // reserved bit 4, n bits without s, and garbage.
  for (std::uint8_t cs : {0x21, 0x20, 0x00, 0x10, 0x60, 0x70, 0xC0, 0xC6, 0xA0, 0xA4, 0x33, 0x26,
                          0xE0, 0xFF, 0x41, 0x43}) {
    f.data[0] = cs;
    EXPECT_EQ(parse_sdo_request(1, f).error(), Error::kInvalidCommand) << int(cs);
  }
  EXPECT_EQ(parse_sdo_request(2, sdo_upload_request(1, kAddr)).error(), Error::kWrongId);
  EXPECT_EQ(parse_sdo_request(1, sdo_upload_response(1, kAddr, 0, 4)).error(), Error::kWrongId);
  CanFrame shortf = sdo_upload_request(1, kAddr);
  shortf.dlc = 4;
  EXPECT_EQ(parse_sdo_request(1, shortf).error(), Error::kWrongDlc);
}

TEST(ProtoSdoClient, RefusesOddResponses) {
  CanFrame f = sdo_upload_response(1, kAddr, 0, 4);
  for (std::uint8_t cs : {0x41, 0x40, 0x00, 0x20, 0x23, 0xC0, 0x70}) {
    f.data[0] = cs;
    EXPECT_EQ(parse_sdo_response(1, f).error(), Error::kInvalidCommand) << int(cs);
  }
  f.data[0] = 0x53;  // reserved bit 4 set
  EXPECT_EQ(parse_sdo_response(1, f).error(), Error::kMalformed);
  f.data[0] = 0x42;  // expedited, size not indicated: 4 bytes
  auto r = parse_sdo_response(1, f);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->size, 4);
  EXPECT_EQ(parse_sdo_response(1, sdo_upload_request(1, kAddr)).error(), Error::kWrongId);
}

TEST(ProtoSdoClient, MatchesResponsesToRequests) {
  const SdoRequest read{SdoRequest::Kind::kUpload, kAddr, 0, 0};
  const SdoRequest write{SdoRequest::Kind::kDownload, kAddr, 1, 1};
  const SdoResponse data{SdoResponse::Kind::kUploadData, kAddr, 7, 4};
  const SdoResponse ack{SdoResponse::Kind::kDownloadAck, kAddr, 0, 0};
  const SdoResponse abort{SdoResponse::Kind::kAbort, kAddr, 0x06020000, 4};
  EXPECT_TRUE(match_sdo_response(read, data).ok());
  EXPECT_TRUE(match_sdo_response(write, ack).ok());
  EXPECT_EQ(match_sdo_response(read, ack).error(), Error::kUnexpected);
  EXPECT_EQ(match_sdo_response(write, data).error(), Error::kUnexpected);
  EXPECT_EQ(match_sdo_response(read, abort).error(), Error::kAborted);
  SdoResponse other = data;
  other.address.sub = 4;
  EXPECT_EQ(match_sdo_response(read, other).error(), Error::kUnexpected);
}

TEST(ProtoSdoServer, AbortForCarriesTheRequestMultiplexer) {
  CanFrame req = sdo_download_request(3, {0x6010, 0}, 5, 2);
  const CanFrame a = sdo_abort_for(3, req, Error::kReadOnly);
  EXPECT_EQ(a.id, 0x583u);
  auto r = parse_sdo_response(3, a);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->address, (SdoAddress{0x6010, 0}));
  EXPECT_EQ(r->data, 0x06010002u);
  EXPECT_EQ(parse_sdo_response(3, sdo_abort_for(3, req, Error::kWrongDlc))->data, 0x08000000u);
}

TEST(ProtoAbortCodes, ErrorMapping) {
  EXPECT_EQ(sdo_abort_code(Error::kNoObject), 0x06020000u);
  EXPECT_EQ(sdo_abort_code(Error::kNoSubindex), 0x06090011u);
  EXPECT_EQ(sdo_abort_code(Error::kReadOnly), 0x06010002u);
  EXPECT_EQ(sdo_abort_code(Error::kWriteOnly), 0x06010001u);
  EXPECT_EQ(sdo_abort_code(Error::kLengthMismatch), 0x06070010u);
  EXPECT_EQ(sdo_abort_code(Error::kLengthTooHigh), 0x06070012u);
  EXPECT_EQ(sdo_abort_code(Error::kLengthTooLow), 0x06070013u);
  EXPECT_EQ(sdo_abort_code(Error::kOutOfRange), 0x06090030u);
  EXPECT_EQ(sdo_abort_code(Error::kTooHigh), 0x06090031u);
  EXPECT_EQ(sdo_abort_code(Error::kTooLow), 0x06090032u);
  EXPECT_EQ(sdo_abort_code(Error::kCannotStore), 0x08000020u);
  EXPECT_EQ(sdo_abort_code(Error::kDeviceState), 0x08000022u);
  EXPECT_EQ(sdo_abort_code(Error::kLocked), 0x08000022u);
  EXPECT_EQ(sdo_abort_code(Error::kRateLimited), 0x08000021u);
  EXPECT_EQ(sdo_abort_code(Error::kInvalidCommand), 0x05040001u);
  EXPECT_EQ(sdo_abort_code(Error::kGeneral), 0x08000000u);
  EXPECT_EQ(sdo_abort_code(Error::kCrcMismatch), 0x06040043u);
  EXPECT_EQ(sdo_abort_code(Error::kTimeout), 0x05040000u);
  EXPECT_EQ(sdo_abort_code(Error::kWrongDlc), 0u);
  // Every code an Error maps to is in the table with a meaning.
  for (int i = 0; i <= static_cast<int>(Error::kGeneral); ++i) {
    const std::uint32_t code = sdo_abort_code(static_cast<Error>(i));
    if (code == 0) continue;
    EXPECT_STRNE(sdo_abort_meaning(code), "unknown abort code") << std::hex << code;
    EXPECT_STRNE(to_string(static_cast<Error>(i)), "unknown error");
  }
  EXPECT_STREQ(sdo_abort_meaning(0x12345678), "unknown abort code");
  std::set<std::uint32_t> codes;
  for (const auto& a : sdo_abort_codes()) EXPECT_TRUE(codes.insert(a.code).second);
  EXPECT_EQ(std::string(sdo_abort_meaning(0x06020000)),
            "object does not exist in the object dictionary");
}

TEST(ProtoModbusExceptions, ErrorMapping) {
  EXPECT_EQ(modbus_exception(Error::kNoObject), ModbusException::kIllegalDataAddress);
  EXPECT_EQ(modbus_exception(Error::kReadOnly), ModbusException::kIllegalDataAddress);
  EXPECT_EQ(modbus_exception(Error::kOutOfRange), ModbusException::kIllegalDataValue);
  EXPECT_EQ(modbus_exception(Error::kTooHigh), ModbusException::kIllegalDataValue);
  EXPECT_EQ(modbus_exception(Error::kLengthMismatch), ModbusException::kIllegalDataValue);
  EXPECT_EQ(modbus_exception(Error::kInvalidCommand), ModbusException::kIllegalFunction);
  EXPECT_EQ(modbus_exception(Error::kLocked), ModbusException::kIllegalFunction);
  EXPECT_EQ(modbus_exception(Error::kCannotStore), ModbusException::kServerFailure);
  EXPECT_EQ(modbus_exception(Error::kGeneral), ModbusException::kServerFailure);
}

}  // namespace
}  // namespace inclino::protocol

namespace inclino::protocol {
namespace {

std::string dump(const CanFrame& f) {
  char buf[40];
  int n = std::snprintf(buf, sizeof buf, "%03X#", static_cast<unsigned>(f.id));
  for (int i = 0; i < f.dlc; ++i) n += std::snprintf(buf + n, sizeof buf - n, "%02X", f.data[i]);
  return buf;
}

// The examples of docs/protocol.md §2 and §3.
TEST(ProtoDocExamples, FramesAsPrinted) {
  EXPECT_EQ(dump(encode_tilt(1, {12.34, -5.67, 0x01, 3})), "181#D204C9FD010300B4");
  EXPECT_EQ(dump(sdo_download_request(1, {0x1017, 0}, 500, 2)), "601#2B171000F4010000");
  EXPECT_EQ(dump(sdo_download_response(1, {0x1017, 0})), "581#6017100000000000");
  EXPECT_EQ(dump(sdo_upload_request(1, {0x6010, 0})), "601#4010600000000000");
  EXPECT_EQ(dump(sdo_upload_response(1, {0x6010, 0}, 1234, 2)), "581#4B106000D2040000");
  EXPECT_EQ(dump(sdo_abort_for(1, sdo_download_request(1, {0x2400, 1}, 1500, 2), Error::kLocked)),
            "581#8000240122000008");
}

}  // namespace
}  // namespace inclino::protocol

// Segmented transfer codecs (CiA 301 §7.2.4.3.3-6): every frame written out by hand.
namespace inclino::protocol {
namespace {

using Bytes8 = std::array<std::uint8_t, 8>;

CanFrame frame_of(std::uint32_t id, Bytes8 bytes) {
  CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data = bytes;
  return f;
}

std::vector<std::uint8_t> text_bytes(const char* s) {
  return std::vector<std::uint8_t>(s, s + std::strlen(s));
}

TEST(ProtoSdoSegmented, ClientBuilders) {
  const SdoAddress a{0x1008, 0};
  CanFrame f = sdo_download_initiate_request(5, a, 20);
  EXPECT_EQ(f.id, 0x605u);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data, (Bytes8{0x21, 0x08, 0x10, 0x00, 0x14, 0x00, 0x00, 0x00}));
  f = sdo_download_initiate_request(5, a, 20, false);
  EXPECT_EQ(f.data, (Bytes8{0x20, 0x08, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00}));
  f = sdo_download_initiate_request(5, {0x2F00, 1}, 0x01020304);
  EXPECT_EQ(f.data, (Bytes8{0x21, 0x00, 0x2F, 0x01, 0x04, 0x03, 0x02, 0x01}));

  const auto abc = text_bytes("ABCDEFGHIJ");
  // t=0, n=0, c=0: 7 bytes, more to come.
  f = sdo_download_segment_request(5, false, std::span(abc).first(7), false);
  EXPECT_EQ(f.id, 0x605u);
  EXPECT_EQ(f.data, (Bytes8{0x00, 'A', 'B', 'C', 'D', 'E', 'F', 'G'}));
  // t=1, n=4, c=1: 0x10 | 4 << 1 | 1 = 0x19.
  f = sdo_download_segment_request(5, true, std::span(abc).subspan(7, 3), true);
  EXPECT_EQ(f.data, (Bytes8{0x19, 'H', 'I', 'J', 0x00, 0x00, 0x00, 0x00}));
  // t=0, n=0, c=1: 0x01.
  f = sdo_download_segment_request(5, false, std::span(abc).first(7), true);
  EXPECT_EQ(f.data[0], 0x01);
  // t=1, n=7, c=1, no data: 0x1F.
  f = sdo_download_segment_request(5, true, {}, true);
  EXPECT_EQ(f.data, (Bytes8{0x1F, 0, 0, 0, 0, 0, 0, 0}));
  // More than 7 bytes: the first 7.
  f = sdo_download_segment_request(5, false, abc, false);
  EXPECT_EQ(f.data, (Bytes8{0x00, 'A', 'B', 'C', 'D', 'E', 'F', 'G'}));

  EXPECT_EQ(sdo_upload_segment_request(5, false).data, (Bytes8{0x60, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(sdo_upload_segment_request(5, true).data, (Bytes8{0x70, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(sdo_upload_segment_request(5, true).id, 0x605u);
}

TEST(ProtoSdoSegmented, ServerBuilders) {
  CanFrame f = sdo_upload_initiate_response(5, {0x1008, 0}, 20);
  EXPECT_EQ(f.id, 0x585u);
  EXPECT_EQ(f.data, (Bytes8{0x41, 0x08, 0x10, 0x00, 0x14, 0x00, 0x00, 0x00}));
  const auto txt = text_bytes("Inclino IT-2 CANopen");
  f = sdo_upload_segment_response(5, false, std::span(txt).first(7), false);
  EXPECT_EQ(f.id, 0x585u);
  EXPECT_EQ(f.data, (Bytes8{0x00, 'I', 'n', 'c', 'l', 'i', 'n', 'o'}));
  f = sdo_upload_segment_response(5, true, std::span(txt).subspan(7, 7), false);
  EXPECT_EQ(f.data, (Bytes8{0x10, ' ', 'I', 'T', '-', '2', ' ', 'C'}));
  // t=0, n=1, c=1: 0x03.
  f = sdo_upload_segment_response(5, false, std::span(txt).subspan(14), true);
  EXPECT_EQ(f.data, (Bytes8{0x03, 'A', 'N', 'o', 'p', 'e', 'n', 0x00}));
  // t=1, n=6, c=1: 0x1D.
  f = sdo_upload_segment_response(5, true, std::span(txt).first(1), true);
  EXPECT_EQ(f.data, (Bytes8{0x1D, 'I', 0, 0, 0, 0, 0, 0}));
  // t=1, n=0, c=1: 0x11.
  EXPECT_EQ(sdo_upload_segment_response(5, true, std::span(txt).first(7), true).data[0], 0x11);
  // t=0, n=7, c=1: 0x0F (an empty value).
  EXPECT_EQ(sdo_upload_segment_response(5, false, {}, true).data,
            (Bytes8{0x0F, 0, 0, 0, 0, 0, 0, 0}));

  EXPECT_EQ(sdo_download_segment_response(5, false).data, (Bytes8{0x20, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(sdo_download_segment_response(5, true).data, (Bytes8{0x30, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(sdo_download_segment_response(5, true).id, 0x585u);
}

TEST(ProtoSdoSegmented, ParsesClientFrames) {
  using K = SdoClientFrame::Kind;
  auto parse = [](Bytes8 b) { return parse_sdo_client_frame(5, frame_of(0x605, b)); };

  auto r = parse({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kUploadInitiate);
  EXPECT_EQ(r->address, (SdoAddress{0x1008, 0}));

  r = parse({0x2F, 0x17, 0x10, 0x00, 0x05, 0xAA, 0xBB, 0xCC});  // expedited, 1 byte
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kDownloadExpedited);
  EXPECT_EQ(r->address, (SdoAddress{0x1017, 0}));
  EXPECT_TRUE(r->size_indicated);
  EXPECT_EQ(r->size, 1u);
  EXPECT_EQ(r->data, 0x05u);
  r = parse({0x2B, 0x17, 0x10, 0x00, 0xF4, 0x01, 0xBB, 0xCC});  // 2 bytes
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->size, 2u);
  EXPECT_EQ(r->data, 0x01F4u);
  r = parse({0x22, 0x17, 0x10, 0x00, 0x01, 0x02, 0x03, 0x04});  // expedited, size not indicated
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kDownloadExpedited);
  EXPECT_FALSE(r->size_indicated);
  EXPECT_EQ(r->size, 0u);
  EXPECT_EQ(r->data, 0x04030201u);

  r = parse({0x21, 0x00, 0x2F, 0x01, 0x14, 0x00, 0x00, 0x00});  // segmented, 20 bytes
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kDownloadInitiate);
  EXPECT_EQ(r->address, (SdoAddress{0x2F00, 1}));
  EXPECT_TRUE(r->size_indicated);
  EXPECT_EQ(r->size, 20u);
  r = parse({0x20, 0x00, 0x2F, 0x01, 0x14, 0x00, 0x00, 0x00});  // segmented, no size
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kDownloadInitiate);
  EXPECT_FALSE(r->size_indicated);
  EXPECT_EQ(r->size, 0u);

  r = parse({0x10, 'A', 'B', 'C', 'D', 'E', 'F', 'G'});  // t=1, n=0, c=0
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kDownloadSegment);
  EXPECT_TRUE(r->toggle);
  EXPECT_FALSE(r->last);
  EXPECT_EQ(std::vector<std::uint8_t>(r->segment_data().begin(), r->segment_data().end()),
            text_bytes("ABCDEFG"));
  r = parse({0x0B, 'A', 'B', 0x77, 0x77, 0x77, 0x77, 0x77});  // t=0, n=5, c=1: 2 bytes
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->toggle);
  EXPECT_TRUE(r->last);
  EXPECT_EQ(r->segment_size, 2);
  EXPECT_EQ(r->segment[0], 'A');
  EXPECT_EQ(r->segment[1], 'B');
  r = parse({0x0F, 0, 0, 0, 0, 0, 0, 0});  // n=7, c=1: no data
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->segment_size, 0);
  EXPECT_TRUE(r->last);

  r = parse({0x60, 0, 0, 0, 0, 0, 0, 0});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kUploadSegment);
  EXPECT_FALSE(r->toggle);
  r = parse({0x70, 0, 0, 0, 0, 0, 0, 0});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kUploadSegment);
  EXPECT_TRUE(r->toggle);

  r = parse({0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kAbort);
  EXPECT_EQ(r->address, (SdoAddress{0x1008, 0}));
  EXPECT_EQ(r->data, 0x05040000u);

  // Block upload initiate (ccs 5: 0xA0, with CRC 0xA4) and block download initiate (ccs 6: 0xC0,
  // 0xC6 with CRC and size) are recognised as block requests.
  for (std::uint8_t cs : {0xA0, 0xA4, 0xA3}) {
    r = parse({cs, 0x08, 0x10, 0x00, 0x7F, 0x00, 0, 0});
    ASSERT_TRUE(r.ok()) << int(cs);
    EXPECT_EQ(r->kind, K::kBlockUpload);
    EXPECT_EQ(r->address, (SdoAddress{0x1008, 0}));
  }
  for (std::uint8_t cs : {0xC0, 0xC6, 0xC1}) {
    r = parse({cs, 0x00, 0x2F, 0x01, 0x14, 0, 0, 0});
    ASSERT_TRUE(r.ok()) << int(cs);
    EXPECT_EQ(r->kind, K::kBlockDownload);
  }

  // ccs 7, reserved bit 4 of an initiate download, n without s, n with a segmented initiate,
  // reserved bits of initiate upload / upload segment / abort.
  for (std::uint8_t cs :
       {0xE0, 0xFF, 0x30, 0x33, 0x26, 0x24, 0x2C, 0x41, 0x50, 0x61, 0x68, 0x81, 0x90}) {
    EXPECT_EQ(parse({cs, 0x08, 0x10, 0, 0, 0, 0, 0}).error(), Error::kInvalidCommand) << int(cs);
  }
  CanFrame f = frame_of(0x605, {0x40, 0x08, 0x10, 0, 0, 0, 0, 0});
  f.dlc = 7;
  EXPECT_EQ(parse_sdo_client_frame(5, f).error(), Error::kWrongDlc);
  EXPECT_EQ(parse_sdo_client_frame(6, frame_of(0x605, {0x40})).error(), Error::kWrongId);
  EXPECT_EQ(parse_sdo_client_frame(5, frame_of(0x585, {0x40})).error(), Error::kWrongId);
}

TEST(ProtoSdoSegmented, ParsesServerFrames) {
  using K = SdoServerFrame::Kind;
  auto parse = [](Bytes8 b) { return parse_sdo_server_frame(5, frame_of(0x585, b)); };

  auto r = parse({0x41, 0x08, 0x10, 0x00, 0x14, 0x00, 0x00, 0x00});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kUploadInitiate);
  EXPECT_EQ(r->address, (SdoAddress{0x1008, 0}));
  EXPECT_TRUE(r->size_indicated);
  EXPECT_EQ(r->size, 20u);
  r = parse({0x40, 0x08, 0x10, 0x00, 0x14, 0x00, 0x00, 0x00});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kUploadInitiate);
  EXPECT_FALSE(r->size_indicated);
  EXPECT_EQ(r->size, 0u);

  r = parse({0x4F, 0x10, 0x60, 0x00, 0x2A, 0xFF, 0xFF, 0xFF});  // expedited, 1 byte
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kUploadExpedited);
  EXPECT_EQ(r->size, 1u);
  EXPECT_EQ(r->data, 0x2Au);
  r = parse({0x43, 0x10, 0x60, 0x00, 0x01, 0x02, 0x03, 0x04});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->size, 4u);
  EXPECT_EQ(r->data, 0x04030201u);
  r = parse({0x42, 0x10, 0x60, 0x00, 0x01, 0x02, 0x03, 0x04});  // size not indicated: 4
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kUploadExpedited);
  EXPECT_EQ(r->size, 4u);

  r = parse({0x00, 'I', 'n', 'c', 'l', 'i', 'n', 'o'});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kUploadSegment);
  EXPECT_FALSE(r->toggle);
  EXPECT_FALSE(r->last);
  EXPECT_EQ(std::vector<std::uint8_t>(r->segment_data().begin(), r->segment_data().end()),
            text_bytes("Inclino"));
  r = parse({0x1D, 'H', 0, 0, 0, 0, 0, 0});  // t=1, n=6, c=1
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->toggle);
  EXPECT_TRUE(r->last);
  EXPECT_EQ(r->segment_size, 1);
  EXPECT_EQ(r->segment[0], 'H');
  r = parse({0x03, 'A', 'N', 'o', 'p', 'e', 'n', 0});  // t=0, n=1, c=1
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->segment_size, 6);
  EXPECT_TRUE(r->last);

  r = parse({0x20, 0, 0, 0, 0, 0, 0, 0});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kDownloadSegmentAck);
  EXPECT_FALSE(r->toggle);
  r = parse({0x30, 0, 0, 0, 0, 0, 0, 0});
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->toggle);

  r = parse({0x60, 0x00, 0x2F, 0x01, 0, 0, 0, 0});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kDownloadInitiateAck);
  EXPECT_EQ(r->address, (SdoAddress{0x2F00, 1}));

  r = parse({0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, K::kAbort);
  EXPECT_EQ(r->data, 0x05030000u);

  // Reserved bits: download segment response, initiate upload (bit 4; n without e), initiate
  // download response, abort.
  for (std::uint8_t cs : {0x21, 0x28, 0x53, 0x44, 0x48, 0x61, 0x70, 0x81}) {
    EXPECT_EQ(parse({cs, 0, 0, 0, 0, 0, 0, 0}).error(), Error::kMalformed) << int(cs);
  }
  // Block responses (scs 5, 6) and scs 7: not for this client.
  for (std::uint8_t cs : {0xA4, 0xA2, 0xC4, 0xC6, 0xE0}) {
    EXPECT_EQ(parse({cs, 0, 0, 0, 0, 0, 0, 0}).error(), Error::kInvalidCommand) << int(cs);
  }
  EXPECT_EQ(parse_sdo_server_frame(5, frame_of(0x605, {0x60})).error(), Error::kWrongId);
  CanFrame f = frame_of(0x585, {0x60});
  f.dlc = 4;
  EXPECT_EQ(parse_sdo_server_frame(5, f).error(), Error::kWrongDlc);
}

}  // namespace
}  // namespace inclino::protocol
