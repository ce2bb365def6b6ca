// The DBC writer; the message list and the SYNC DLC decision are at the top of dbc_writer.hpp.
//
//   SG_ Name : start|size@1+ (factor,0) [min|max] "unit" Receiver      plain signal
//   SG_ Command M : 0|8@1+ ...                                           multiplexer switch
//   SG_ Mode m4 : 8|8@1+ ...                                             present when Command = 4
//   SG_MUL_VAL_ id Signal Switch lo-hi, ...;                            extended multiplexing
//
// The LSS messages use simple multiplexing (one switch, byte 0); the SDO messages extended
// multiplexing (command specifier, then the object). Frame layouts: CiA 301 v4.2 (NMT, SYNC,
// SDO, EMCY, heartbeat; protocol/nmt.hpp, sdo.hpp, frames.hpp) and CiA 305 v3.0 (LSS,
// protocol/lss.hpp). Sources: the DBC syntax as the canmatrix 0.9.5 (Debian python3-canmatrix)
// and cantools parsers read it; canmatrix canmatrix.py (Frame.unpack: any length other than the
// DLC raises DecodingFrameLength) and cantools src/cantools/database/can/message.py
// (decode(allow_truncated=...)), read for the SYNC DLC decision.
#include "protocol/dbc_writer.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cstdio>
#include <vector>

#include "protocol/dbc_text.hpp"
#include "protocol/frames.hpp"
#include "protocol/lss.hpp"
#include "protocol/nmt.hpp"
#include "protocol/object_dictionary.hpp"
#include "protocol/sdo.hpp"

namespace inclino::protocol {

namespace {

constexpr int kSamplePeriodMs = 10;  // 100 Hz: Raw frames follow every sample

constexpr std::array kTiltSignals = std::to_array<DbcSignal>({
    {"Pitch", 0, 16, true, 100, -18000, 18000, "deg", "Pitch, positive when Xb rises"},
    {"Roll", 16, 16, true, 100, -18000, 18000, "deg", "Roll, positive when Yb goes down"},
    {"Status", 32, 8, false, 1, 0, 255, "",
     "Status bits: 0 user calibration, 1 tilt alarm, 2 sensor fault, 3 motion, "
     "4 calibration session, 5 parameter store fault, 6 inverted, 7 older store generation"},
    {"Counter", 40, 4, false, 1, 0, 14, "", "Alive counter 0..14, wraps to 0"},
    {"CRC", 56, 8, false, 1, 0, 255, "",
     "CRC-8/SAE-J1850 over the CAN ID (low byte first) and bytes 0..6"},
});
constexpr std::array kAccelSignals = std::to_array<DbcSignal>({
    {"Ax", 0, 16, true, 10000, -32767, 32767, "g", "Calibrated Ax1"},
    {"Ay", 16, 16, true, 10000, -32767, 32767, "g", "Calibrated Ay1"},
    {"Az", 32, 16, true, 10000, -32767, 32767, "g", "Calibrated Az1"},
    {"Temperature", 48, 16, true, 100, -32768, 32767, "degC",
     "Sensor temperature; -327.68 (raw 0x8000) = not available"},
});
constexpr std::array kRawSignals = std::to_array<DbcSignal>({
    {"RawX", 0, 16, true, 1, -32768, 32767, "LSB", "Raw Ax"},
    {"RawY", 16, 16, true, 1, -32768, 32767, "LSB", "Raw Ay"},
    {"RawZ", 32, 16, true, 1, -32768, 32767, "LSB", "Raw Az"},
    {"SampleCounter", 48, 8, false, 1, 0, 255, "",
     "Counter 0..255, wraps: the low byte of the frame's sequence number in the session"},
    {"CRC", 56, 8, false, 1, 0, 255, "",
     "CRC-8/SAE-J1850 over the CAN ID (low byte first) and bytes 0..6"},
});
constexpr std::array kAlarmSignals = std::to_array<DbcSignal>({
    {"AlarmPitch", 0, 16, true, 100, -18000, 18000, "deg", "Pitch when the alarm bits changed"},
    {"AlarmRoll", 16, 16, true, 100, -18000, 18000, "deg", "Roll when the alarm bits changed"},
    {"AlarmBits", 32, 8, false, 1, 0, 3, "", "Alarm bits: 0 pitch, 1 roll"},
    {"Counter", 40, 4, false, 1, 0, 14, "", "Alive counter 0..14, wraps to 0"},
    {"CRC", 56, 8, false, 1, 0, 255, "",
     "CRC-8/SAE-J1850 over the CAN ID (low byte first) and bytes 0..6"},
});
constexpr std::array kHeartbeatSignals = std::to_array<DbcSignal>({
    {"NmtState", 0, 8, false, 1, 0, 127, "", "NMT state"},
});
constexpr std::array kEmcySignals = std::to_array<DbcSignal>({
    {"ErrorCode", 0, 16, false, 1, 0, 65535, "", "CiA 301 emergency error code; 0 = reset"},
    {"ErrorRegister", 16, 8, false, 1, 0, 255, "", "Error register (0x1001)"},
    {"ManufacturerData", 24, 40, false, 1, 0, 1099511627775, "", "Manufacturer-specific bytes"},
});

// Network-wide messages. NMT and SYNC: CiA 301 §7.2.8.3.1, §7.2.5.3.1 (table in nmt.hpp). LSS:
// CiA 305 (table in lss.hpp); every field is little-endian from byte 1, bytes not listed are
// reserved (0). Names per service, so that a tool shows what the number is.
constexpr std::array kNmtSignals = std::to_array<DbcSignal>({
    {"Command", 0, 8, false, 1, static_cast<std::uint8_t>(NmtCommand::kStart),
     static_cast<std::uint8_t>(NmtCommand::kResetCommunication), "", "NMT command specifier",
     kDbcPlain},
    {"NodeId", 8, 8, false, 1, 0, kMaxNode, "", "Addressed node-ID; 0 = all nodes", kDbcPlain},
});
constexpr std::array kSyncSignals = std::to_array<DbcSignal>({
    {"SyncCounter", 0, 8, false, 1, 1, kSyncCounterMax, "",
     "SYNC counter 1..0x1019, wraps to 1; absent (DLC 0) when the producer has no counter",
     kDbcPlain},
});
constexpr int kNumberBits = 32;
constexpr std::array kLssRequestSignals = std::to_array<DbcSignal>({
    {"Command", 0, 8, false, 1, 0, 255, "", "LSS command specifier", kDbcMultiplexer},
    {"Mode", 8, 8, false, 1, kLssModeWaiting, kLssModeConfiguration, "",
     "Switch state global: 0 waiting, 1 configuration", kLssSwitchStateGlobal},
    {"NodeId", 8, 8, false, 1, 1, kLssUnconfiguredNodeId, "",
     "Configure node-ID: 1..127, or 255 to leave the node unconfigured", kLssConfigureNodeId},
    {"TableSelector", 8, 8, false, 1, 0, 255, "",
     "Configure bit timing: bit timing table, 0 = CiA standard table", kLssConfigureBitTiming},
    {"TableIndex", 16, 8, false, 1, 0, 255, "",
     "Configure bit timing: entry of the table (table 0: 0 1000 kbit/s .. 8 10 kbit/s, 9 auto)",
     kLssConfigureBitTiming},
    {"SwitchDelay", 8, 16, false, 1, 0, 65535, "ms",
     "Activate bit timing: delay before and after the switch", kLssActivateBitTiming},
    {"SelectiveVendorId", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Switch state selective: vendor-ID (0x1018:1)", kLssSwitchSelectiveVendor},
    {"SelectiveProductCode", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Switch state selective: product-code (0x1018:2)", kLssSwitchSelectiveProduct},
    {"SelectiveRevisionNumber", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Switch state selective: revision-number (0x1018:3)", kLssSwitchSelectiveRevision},
    {"SelectiveSerialNumber", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Switch state selective: serial-number (0x1018:4); the slave answers 0x44",
     kLssSwitchSelectiveSerial},
    {"IdentifyVendorId", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Identify remote slave: vendor-ID", kLssIdentifyVendor},
    {"IdentifyProductCode", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Identify remote slave: product-code", kLssIdentifyProduct},
    {"IdentifyRevisionLow", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Identify remote slave: revision-number, lower bound (inclusive)", kLssIdentifyRevisionLow},
    {"IdentifyRevisionHigh", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Identify remote slave: revision-number, upper bound (inclusive)", kLssIdentifyRevisionHigh},
    {"IdentifySerialLow", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Identify remote slave: serial-number, lower bound (inclusive)", kLssIdentifySerialLow},
    {"IdentifySerialHigh", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Identify remote slave: serial-number, upper bound (inclusive); matching slaves answer 0x4F",
     kLssIdentifySerialHigh},
    {"IdNumber", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Fastscan: the LSS number guessed so far", kLssFastscan},
    {"BitChecked", 40, 8, false, 1, 0, kLssFastscanConfirm, "",
     "Fastscan: bits BitChecked..31 of IdNumber are compared; 128 resets the scan and every "
     "unconfigured slave answers 0x4F",
     kLssFastscan},
    {"LssSub", 48, 8, false, 1, 0, 3, "", "Fastscan: LSS number compared now", kLssFastscan},
    {"LssNext", 56, 8, false, 1, 0, 3, "", "Fastscan: LSS number to compare next", kLssFastscan},
});
constexpr std::array kLssResponseSignals = std::to_array<DbcSignal>({
    {"Command", 0, 8, false, 1, 0, 255, "", "LSS command specifier", kDbcMultiplexer},
    {"NodeIdError", 8, 8, false, 1, 0, 255, "", "Configure node-ID: error code",
     kLssConfigureNodeId},
    {"NodeIdSpecError", 16, 8, false, 1, 0, 255, "",
     "Configure node-ID: implementation-specific error (when NodeIdError is 255)",
     kLssConfigureNodeId},
    {"BitTimingError", 8, 8, false, 1, 0, 255, "", "Configure bit timing: error code",
     kLssConfigureBitTiming},
    {"BitTimingSpecError", 16, 8, false, 1, 0, 255, "",
     "Configure bit timing: implementation-specific error (when BitTimingError is 255)",
     kLssConfigureBitTiming},
    {"StoreError", 8, 8, false, 1, 0, 255, "", "Store configuration: error code",
     kLssStoreConfiguration},
    {"StoreSpecError", 16, 8, false, 1, 0, 255, "",
     "Store configuration: implementation-specific error (when StoreError is 255)",
     kLssStoreConfiguration},
    {"VendorId", 8, kNumberBits, false, 1, 0, 4294967295, "", "Inquire identity: vendor-ID",
     kLssInquireVendor},
    {"ProductCode", 8, kNumberBits, false, 1, 0, 4294967295, "", "Inquire identity: product-code",
     kLssInquireProduct},
    {"RevisionNumber", 8, kNumberBits, false, 1, 0, 4294967295, "",
     "Inquire identity: revision-number", kLssInquireRevision},
    {"SerialNumber", 8, kNumberBits, false, 1, 0, 4294967295, "", "Inquire identity: serial-number",
     kLssInquireSerial},
    {"NodeId", 8, 8, false, 1, 1, kLssUnconfiguredNodeId, "",
     "Inquire node-ID: the active node-ID, 255 when unconfigured", kLssInquireNodeId},
});

// Cycle times from the OD defaults where the OD has them.
int od_default(std::uint16_t index, std::uint8_t sub) {
  auto e = find_entry(index, sub);
  return e ? static_cast<int>((*e)->default_value) : 0;
}

std::vector<DbcMessage> build_messages() {
  return {
      {"Tilt", kTiltBase, 8, true, od_default(0x1800, 5),
       "TPDO1: pitch and roll with E2E protection; period 0x1800:5", kTiltSignals},
      {"Accel", kAccelBase, 8, true, od_default(0x1801, 5),
       "TPDO2: calibrated acceleration and temperature; period 0x1801:5", kAccelSignals},
      {"Raw", kRawBase, 8, true, kSamplePeriodMs,
       "TPDO3: raw samples, only while a calibration session streams (0x2200:1)", kRawSignals},
      {"Alarm", kAlarmBase, 8, true, 0,
       "TPDO4: tilt alarm bits and the angles at the change; sent on every change, E2E protected",
       kAlarmSignals},
      {"Heartbeat", kHeartbeatBase, 1, true, od_default(0x1017, 0), "NMT heartbeat; period 0x1017",
       kHeartbeatSignals},
      {"Emcy", kEmcyBase, 8, true, 0, "CiA 301 emergency on sensor/store faults and their clearing",
       kEmcySignals},
  };
}

std::vector<DbcMessage> build_network_messages() {
  return {
      {"Nmt", kNmtCobId, 2, false, 0,
       "NMT node control (CiA 301), sent by the NMT master: command and node-ID (0 = all)",
       kNmtSignals, true},
      {"Sync", kSyncCobId, 1, false, 0,
       "SYNC (CiA 301, COB-ID 0x1005), sent by the SYNC producer. DLC 0 without a counter "
       "(0x1019 = 0): decode that frame as truncated, with no signal; DLC 1 with SyncCounter",
       kSyncSignals, true},
      {"LssRequest", kLssMasterId, 8, false, 0,
       "LSS request (CiA 305), master to slaves, multiplexed on the command specifier",
       kLssRequestSignals, true},
      {"LssResponse", kLssSlaveId, 8, true, 0,
       "LSS response (CiA 305), slave to master, multiplexed on the command specifier",
       kLssResponseSignals, true},
  };
}

std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed);
  return std::string(buf, r.ptr);
}

std::string factor_text(int divisor) {
  if (divisor == 1) return "1";
  return num(1.0 / divisor);
}

std::string phys(std::int64_t raw, int divisor) {
  return num(static_cast<double>(raw) / divisor);
}

std::string hex(std::uint32_t v, int width) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", width, v);
  return buf;
}

// The scale of an OD unit like "0.01 deg": divisor 100, unit "deg".
void od_scale(std::string_view unit, int& divisor, std::string& out_unit) {
  divisor = 1;
  out_unit = std::string(unit);
  if (unit.starts_with("0.01 ")) {
    divisor = 100;
    out_unit = std::string(unit.substr(5));
  } else if (unit.starts_with("0.001 ")) {
    divisor = 1000;
    out_unit = std::string(unit.substr(6));
  }
}

// A signal of factor 1/divisor and offset 0 (every signal of the CANopen DBC).
void signal(DbcText& w, std::string_view name, std::string_view mux, int start, int size, bool sgn,
            int divisor, std::string_view lo, std::string_view hi, std::string_view unit,
            std::string_view receiver) {
  w.signal(name, mux, start, size, sgn, factor_text(divisor), "0", lo, hi, unit, receiver);
}

using ValueTable = DbcText::Values;  // raw value, text

constexpr std::int64_t cs(NmtCommand c) {
  return static_cast<std::uint8_t>(c);
}

ValueTable lss_table_index_values() {
  ValueTable t;
  for (std::uint8_t i = 0; i <= kLssBitTimingAuto; ++i) {
    const auto rate = lss_bit_rate_kbit_s(i);
    if (!rate) continue;  // reserved
    t.emplace_back(i, *rate == 0 ? std::string("Automatic bit rate detection")
                                 : std::to_string(*rate) + " kbit/s");
  }
  return t;
}

ValueTable lss_number_values() {
  return {{0, "Vendor-ID"}, {1, "Product-code"}, {2, "Revision-number"}, {3, "Serial-number"}};
}

// The value tables of the network-wide messages (NMT, SYNC, LSS).
ValueTable network_values(std::string_view message, std::string_view signal) {
  if (message == "Nmt" && signal == "Command")
    return {{cs(NmtCommand::kStart), "Start remote node"},
            {cs(NmtCommand::kStop), "Stop remote node"},
            {cs(NmtCommand::kEnterPreOperational), "Enter pre-operational"},
            {cs(NmtCommand::kResetNode), "Reset node"},
            {cs(NmtCommand::kResetCommunication), "Reset communication"}};
  if (message == "Nmt" && signal == "NodeId") return {{kNmtBroadcast, "All nodes"}};
  if (message == "LssRequest") {
    if (signal == "Command")
      return {{kLssSwitchStateGlobal, "Switch state global"},
              {kLssConfigureNodeId, "Configure node-ID"},
              {kLssConfigureBitTiming, "Configure bit timing parameters"},
              {kLssActivateBitTiming, "Activate bit timing parameters"},
              {kLssStoreConfiguration, "Store configuration"},
              {kLssSwitchSelectiveVendor, "Switch state selective vendor-ID"},
              {kLssSwitchSelectiveProduct, "Switch state selective product-code"},
              {kLssSwitchSelectiveRevision, "Switch state selective revision-number"},
              {kLssSwitchSelectiveSerial, "Switch state selective serial-number"},
              {kLssIdentifyVendor, "Identify remote slave vendor-ID"},
              {kLssIdentifyProduct, "Identify remote slave product-code"},
              {kLssIdentifyRevisionLow, "Identify remote slave revision-number low"},
              {kLssIdentifyRevisionHigh, "Identify remote slave revision-number high"},
              {kLssIdentifySerialLow, "Identify remote slave serial-number low"},
              {kLssIdentifySerialHigh, "Identify remote slave serial-number high"},
              {kLssIdentifyNonConfigured, "Identify non-configured remote slave"},
              {kLssFastscan, "LSS fastscan"},
              {kLssInquireVendor, "Inquire identity vendor-ID"},
              {kLssInquireProduct, "Inquire identity product-code"},
              {kLssInquireRevision, "Inquire identity revision-number"},
              {kLssInquireSerial, "Inquire identity serial-number"},
              {kLssInquireNodeId, "Inquire node-ID"}};
    if (signal == "Mode")
      return {{kLssModeWaiting, "Waiting"}, {kLssModeConfiguration, "Configuration"}};
    if (signal == "NodeId") return {{kLssUnconfiguredNodeId, "Unconfigured"}};
    if (signal == "TableSelector") return {{0, "CiA standard bit timing table"}};
    if (signal == "TableIndex") return lss_table_index_values();
    if (signal == "BitChecked") return {{kLssFastscanConfirm, "Reset scan, confirm presence"}};
    if (signal == "LssSub" || signal == "LssNext") return lss_number_values();
  }
  if (message == "LssResponse") {
    if (signal == "Command")
      return {{kLssConfigureNodeId, "Configure node-ID result"},
              {kLssConfigureBitTiming, "Configure bit timing parameters result"},
              {kLssStoreConfiguration, "Store configuration result"},
              {kLssSwitchSelectiveResponse, "Switch state selective response"},
              {kLssIdentifySlave, "Identify slave"},
              {kLssIdentifyNonConfiguredSlave, "Identify non-configured slave"},
              {kLssInquireVendor, "Inquire identity vendor-ID"},
              {kLssInquireProduct, "Inquire identity product-code"},
              {kLssInquireRevision, "Inquire identity revision-number"},
              {kLssInquireSerial, "Inquire identity serial-number"},
              {kLssInquireNodeId, "Inquire node-ID"}};
    if (signal == "NodeIdError")
      return {{kLssOk, "OK"},
              {kLssNodeIdOutOfRange, "Node-ID out of range"},
              {kLssImplementationError, "Implementation specific error"}};
    if (signal == "BitTimingError")
      return {{kLssOk, "OK"},
              {kLssBitTimingNotSupported, "Bit rate not supported"},
              {kLssImplementationError, "Implementation specific error"}};
    if (signal == "StoreError")
      return {{kLssOk, "OK"},
              {kLssStoreNotSupported, "Store configuration not supported"},
              {kLssStoreAccessError, "Storage media access error"},
              {kLssImplementationError, "Implementation specific error"}};
    if (signal == "NodeId") return {{kLssUnconfiguredNodeId, "Unconfigured"}};
  }
  return {};
}

ValueTable fixed_values(std::string_view message, std::string_view signal) {
  if (message == "Tilt" && signal == "Status")
    return {{0, "OK"},
            {1, "User calibration active"},
            {2, "Tilt alarm active"},
            {4, "Sensor fault"},
            {8, "Motion"},
            {16, "Calibration session active"},
            {32, "Parameter store fault"},
            {64, "Inverted"},
            {128, "Older store generation in use"}};
  if (message == "Accel" && signal == "Temperature") return {{-32768, "Not available"}};
  if (message == "Alarm" && signal == "AlarmBits")
    return {{0, "No alarm"}, {1, "Pitch alarm"}, {2, "Roll alarm"}, {3, "Pitch and roll alarm"}};
  if (message == "Heartbeat" && signal == "NmtState")
    return {{0, "Boot-up"}, {4, "Stopped"}, {5, "Operational"}, {127, "Pre-operational"}};
  if (message == "Emcy" && signal == "ErrorCode")
    return {{kEmcyNoError, "Error reset"},
            {kEmcyDeviceHardware, "Sensor fault"},
            {kEmcyDataSet, "Parameter store fault"},
            {kEmcyCommunication, "Communication"},
            {kEmcyCanOverrun, "CAN overrun"}};
  return network_values(message, signal);
}

ValueTable all_object_values() {
  ValueTable t;
  for (const OdEntry& e : od_entries())
    t.emplace_back(dbc_object_mux(e.index, e.sub),
                   hex(e.index, 4) + ":" + std::to_string(e.sub) + " " + std::string(e.name));
  return t;
}

std::pair<double, double> type_range(DataType type) {
  switch (type) {
    case DataType::kInteger8:
      return {-128, 127};
    case DataType::kUnsigned8:
      return {0, 255};
    case DataType::kInteger16:
      return {-32768, 32767};
    case DataType::kUnsigned16:
      return {0, 65535};
    case DataType::kInteger32:
      return {-2147483648.0, 2147483647.0};
    case DataType::kUnsigned32:
      return {0, 4294967295.0};
    case DataType::kReal32:
      return {-3.4e38, 3.4e38};
    case DataType::kVisibleString:
    case DataType::kOctetString:
      return {0, 0};
  }
  return {0, 0};
}

ValueTable abort_values() {
  ValueTable t;
  for (const auto& a : sdo_abort_codes()) t.emplace_back(a.code, a.meaning);
  return t;
}

// The objects that may be written (or read); with `expedited`, only those an expedited transfer
// carries (not the VISIBLE_STRINGs, which go segmented).
ValueTable object_values(bool writable, bool expedited) {
  ValueTable t;
  for (const OdEntry& e : od_entries()) {
    const bool w = e.access == Access::kRw || e.access == Access::kWo;
    const bool r = e.access != Access::kWo;
    if (writable ? !w : !r) continue;
    if (expedited && (e.type == DataType::kVisibleString || e.type == DataType::kOctetString))
      continue;
    t.emplace_back(dbc_object_mux(e.index, e.sub),
                   hex(e.index, 4) + ":" + std::to_string(e.sub) + " " + std::string(e.name));
  }
  return t;
}

// The SDO request (download = true: 0x600+n) or response message.
void write_sdo(DbcText& w, int node, bool request) {
  const std::uint32_t id = (request ? kSdoRxBase : kSdoTxBase) + static_cast<std::uint32_t>(node);
  const char* rx = request ? "Inclino" : "Gateway";
  const std::string data_mux = request ? "DownloadObject" : "UploadObject";
  w.message(id, request ? "SdoRequest" : "SdoResponse", 8, request ? "Gateway" : "Inclino");
  signal(w, "Command", "M", 0, 8, false, 1, "0", "255", "", rx);
  const std::uint32_t first = request ? kSdoDownload4 : kSdoUpload4;
  signal(w, data_mux, "m" + std::to_string(first) + "M", 8, 24, false, 1, "0", "16777215", "", rx);
  const std::string plain = request ? "UploadObject" : "DownloadObject";
  const std::uint32_t plain_cs = request ? kSdoUploadRequest : kSdoDownloadResponse;
  signal(w, plain, "m" + std::to_string(plain_cs), 8, 24, false, 1, "0", "16777215", "", rx);
  signal(w, "AbortObject", "m128", 8, 24, false, 1, "0", "16777215", "", rx);
  signal(w, "AbortCode", "m128", 32, 32, false, 1, "0", "4294967295", "", rx);

  if (request) {
    w.multiplexed(id, data_mux, "Command",
                  {{kSdoDownloadUnsized, kSdoDownload4},
                   {kSdoDownload3, kSdoDownload3},
                   {kSdoDownload2, kSdoDownload2},
                   {kSdoDownload1, kSdoDownload1}});
  } else {
    w.multiplexed(id, data_mux, "Command",
                  {{kSdoUploadUnsized, kSdoUpload4},
                   {kSdoUpload3, kSdoUpload3},
                   {kSdoUpload2, kSdoUpload2},
                   {kSdoUpload1, kSdoUpload1}});
  }
  w.multiplexed(id, plain, "Command", {{plain_cs, plain_cs}});
  w.multiplexed(id, "AbortObject", "Command", {{kSdoAbort, kSdoAbort}});
  w.multiplexed(id, "AbortCode", "Command", {{kSdoAbort, kSdoAbort}});

  for (const OdEntry& e : od_entries()) {
    const bool writable = e.access == Access::kRw || e.access == Access::kWo;
    const bool readable = e.access != Access::kWo;
    if (request ? !writable : !readable) continue;
    if (e.type == DataType::kVisibleString || e.type == DataType::kOctetString)
      continue;  // segmented: no fixed data signal
    const std::uint32_t mux = dbc_object_mux(e.index, e.sub);
    const std::string name = dbc_signal_name(e.name);
    int divisor = 1;
    std::string unit;
    od_scale(e.unit, divisor, unit);
    const int size = 8 * type_size(e.type);
    const bool sgn = e.type == DataType::kInteger8 || e.type == DataType::kInteger16 ||
                     e.type == DataType::kInteger32 || e.type == DataType::kReal32;
    // Requests carry writes: the OD's writable range. Responses carry reads, which may hold
    // values the writable range excludes (0x2300:3 reads 1): the type's range for integers.
    std::string lo = num(e.min / divisor), hi = num(e.max / divisor);
    if (!request && e.type != DataType::kReal32) {
      const auto [tmin, tmax] = type_range(e.type);
      lo = num(tmin / divisor);
      hi = num(tmax / divisor);
    }
    signal(w, name, "m" + std::to_string(mux), 32, size, sgn, divisor, lo, hi, unit, rx);
    w.multiplexed(id, name, data_mux, {{mux, mux}});
    w.signal_comment(id, name,
                     std::string(hex(e.index, 4)) + ":" + std::to_string(e.sub) + " " +
                         std::string(e.description));
    if (e.type == DataType::kReal32) w.float_signal(id, name);
  }
  w.line("");

  ValueTable commands;
  if (request) {
    commands = {{kSdoDownloadUnsized, "Download, size not indicated"},
                {kSdoDownload4, "Download 4 bytes"},
                {kSdoDownload3, "Download 3 bytes"},
                {kSdoDownload2, "Download 2 bytes"},
                {kSdoDownload1, "Download 1 byte"},
                {kSdoUploadRequest, "Upload request"},
                {kSdoAbort, "Abort"}};
  } else {
    commands = {{kSdoUploadUnsized, "Upload, size not indicated"},
                {kSdoUpload4, "Upload 4 bytes"},
                {kSdoUpload3, "Upload 3 bytes"},
                {kSdoUpload2, "Upload 2 bytes"},
                {kSdoUpload1, "Upload 1 byte"},
                {kSdoDownloadResponse, "Download confirmed"},
                {kSdoAbort, "Abort"}};
  }
  w.values(id, "Command", commands);
  w.values(id, data_mux, object_values(request, true));
  w.values(id, plain, object_values(!request, false));
  w.values(id, "AbortObject", all_object_values());
  w.values(id, "AbortCode", abort_values());

  w.message_comment(id, request ? "SDO request (client to server), CiA 301 expedited"
                                : "SDO response (server to client), CiA 301 expedited");
  w.signal_comment(id, "Command", "SDO command specifier");
  w.signal_comment(id, data_mux,
                   std::string("Object index | subindex << 16 of an expedited ") +
                       (request ? "download" : "upload"));
  w.signal_comment(id, plain,
                   std::string("Object index | subindex << 16 of an ") +
                       (request ? "upload request" : "acknowledged download"));
  w.signal_comment(id, "AbortObject", "Object index | subindex << 16 of the aborted transfer");
  w.signal_comment(id, "AbortCode", "CiA 301 abort code");
}

// A message with fixed (possibly simply multiplexed) signals; network-wide ones ignore `node`.
void write_fixed(DbcText& w, const DbcMessage& m, int node) {
  const std::uint32_t id = m.network ? m.base : m.base + static_cast<std::uint32_t>(node);
  w.message_comment(id, m.comment);
  w.message(id, m.name, m.dlc, m.from_device ? "Inclino" : "Gateway");
  for (const DbcSignal& s : m.signals) {
    const std::string mux = s.mux == kDbcMultiplexer ? std::string("M")
                            : s.mux >= 0             ? "m" + std::to_string(s.mux)
                                                     : std::string();
    signal(w, std::string(s.name), mux, s.start_bit, s.size_bits, s.is_signed, s.divisor,
           phys(s.raw_min, s.divisor), phys(s.raw_max, s.divisor), std::string(s.unit),
           m.from_device ? "Gateway" : "Inclino");
    w.signal_comment(id, std::string(s.name), s.comment);
    if (auto table = fixed_values(m.name, s.name); !table.empty())
      w.values(id, std::string(s.name), table);
  }
  w.line("");
  if (m.cycle_ms > 0)
    w.attribute("BA_ \"GenMsgCycleTime\" BO_ " + std::to_string(id) + " " +
                std::to_string(m.cycle_ms) + ";");
}

}  // namespace

std::vector<DbcMessage> dbc_messages() {
  return build_messages();
}

std::vector<DbcMessage> dbc_network_messages() {
  return build_network_messages();
}

std::string dbc_signal_name(std::string_view od_name) {
  std::string out;
  bool upper = true;
  for (const char c : od_name) {
    if (c == '_') {
      upper = true;
      continue;
    }
    out += upper && c >= 'a' && c <= 'z' ? static_cast<char>(c - 'a' + 'A') : c;
    upper = false;
  }
  return out;
}

std::string dbc_text(int node) {
  DbcText w("inclino node " + std::to_string(node), {"NS_DESC_",     "CM_",
                                                     "BA_DEF_",      "BA_",
                                                     "VAL_",         "CAT_DEF_",
                                                     "CAT_",         "FILTER",
                                                     "BA_DEF_DEF_",  "EV_DATA_",
                                                     "ENVVAR_DATA_", "SGTYPE_",
                                                     "SGTYPE_VAL_",  "BA_DEF_SGTYPE_",
                                                     "BA_SGTYPE_",   "SIG_TYPE_REF_",
                                                     "VAL_TABLE_",   "SIG_GROUP_",
                                                     "SIG_VALTYPE_", "SIGTYPE_VALTYPE_",
                                                     "BO_TX_BU_",    "BA_DEF_REL_",
                                                     "BA_REL_",      "BA_DEF_DEF_REL_",
                                                     "BU_SG_REL_",   "BU_EV_REL_",
                                                     "BU_BO_REL_",   "SG_MUL_VAL_"});
  w.comment("", "inclino CAN inclinometer, node " + std::to_string(node) +
                    ". Generated by inclino-gateway dbc --node " + std::to_string(node) +
                    "; do not edit.");
  w.comment("BU_ Inclino", "inclino inclinometer, node ID " + std::to_string(node));
  w.comment("BU_ Gateway",
            "inclino-gateway or another CANopen master: SDO client, NMT master, SYNC producer, "
            "LSS master, monitor");

  for (const DbcMessage& m : dbc_messages()) write_fixed(w, m, node);
  write_sdo(w, node, true);
  write_sdo(w, node, false);
  for (const DbcMessage& m : dbc_network_messages()) write_fixed(w, m, node);

  return std::move(w).finish({
      "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;",
      "BA_DEF_ \"BusType\" STRING ;",
      "BA_DEF_ \"DBName\" STRING ;",
      "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;",
      "BA_DEF_DEF_ \"BusType\" \"CAN\";",
      "BA_DEF_DEF_ \"DBName\" \"\";",
      "BA_ \"BusType\" \"CAN\";",
      "BA_ \"DBName\" \"inclino\";",
  });
}

}  // namespace inclino::protocol
