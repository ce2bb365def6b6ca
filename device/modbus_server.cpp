#include "device/modbus_server.hpp"

#include <modbus/modbus.h>
#include <sys/select.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "device/pacer.hpp"
#include "protocol/frames.hpp"
#include "protocol/modbus_map.hpp"

namespace inclino::device {

namespace P = protocol;

std::uint32_t baud_of_code(std::uint16_t code) {
  static constexpr std::uint32_t kBauds[] = {9600, 19200, 38400, 57600, 115200};
  return code < 5 ? kBauds[code] : 0;
}

namespace {

// Words spanned by the table's registers of `kind` (addresses 0 .. last + its width).
int register_span(P::RegisterKind kind) {
  int end = 0;
  for (const auto& r : P::modbus_registers())
    if (r.kind == kind) end = std::max(end, r.address + P::word_count(r.type));
  return end;
}
const int kInputWords = register_span(P::RegisterKind::kInput);
const int kHoldingWords = register_span(P::RegisterKind::kHolding);

}  // namespace

ModbusServer::ModbusServer(Device& device, const std::string& serial_dev)
    : device_(device), serial_dev_(serial_dev) {
  const DeviceConfig cfg = device.config();
  const char parity = static_cast<char>(cfg.modbus_parity);
  // 8N2 without parity (Modbus over serial line, 2.5.1: 11 bits a character), else 8x1.
  ctx_ = modbus_new_rtu(serial_dev.c_str(), static_cast<int>(cfg.modbus_baud), parity, 8,
                        parity == 'N' ? 2 : 1);
  if (ctx_ == nullptr)
    throw std::runtime_error("Modbus RTU on " + serial_dev + ": " + modbus_strerror(errno));
  modbus_set_slave(ctx_, cfg.modbus_slave);
  map_ = modbus_mapping_new_start_address(0, 0, 0, 0, 0, kHoldingWords, 0, kInputWords);
  if (map_ == nullptr) {
    modbus_free(ctx_);
    throw std::runtime_error("Modbus RTU: cannot allocate the register mapping");
  }
  if (modbus_connect(ctx_) != 0) {
    const std::string why = modbus_strerror(errno);
    modbus_free(ctx_);
    ctx_ = nullptr;
    modbus_mapping_free(map_);
    map_ = nullptr;
    throw std::runtime_error("Modbus RTU: cannot open " + serial_dev + ": " + why);
  }
}

ModbusServer::~ModbusServer() {
  stop();
  if (ctx_ != nullptr) {
    modbus_close(ctx_);
    modbus_free(ctx_);
  }
  if (map_ != nullptr) modbus_mapping_free(map_);
}

void ModbusServer::start() {
  thread_ = std::thread([this] { loop(); });
}

void ModbusServer::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ModbusServer::loop() {
  std::vector<std::uint8_t> request(MODBUS_RTU_MAX_ADU_LENGTH);
  const int fd = modbus_get_socket(ctx_);
  while (!stop_) {
    // Wait for the first byte with a timeout, so that stop() is noticed.
    fd_set set;
    FD_ZERO(&set);
    FD_SET(fd, &set);
    timeval tv{0, 100000};
    const int ready = select(fd + 1, &set, nullptr, nullptr, &tv);
    if (ready <= 0) continue;
    const int length = modbus_receive(ctx_, request.data());
    if (length > 0) {
      line_error_ = false;
      handle(request.data(), length);
    } else if (length < 0 && errno != ETIMEDOUT && errno != EMBBADCRC && errno != EMBBADDATA &&
               errno != EMBXILFUN && errno != EMBXILADD && errno != EMBXILVAL) {
      // A broken line (adapter unplugged): say so once, back off instead of spinning.
      if (!line_error_) {
        line_error_ = true;
        std::fprintf(stderr, "inclino-device: Modbus RTU on %s: %s\n", serial_dev_.c_str(),
                     modbus_strerror(errno));
      }
      modbus_flush(ctx_);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
}

P::Status ModbusServer::fill(P::RegisterKind kind, std::uint16_t address, std::uint16_t count,
                             std::int64_t now_us) {
  std::uint16_t* words =
      kind == P::RegisterKind::kInput ? map_->tab_input_registers : map_->tab_registers;
  for (const auto& r : P::modbus_registers()) {
    if (r.kind != kind) continue;
    if (r.address + P::word_count(r.type) <= address || r.address >= address + count) continue;
    std::uint32_t value = 0;  // the command register reads 0
    if (r.od_index != 0) {
      const auto entry = P::find_entry(r.od_index, r.od_sub);
      if (!entry) return P::Error::kGeneral;
      const auto v = device_.read_entry(**entry, now_us, Channel::kModbus);
      if (!v) return v.error();
      value = *v;
    }
    if (P::word_count(r.type) == 2) {
      const auto w = P::u32_to_words(value);  // uint32 and float32 bits alike, high word first
      words[r.address] = w[0];
      words[r.address + 1u] = w[1];
    } else {
      words[r.address] = static_cast<std::uint16_t>(value);  // int16 keeps its two's complement
    }
  }
  return P::Ok{};
}

void ModbusServer::handle(const std::uint8_t* req, int length) {
  const int hl = modbus_get_header_length(ctx_);
  if (length < hl + 1) return;
  const std::uint8_t function = req[hl];
  const auto u16 = [&](int at) {
    return static_cast<std::uint16_t>((req[hl + at] << 8) | req[hl + at + 1]);
  };
  const std::int64_t now = monotonic_now_us();
  device_.modbus_request(now);
  auto exception = [&](P::Error e) {
    device_.counters().modbus_exceptions++;
    modbus_reply_exception(ctx_, req, static_cast<unsigned>(P::modbus_exception(e)));
  };
  if (length < hl + 5) return exception(P::Error::kLengthMismatch);
  const std::uint16_t address = u16(1);
  const std::uint16_t count = u16(3);

  switch (function) {
    case MODBUS_FC_READ_INPUT_REGISTERS:
    case MODBUS_FC_READ_HOLDING_REGISTERS: {
      const auto kind = function == MODBUS_FC_READ_INPUT_REGISTERS ? P::RegisterKind::kInput
                                                                   : P::RegisterKind::kHolding;
      if (auto s = P::check_register_read(kind, address, count); !s) return exception(s.error());
      if (auto s = fill(kind, address, count, now); !s) return exception(s.error());
      modbus_reply(ctx_, req, length, map_);
      return;
    }
    case MODBUS_FC_WRITE_SINGLE_REGISTER:
    case MODBUS_FC_WRITE_MULTIPLE_REGISTERS: {
      std::vector<std::uint16_t> values;
      if (function == MODBUS_FC_WRITE_SINGLE_REGISTER) {
        values.push_back(count);  // for 06 the second field is the value
      } else {
        const int bytes = req[hl + 5];
        if (count == 0 || count > 123 || bytes != 2 * count || length < hl + 6 + bytes)
          return exception(P::Error::kLengthMismatch);
        for (int i = 0; i < count; ++i)
          values.push_back(
              static_cast<std::uint16_t>((req[hl + 6 + 2 * i] << 8) | req[hl + 7 + 2 * i]));
      }
      if (auto s = P::check_holding_write(address, values, device_.unlocked(now, Channel::kModbus));
          !s)
        return exception(s.error());
      // Every value passed: translate to object writes and apply them all or nothing.
      std::vector<std::pair<const P::OdEntry*, std::uint32_t>> writes;
      for (std::size_t i = 0; i < values.size();) {
        const auto found =
            P::find_register(P::RegisterKind::kHolding, static_cast<std::uint16_t>(address + i));
        if (!found) return exception(found.error());
        const P::ModbusRegister& r = **found;
        std::uint32_t data =
            P::word_count(r.type) == 2 ? P::words_to_u32(values[i], values[i + 1]) : values[i];
        i += P::word_count(r.type);
        std::uint16_t index = r.od_index;
        std::uint8_t sub = r.od_sub;
        if (index == 0) {
          // The command register: as 0x1010:1 "save" or 0x1011:1 "load".
          const bool store = data == P::kModbusCommandStore;
          index = store ? 0x1010 : 0x1011;
          sub = 1;
          data = store ? P::kStoreSignature : P::kRestoreSignature;
        }
        const auto e = P::find_entry(index, sub);
        if (!e) return exception(P::Error::kGeneral);
        writes.emplace_back(*e, data);
      }
      if (auto s = device_.write_entries(writes, now, Channel::kModbus); !s)
        return exception(s.error());
      modbus_reply(ctx_, req, length, map_);
      return;
    }
    default:
      return exception(P::Error::kInvalidCommand);
  }
}

}  // namespace inclino::device
