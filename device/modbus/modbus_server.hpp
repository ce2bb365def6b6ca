// The Modbus RTU slave (libmodbus) of SPEC section 6 over the register table of
// protocol/modbus_map.hpp. Runs in its own thread. Every register mirrors an object dictionary
// entry: a read fills the requested registers of the one libmodbus mapping from the entries'
// values and lets modbus_reply answer; writes are checked as a whole against the entries'
// ranges (exception 02 for an unknown address, 03 for a bad value) and applied all or nothing
// through Device::write_entries. The 8-word security registers go through
// Device::read_entry_bytes / write_entry_bytes.
//
// Exceptions follow the Modbus Application Protocol v1.1b3: an unsupported function code,
// FC07 (Read Exception Status, §6.7) among them, answers 01 whatever its length; the quantity
// (03/04: 1..125, 16: 1..123 with byte count 2 x quantity) answers 03 before any address (02).
// A write of more than 123 registers is longer than the 256-byte RTU frame libmodbus accepts;
// the server reads the rest of such a frame itself, checks its CRC and answers 03.
//
// Broadcasts (slave 0): writes are applied, nothing is ever sent back, not even an exception
// (Modbus over Serial Line v1.02 §2.1: no response is returned to broadcast requests; libmodbus
// 3.1.6's modbus_reply suppresses its answer to slave 0 on RTU, but modbus_reply_exception does
// not, so every exception goes through a guard here). Reads by broadcast are ignored (a
// broadcast is a write, §2.1), so a broadcast read cannot draw a seed.
//
// Read Device Identification (FC 43 / MEI 14, §6.21, protocol/modbus_device_id.hpp): libmodbus
// 3.1.6 does not know the length of an FC 43 request (it takes its first 4 bytes as a whole
// frame, then fails the CRC or drops it as another slave's). The server reads the other 3
// bytes itself, checks slave and CRC, and answers with modbus_send_raw_request (libmodbus adds
// the CRC) or an exception.
//
// 32-bit registers go in the word order of 0x2600:4 (holding 15), read per request.
//
// Command 3 (holding 12) applies the line settings 0x2600:1..3: the reply goes out and is
// drained (tcdrain) on the old settings, then the line is closed and opened with the new ones;
// if that open fails, the dead-line back-off below takes over with the new settings.
//
// A dead line (read/select fails with EIO, ENXIO, ENODEV, EBADF, or ECONNRESET, libmodbus's
// name for the end of file of a hung-up tty; the device file gone) is closed and reopened with
// back-off, 100 ms doubling to 5 s (modbus_reopen_delay_ms); the loss, every 60 s while down, and
// the recovery are logged; the thread sleeps between attempts and never spins.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "device/device.hpp"
#include "protocol/modbus_map.hpp"

struct _modbus;
struct _modbus_mapping_t;

namespace inclino::device {

class ModbusServer {
 public:
  // Opens `serial_dev` with the device's configured baud, parity and slave address; throws
  // std::runtime_error naming the device when it cannot.
  ModbusServer(Device& device, const std::string& serial_dev);
  ~ModbusServer();
  ModbusServer(const ModbusServer&) = delete;
  ModbusServer& operator=(const ModbusServer&) = delete;

  // Starts the server thread.
  void start();
  // Stops the server thread (returns within about 100 ms, also while the line is down).
  void stop();

 private:
  void loop();
  // One request of `length` bytes (CRC included).
  void handle(const std::uint8_t* request, int length);
  // A request longer than libmodbus's 256-byte frame: its first bytes are in `request`; reads
  // the rest, checks slave and CRC, then handles it (FC16 over 123 registers answers 03).
  void handle_oversize(std::vector<std::uint8_t>& request);
  // An FC 43 request whose first 4 bytes libmodbus has read into `request`.
  void handle_mei(std::vector<std::uint8_t>& request);
  // Reads bytes [have, total) of a frame within the byte timeout; the bytes read in all (the
  // line lost: 0).
  std::size_t read_rest(std::vector<std::uint8_t>& request, std::size_t have, std::size_t total);
  // Closes the line and opens it with the device's present line settings (command 3).
  void apply_line_settings();
  // Fills the mapping's registers of `kind` in [address, address + count) from their entries.
  protocol::Status fill(protocol::RegisterKind kind, std::uint16_t address, std::uint16_t count,
                        std::int64_t now_us, protocol::WordOrder order);
  // The line failed with `error` (an errno): close it and start the reopen back-off.
  void line_lost(int error);
  // One reopen attempt; true when the line is open again.
  bool reopen();
  // Sleeps until now + delay_ms or until stop().
  void pause_ms(std::int64_t delay_ms);
  void log(const std::string& line) const;

  Device& device_;
  std::string serial_dev_;
  _modbus* ctx_ = nullptr;
  _modbus_mapping_t* map_ = nullptr;  // sized from the register table once
  std::atomic<bool> stop_{false};
  std::thread thread_;

  // The line's state (the server thread's only).
  bool line_open_ = false;
  unsigned reopen_failures_ = 0;  // failed attempts since the line died
  std::int64_t lost_at_us_ = 0;
  std::int64_t last_log_us_ = 0;
  int last_error_ = 0;
};

}  // namespace inclino::device
