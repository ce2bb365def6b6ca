// CiA 305 LSS frame codec; the table of services and byte layouts is at the top of lss.hpp.
// Sources: CiA 305 v3.0 as quoted in vendor manuals; CANopenNode 305/CO_LSSslave.c, CO_LSS.h;
// lely-core src/co/lss.c; node-canopen 6.2.1 source/protocol/lss.js.
#include "protocol/lss.hpp"

namespace inclino::protocol {

namespace {

// Table selector 0; 0 marks the reserved index 5 (index 9, automatic detection, is handled apart).
constexpr std::array<std::uint16_t, 9> kBitRateKbitS{1000, 800, 500, 250, 125, 0, 50, 20, 10};

CanFrame lss_frame(std::uint32_t id, std::uint8_t cs) {
  CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data[0] = cs;
  return f;
}

void put_u32(CanFrame& f, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) f.data[1 + i] = static_cast<std::uint8_t>(value >> (8 * i));
}

std::uint32_t get_u32(const CanFrame& f) {
  return static_cast<std::uint32_t>(f.data[1]) | (static_cast<std::uint32_t>(f.data[2]) << 8) |
         (static_cast<std::uint32_t>(f.data[3]) << 16) |
         (static_cast<std::uint32_t>(f.data[4]) << 24);
}

CanFrame number_frame(std::uint8_t cs, std::uint32_t number) {
  CanFrame f = lss_frame(kLssMasterId, cs);
  put_u32(f, number);
  return f;
}

Status check_frame(std::uint32_t id, const CanFrame& f) {
  if (f.extended || f.rtr || f.id != id) return Error::kWrongId;
  if (f.dlc != 8) return Error::kWrongDlc;
  return Ok{};
}

}  // namespace

Result<std::uint16_t> lss_bit_rate_kbit_s(std::uint8_t table_index) {
  if (table_index == kLssBitTimingAuto) return std::uint16_t{0};
  if (table_index >= kBitRateKbitS.size() || kBitRateKbitS[table_index] == 0)
    return Error::kOutOfRange;
  return kBitRateKbitS[table_index];
}

Result<std::uint8_t> lss_bit_timing_index(std::uint16_t kbit_s) {
  for (std::size_t i = 0; i < kBitRateKbitS.size(); ++i)
    if (kbit_s != 0 && kBitRateKbitS[i] == kbit_s) return static_cast<std::uint8_t>(i);
  return Error::kOutOfRange;
}

CanFrame encode_switch_state_global(LssMode mode) {
  CanFrame f = lss_frame(kLssMasterId, kLssSwitchStateGlobal);
  f.data[1] = mode;
  return f;
}

std::array<CanFrame, 4> encode_switch_state_selective(const LssNumbers& address) {
  return {number_frame(kLssSwitchSelectiveVendor, address[0]),
          number_frame(kLssSwitchSelectiveProduct, address[1]),
          number_frame(kLssSwitchSelectiveRevision, address[2]),
          number_frame(kLssSwitchSelectiveSerial, address[3])};
}

CanFrame encode_configure_node_id(std::uint8_t node_id) {
  CanFrame f = lss_frame(kLssMasterId, kLssConfigureNodeId);
  f.data[1] = node_id;
  return f;
}

CanFrame encode_configure_bit_timing(std::uint8_t table_selector, std::uint8_t table_index) {
  CanFrame f = lss_frame(kLssMasterId, kLssConfigureBitTiming);
  f.data[1] = table_selector;
  f.data[2] = table_index;
  return f;
}

CanFrame encode_activate_bit_timing(std::uint16_t switch_delay_ms) {
  CanFrame f = lss_frame(kLssMasterId, kLssActivateBitTiming);
  f.data[1] = static_cast<std::uint8_t>(switch_delay_ms & 0xFF);
  f.data[2] = static_cast<std::uint8_t>(switch_delay_ms >> 8);
  return f;
}

CanFrame encode_store_configuration() {
  return lss_frame(kLssMasterId, kLssStoreConfiguration);
}

CanFrame encode_lss_command(LssCommand command) {
  return lss_frame(kLssMasterId, command);
}

std::array<CanFrame, 6> encode_identify_remote_slave(
    std::uint32_t vendor_id, std::uint32_t product_code, std::uint32_t revision_low,
    std::uint32_t revision_high, std::uint32_t serial_low, std::uint32_t serial_high) {
  return {number_frame(kLssIdentifyVendor, vendor_id),
          number_frame(kLssIdentifyProduct, product_code),
          number_frame(kLssIdentifyRevisionLow, revision_low),
          number_frame(kLssIdentifyRevisionHigh, revision_high),
          number_frame(kLssIdentifySerialLow, serial_low),
          number_frame(kLssIdentifySerialHigh, serial_high)};
}

CanFrame encode_fastscan(std::uint32_t id_number, std::uint8_t bit_checked, std::uint8_t lss_sub,
                         std::uint8_t lss_next) {
  CanFrame f = number_frame(kLssFastscan, id_number);
  f.data[5] = bit_checked;
  f.data[6] = lss_sub;
  f.data[7] = lss_next;
  return f;
}

Result<LssResponse> parse_lss_response(const CanFrame& frame) {
  if (auto s = check_frame(kLssSlaveId, frame); !s) return s.error();
  LssResponse r;
  r.command = frame.data[0];
  switch (r.command) {
    case kLssSwitchSelectiveResponse:
    case kLssIdentifySlave:
    case kLssIdentifyNonConfiguredSlave:
      break;
    case kLssConfigureNodeId:
    case kLssConfigureBitTiming:
    case kLssStoreConfiguration:
      r.error = frame.data[1];
      r.spec_error = frame.data[2];
      break;
    case kLssInquireVendor:
    case kLssInquireProduct:
    case kLssInquireRevision:
    case kLssInquireSerial:
      r.number = get_u32(frame);
      break;
    case kLssInquireNodeId:
      r.node_id = frame.data[1];
      break;
    default:
      return Error::kInvalidCommand;
  }
  return r;
}

Result<LssRequest> parse_lss_request(const CanFrame& frame) {
  if (auto s = check_frame(kLssMasterId, frame); !s) return s.error();
  LssRequest r;
  r.command = frame.data[0];
  switch (r.command) {
    case kLssSwitchStateGlobal:
      r.mode = frame.data[1];
      if (r.mode > kLssModeConfiguration) return Error::kMalformed;
      break;
    case kLssConfigureNodeId:
      r.node_id = frame.data[1];
      break;
    case kLssConfigureBitTiming:
      r.table_selector = frame.data[1];
      r.table_index = frame.data[2];
      break;
    case kLssActivateBitTiming:
      r.switch_delay_ms = static_cast<std::uint16_t>(frame.data[1] | (frame.data[2] << 8));
      break;
    case kLssSwitchSelectiveVendor:
    case kLssSwitchSelectiveProduct:
    case kLssSwitchSelectiveRevision:
    case kLssSwitchSelectiveSerial:
    case kLssIdentifyVendor:
    case kLssIdentifyProduct:
    case kLssIdentifyRevisionLow:
    case kLssIdentifyRevisionHigh:
    case kLssIdentifySerialLow:
    case kLssIdentifySerialHigh:
      r.number = get_u32(frame);
      break;
    case kLssFastscan:
      r.number = get_u32(frame);
      r.bit_checked = frame.data[5];
      r.lss_sub = frame.data[6];
      r.lss_next = frame.data[7];
      if ((r.bit_checked > 31 && r.bit_checked != kLssFastscanConfirm) || r.lss_sub > 3 ||
          r.lss_next > 3)
        return Error::kMalformed;
      break;
    case kLssStoreConfiguration:
    case kLssIdentifyNonConfigured:
    case kLssInquireVendor:
    case kLssInquireProduct:
    case kLssInquireRevision:
    case kLssInquireSerial:
    case kLssInquireNodeId:
      break;
    default:
      return Error::kInvalidCommand;
  }
  return r;
}

CanFrame encode_lss_reply(LssCommand command) {
  return lss_frame(kLssSlaveId, command);
}

CanFrame encode_lss_result(LssCommand command, std::uint8_t error, std::uint8_t spec_error) {
  CanFrame f = lss_frame(kLssSlaveId, command);
  f.data[1] = error;
  f.data[2] = spec_error;
  return f;
}

CanFrame encode_inquire_identity_reply(LssCommand command, std::uint32_t number) {
  CanFrame f = lss_frame(kLssSlaveId, command);
  put_u32(f, number);
  return f;
}

CanFrame encode_inquire_node_id_reply(std::uint8_t node_id) {
  CanFrame f = lss_frame(kLssSlaveId, kLssInquireNodeId);
  f.data[1] = node_id;
  return f;
}

}  // namespace inclino::protocol
