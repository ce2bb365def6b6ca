// The transmit trace (--trace-tx, device/canopen/tx_trace.hpp): its lines in candump -L format, written
// out when the buffer fills or at flush, and, inside the device, stamped with the time the
// carried sample was read (TPDOs, also when a SYNC sends them) or the send time (SDO replies).
//
// Expected lines are written by hand from candump's log format (can-utils lib.c sprint_canframe,
// candump.c -L): "(%010lu.%06lu) IFACE " then the identifier as 3 (11-bit) or 8 (29-bit)
// upper-case hex digits, '#', and the payload as upper-case hex byte pairs, or 'R' for a remote
// frame.
#include "device/canopen/tx_trace.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "bus/memory_bus.hpp"
#include "device/device.hpp"
#include "protocol/candump.hpp"

namespace inclino::device {
namespace {

namespace P = protocol;

std::filesystem::path temp_path(const std::string& name) {
  const auto dir = std::filesystem::path(INCLINO_BINARY_DIR) / "tmp";
  std::filesystem::create_directories(dir);
  return dir / ("tx_trace_" + name);
}

std::string file_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> file_lines(const std::filesystem::path& path) {
  std::vector<std::string> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

TEST(TxTrace, WritesCandumpLogLines) {
  const auto path = temp_path("lines.log");
  {
    TxTrace trace(path.string(), "vcan0");
    trace.record(P::make_frame(0x181, {0xA0, 0x0F, 0x00, 0x00, 0x00, 0x00, 0x00, 0x47}),
                 1'797'465'600'000'250);
    P::CanFrame ext = P::make_frame(0x18FEF100, {0xDE, 0xAD});
    ext.extended = true;
    trace.record(ext, 1'797'465'600'123'456);
    P::CanFrame rtr = P::make_frame(0x701, {});
    rtr.rtr = true;
    trace.record(rtr, 1'797'465'601'000'000);
    trace.record(P::make_frame(0x080, {}), 1'797'465'601'999'999);
    EXPECT_EQ(trace.lines(), 4u);
  }
  EXPECT_EQ(file_text(path),
            "(1797465600.000250) vcan0 181#A00F000000000047\n"
            "(1797465600.123456) vcan0 18FEF100#DEAD\n"
            "(1797465601.000000) vcan0 701#R\n"
            "(1797465601.999999) vcan0 080#\n");
}

TEST(TxTrace, BuffersUntilTheBufferFillsOrAFlush) {
  const auto path = temp_path("buffer.log");
  // Each line "(1797465600.000001) can0 181#00\n" is 32 bytes; the buffer holds 100.
  TxTrace trace(path.string(), "can0", 100);
  const auto frame = P::make_frame(0x181, {0x00});
  trace.record(frame, 1'797'465'600'000'001);
  EXPECT_EQ(file_text(path), "");  // buffered
  ASSERT_TRUE(trace.flush());
  EXPECT_EQ(file_text(path), "(1797465600.000001) can0 181#00\n");
  for (int i = 0; i < 3; ++i) trace.record(frame, 1'797'465'600'000'001);
  EXPECT_EQ(file_text(path).size(), 32u);  // 96 bytes buffered, below 100
  trace.record(frame, 1'797'465'600'000'001);
  EXPECT_EQ(file_text(path).size(), 5u * 32u);  // the fourth filled it: written out
}

TEST(TxTrace, RefusesAFileItCannotCreate) {
  EXPECT_THROW(TxTrace("/nonexistent-dir/trace.log", "vcan0"), std::runtime_error);
}

// A level unit that notes the CLOCK_REALTIME time of each read.
class ClockedSource final : public SensorSource {
 public:
  ReadStatus read(RawSample& sample) override {
    read_time_us = realtime_now_us();
    sample.ax = 0;
    sample.ay = 0;
    sample.az = 1000;
    sample.temperature_c = 25.0;
    return ReadStatus::kOk;
  }
  double sensitivity_g_per_lsb() const override { return 0.001; }
  double odr_hz() const override { return 100.0; }
  const std::string& error() const override { return error_; }
  std::string describe() const override { return "clocked"; }
  std::int64_t read_time_us = 0;

 private:
  std::string error_;
};

// The trace's lines parsed back (protocol/candump.hpp).
std::vector<P::CandumpLine> parsed(const std::filesystem::path& path) {
  std::vector<P::CandumpLine> out;
  for (const auto& l : file_lines(path)) {
    auto p = P::parse_candump(l);
    EXPECT_TRUE(p.has_value()) << l;
    if (p) out.push_back(*p);
  }
  return out;
}

TEST(TxTraceInDevice, PdosCarryTheirSampleReadTimeAndAnSdoReplyItsSendTime) {
  const auto path = temp_path("device.log");
  const auto store = temp_path("device.store");
  for (const char* suffix : {"", ".prev", ".tmp", ".prev.tmp"})
    std::filesystem::remove(store.string() + suffix);
  bus::MemoryBus bus;
  auto dev_end = bus.open();
  auto tester = bus.open();
  TxTrace trace(path.string(), "vcan0");
  DeviceSetup setup;
  setup.store_path = store.string();
  auto source = std::make_unique<ClockedSource>();
  ClockedSource* src = source.get();
  setup.source = std::move(source);
  setup.tx_trace = &trace;
  Device dev(std::move(setup), dev_end.get());

  // The clock is spun past the last read before each received frame, so that a sample's time
  // and a send time cannot fall into the same microsecond.
  const auto after = [](std::int64_t t_us) {
    std::int64_t now = realtime_now_us();
    while (now <= t_us + 1000) now = realtime_now_us();
    return now;
  };
  const std::int64_t before_boot = realtime_now_us();
  dev.step(0);  // boot-up 0x701, the first Tilt 0x181 and Accel 0x281
  const std::int64_t first_read = src->read_time_us;
  // Tilt synchronous cyclic on every SYNC (0x1800:2 = 1): SDO download 2F 00 18 02 01.
  const std::int64_t before_sdo = after(first_read);
  dev.on_frame(P::make_frame(0x601, {0x2F, 0x00, 0x18, 0x02, 0x01, 0, 0, 0}), 1'000);
  dev.step(10'000);  // a sample; Tilt now waits for a SYNC
  const std::int64_t second_read = src->read_time_us;
  const std::int64_t before_sync = after(second_read);
  dev.on_frame(P::make_frame(0x080, {}), 11'000);  // SYNC: Tilt with the second sample
  ASSERT_TRUE(trace.flush());

  const auto lines = parsed(path);
  ASSERT_EQ(lines.size(), 5u);
  std::vector<std::uint32_t> ids;
  for (const auto& l : lines) ids.push_back(l.frame.id);
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{0x701, 0x181, 0x281, 0x581, 0x181}));
  // Boot-up: its send time, after the sample was read.
  EXPECT_GE(lines[0].time_us, first_read);
  // The first Tilt and Accel: the first sample, stamped when its read began.
  for (int i : {1, 2}) {
    EXPECT_GE(lines[i].time_us, before_boot) << i;
    EXPECT_LE(lines[i].time_us, first_read) << i;
  }
  // The SDO reply (60 00 18 02): its send time, not the last sample's.
  EXPECT_EQ(lines[3].frame, P::make_frame(0x581, {0x60, 0x00, 0x18, 0x02, 0, 0, 0, 0}));
  EXPECT_GE(lines[3].time_us, before_sdo);
  // The Tilt the SYNC sent: the second sample's read time, before the SYNC arrived.
  EXPECT_GE(lines[4].time_us, lines[3].time_us);
  EXPECT_LE(lines[4].time_us, second_read);
  EXPECT_LT(lines[4].time_us, before_sync);
  // And the trace has what the bus carried, frame for frame.
  std::vector<P::CanFrame> wire;
  bus::RxFrame rx;
  while (tester->receive(rx, 0) == bus::BusStatus::kOk) wire.push_back(rx.frame);
  ASSERT_EQ(wire.size(), lines.size());
  for (std::size_t i = 0; i < wire.size(); ++i) EXPECT_EQ(wire[i], lines[i].frame) << i;
}

}  // namespace
}  // namespace inclino::device
