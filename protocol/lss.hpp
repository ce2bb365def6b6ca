// CiA 305 Layer Setting Services (LSS): the frame codec shared by the device's LSS slave and a
// gateway LSS master. Master -> slave on 0x7E5, slave -> master on 0x7E4; every frame has 8 data
// bytes, byte 0 is the command specifier (cs), unused bytes are 0 (reserved by CiA).
//
//  cs    service (direction)                         bytes 1..7 of the request     reply
//  0x04  switch state global (M->S)                  1: mode 0 waiting, 1 config   none
//  0x40  switch state selective vendor-ID            1-4: vendor-ID (LE)           none
//  0x41  switch state selective product-code         1-4: product-code             none
//  0x42  switch state selective revision-number      1-4: revision-number          none
//  0x43  switch state selective serial-number        1-4: serial-number            0x44
//  0x11  configure node-ID                           1: node-ID 1..127 or 0xFF     0x11 err spec
//  0x13  configure bit timing parameters             1: table selector 2: index    0x13 err spec
//  0x15  activate bit timing parameters              1-2: switch delay ms (LE)     none
//  0x17  store configuration                         -                             0x17 err spec
//  0x46  identify remote slave vendor-ID             1-4: vendor-ID                none
//  0x47  identify remote slave product-code          1-4: product-code             none
//  0x48  identify remote slave revision-number low   1-4: lower bound (inclusive)  none
//  0x49  identify remote slave revision-number high  1-4: upper bound (inclusive)  none
//  0x4A  identify remote slave serial-number low     1-4: lower bound (inclusive)  none
//  0x4B  identify remote slave serial-number high    1-4: upper bound (inclusive)  0x4F
//  0x4C  identify non-configured remote slave        -                             0x50
//  0x51  LSS fastscan                                1-4: IDNumber 5: BitChecked   0x4F
//                                                    6: LSSSub 7: LSSNext
//  0x5A  inquire identity vendor-ID                  -                             0x5A 1-4 value
//  0x5B  inquire identity product-code               -                             0x5B 1-4 value
//  0x5C  inquire identity revision-number            -                             0x5C 1-4 value
//  0x5D  inquire identity serial-number              -                             0x5D 1-4 value
//  0x5E  inquire node-ID                             -                             0x5E 1: node-ID
//
// Reply error codes (byte 1; byte 2 is the implementation-specific error when byte 1 is 255):
//  configure node-ID      0 ok, 1 node-ID out of range, 255 implementation specific
//  configure bit timing   0 ok, 1 bit rate not supported, 255 implementation specific
//  store configuration    0 ok, 1 not supported, 2 storage media access error, 255 impl. specific
//
// Fastscan: LSSSub/LSSNext 0 vendor-ID, 1 product-code, 2 revision-number, 3 serial-number.
// BitChecked 0..31: bits BitChecked..31 of IDNumber are compared with the slave's LSS number
// LSSSub; BitChecked 0x80: reset, every unconfigured slave answers 0x4F (confirm presence).
//
// Bit timing table, table selector 0 (CiA 305 "standard CiA bit timing table", same rates as
// CiA 301's recommended bit rates):
//  index  0     1    2    3    4    5         6   7   8   9
//  kbit/s 1000  800  500  250  125  reserved  50  20  10  automatic bit rate detection
//
// Sources: CiA 305 v3.0 (LSS) as quoted in vendor manuals (TR-Electronic CM-36, Gefran RK-5-C,
// maxon EPOS4 communication guide); CANopenNode 305/CO_LSSslave.c and CO_LSS.h; lely-core
// src/co/lss.c; node-canopen 6.2.1 source/protocol/lss.js.
#pragma once

#include <array>
#include <cstdint>

#include "protocol/can_frame.hpp"
#include "protocol/error.hpp"

namespace inclino::protocol {

inline constexpr std::uint32_t kLssMasterId = 0x7E5;  // master -> slave (requests)
inline constexpr std::uint32_t kLssSlaveId = 0x7E4;   // slave -> master (replies)

// Command specifiers (byte 0).
enum LssCommand : std::uint8_t {
  kLssSwitchStateGlobal = 0x04,
  kLssConfigureNodeId = 0x11,
  kLssConfigureBitTiming = 0x13,
  kLssActivateBitTiming = 0x15,
  kLssStoreConfiguration = 0x17,
  kLssSwitchSelectiveVendor = 0x40,
  kLssSwitchSelectiveProduct = 0x41,
  kLssSwitchSelectiveRevision = 0x42,
  kLssSwitchSelectiveSerial = 0x43,
  kLssSwitchSelectiveResponse = 0x44,
  kLssIdentifyVendor = 0x46,
  kLssIdentifyProduct = 0x47,
  kLssIdentifyRevisionLow = 0x48,
  kLssIdentifyRevisionHigh = 0x49,
  kLssIdentifySerialLow = 0x4A,
  kLssIdentifySerialHigh = 0x4B,
  kLssIdentifyNonConfigured = 0x4C,
  kLssIdentifySlave = 0x4F,  // reply to identify remote slave and to fastscan
  kLssIdentifyNonConfiguredSlave = 0x50,
  kLssFastscan = 0x51,
  kLssInquireVendor = 0x5A,
  kLssInquireProduct = 0x5B,
  kLssInquireRevision = 0x5C,
  kLssInquireSerial = 0x5D,
  kLssInquireNodeId = 0x5E,
};

// Switch state global modes (byte 1 of cs 0x04).
enum LssMode : std::uint8_t { kLssModeWaiting = 0, kLssModeConfiguration = 1 };

inline constexpr std::uint8_t kLssUnconfiguredNodeId = 0xFF;  // "no node-ID" (LSS only)
inline constexpr std::uint8_t kLssFastscanConfirm = 0x80;     // BitChecked: reset + presence
inline constexpr std::uint8_t kLssBitTimingAuto = 9;          // table 0: automatic detection

// Reply error codes (byte 1 of the 0x11 / 0x13 / 0x17 replies).
inline constexpr std::uint8_t kLssOk = 0;
inline constexpr std::uint8_t kLssNodeIdOutOfRange = 1;       // 0x11
inline constexpr std::uint8_t kLssBitTimingNotSupported = 1;  // 0x13
inline constexpr std::uint8_t kLssStoreNotSupported = 1;      // 0x17
inline constexpr std::uint8_t kLssStoreAccessError = 2;       // 0x17
inline constexpr std::uint8_t kLssImplementationError = 255;

// The four LSS numbers (0x1018:1..4), indexed like LSSSub: 0 vendor-ID, 1 product-code,
// 2 revision-number, 3 serial-number.
using LssNumbers = std::array<std::uint32_t, 4>;

// True for a node-ID the configure node-ID service accepts: 1..127 or 0xFF.
constexpr bool lss_node_id_valid(std::uint8_t node_id) {
  return (node_id >= 1 && node_id <= 127) || node_id == kLssUnconfiguredNodeId;
}

// The bit rate of table-0 index `table_index` in kbit/s (0 for index 9, automatic detection);
// kOutOfRange for the reserved index 5 and for indices above 9.
Result<std::uint16_t> lss_bit_rate_kbit_s(std::uint8_t table_index);
// The table-0 index of `kbit_s` (one of 1000, 800, 500, 250, 125, 50, 20, 10); kOutOfRange else.
Result<std::uint8_t> lss_bit_timing_index(std::uint16_t kbit_s);

// True when bits bit_checked..31 of id_number equal those of own (bit_checked 0..31).
constexpr bool lss_fastscan_match(std::uint32_t own, std::uint32_t id_number,
                                  std::uint8_t bit_checked) {
  const std::uint32_t mask = 0xFFFFFFFFu << (bit_checked & 31u);
  return (own & mask) == (id_number & mask);
}

// A master request as the slave sees it. Only the fields of `command` are meaningful.
struct LssRequest {
  std::uint8_t command = 0;
  std::uint8_t mode = 0;              // 0x04
  std::uint8_t node_id = 0;           // 0x11
  std::uint8_t table_selector = 0;    // 0x13
  std::uint8_t table_index = 0;       // 0x13
  std::uint16_t switch_delay_ms = 0;  // 0x15
  std::uint32_t number = 0;           // 0x40..0x43, 0x46..0x4B: the LSS number; 0x51: IDNumber
  std::uint8_t bit_checked = 0;       // 0x51
  std::uint8_t lss_sub = 0;           // 0x51
  std::uint8_t lss_next = 0;          // 0x51
  friend bool operator==(const LssRequest&, const LssRequest&) = default;
};

// A slave reply as the master sees it. Only the fields of `command` are meaningful.
struct LssResponse {
  std::uint8_t command = 0;
  std::uint8_t error = 0;       // 0x11, 0x13, 0x17
  std::uint8_t spec_error = 0;  // 0x11, 0x13, 0x17 (meaningful when error is 255)
  std::uint32_t number = 0;     // 0x5A..0x5D
  std::uint8_t node_id = 0;     // 0x5E
  friend bool operator==(const LssResponse&, const LssResponse&) = default;
};

// --- master side (gateway) ---
// Switch state global: 0x7E5 [04 mode].
CanFrame encode_switch_state_global(LssMode mode);
// Switch state selective: the four frames 0x40..0x43 carrying `address`, in order.
std::array<CanFrame, 4> encode_switch_state_selective(const LssNumbers& address);
// Configure node-ID: [11 node_id] (not range-checked: a master may test the slave's check).
CanFrame encode_configure_node_id(std::uint8_t node_id);
// Configure bit timing parameters: [13 table_selector table_index].
CanFrame encode_configure_bit_timing(std::uint8_t table_selector, std::uint8_t table_index);
// Activate bit timing parameters: [15 delay_lo delay_hi].
CanFrame encode_activate_bit_timing(std::uint16_t switch_delay_ms);
// Store configuration: [17].
CanFrame encode_store_configuration();
// A request without parameters: inquire 0x5A..0x5E, identify non-configured 0x4C.
CanFrame encode_lss_command(LssCommand command);
// Identify remote slave: the six frames 0x46..0x4B for vendor, product, revision low..high and
// serial low..high, in order.
std::array<CanFrame, 6> encode_identify_remote_slave(
    std::uint32_t vendor_id, std::uint32_t product_code, std::uint32_t revision_low,
    std::uint32_t revision_high, std::uint32_t serial_low, std::uint32_t serial_high);
// LSS fastscan: [51 id_number(LE) bit_checked lss_sub lss_next].
CanFrame encode_fastscan(std::uint32_t id_number, std::uint8_t bit_checked, std::uint8_t lss_sub,
                         std::uint8_t lss_next);
// Parses a slave reply on 0x7E4: kWrongId (other identifier, extended or RTR), kWrongDlc (not 8),
// kInvalidCommand (not a reply command specifier).
Result<LssResponse> parse_lss_response(const CanFrame& frame);

// --- slave side (device) ---
// Parses a master request on 0x7E5: kWrongId (other identifier, extended or RTR), kWrongDlc
// (not 8), kInvalidCommand (unknown or reply command specifier), kMalformed (switch state global
// mode above 1; fastscan BitChecked not 0..31 or 0x80, LSSSub or LSSNext above 3). An out-of-range
// node-ID or bit timing is not a parse error: the slave answers it with an error code.
Result<LssRequest> parse_lss_request(const CanFrame& frame);
// A reply with no data: 0x44 (switch state selective), 0x4F (identify slave / fastscan),
// 0x50 (identify non-configured slave).
CanFrame encode_lss_reply(LssCommand command);
// A configure / store reply: [cs error spec_error] for 0x11, 0x13, 0x17.
CanFrame encode_lss_result(LssCommand command, std::uint8_t error, std::uint8_t spec_error = 0);
// An inquire identity reply: [cs number(LE)] for 0x5A..0x5D.
CanFrame encode_inquire_identity_reply(LssCommand command, std::uint32_t number);
// The inquire node-ID reply: [5E node_id].
CanFrame encode_inquire_node_id_reply(std::uint8_t node_id);

}  // namespace inclino::protocol
