// The Modbus RTU slave (libmodbus) of SPEC section 6 over the register table of
// protocol/modbus_map.hpp. Runs in its own thread. Every register mirrors an object dictionary
// entry: a read fills the requested registers of the one libmodbus mapping from the entries'
// values and lets modbus_reply answer; writes are checked as a whole against the entries'
// ranges (exception 02 for an unknown address, 03 for a bad value) and applied all or nothing
// through Device::write_entries.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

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

  void start();
  void stop();

 private:
  void loop();
  void handle(const std::uint8_t* request, int length);
  // Fills the mapping's registers of `kind` in [address, address + count) from their entries.
  protocol::Status fill(protocol::RegisterKind kind, std::uint16_t address, std::uint16_t count,
                        std::int64_t now_us);

  Device& device_;
  std::string serial_dev_;
  _modbus* ctx_ = nullptr;
  _modbus_mapping_t* map_ = nullptr;  // sized from the register table once
  std::atomic<bool> stop_{false};
  bool line_error_ = false;  // the line failed; reported once until a request arrives
  std::thread thread_;
};

// The baud rate of a baud_rate register code (0 9600 .. 4 115200), 0 for an unknown code.
std::uint32_t baud_of_code(std::uint16_t code);

}  // namespace inclino::device
