// The Vector DBC of one node, generated from the frame layouts (protocol/frames.hpp, nmt.hpp,
// lss.hpp) and the object dictionary (SDO signals, cycle times, comments). dbc/inclino.dbc is
// dbc_text(1).
//
// Per node (COB-ID = base + node): Tilt, Accel, Raw, Alarm (TPDO1..4), Heartbeat, Emcy,
// SdoRequest, SdoResponse. Network-wide (COB-ID fixed, listed once): Nmt 0x000, Sync 0x080,
// LssRequest 0x7E5, LssResponse 0x7E4; the two LSS messages are multiplexed on byte 0 (the
// command specifier), each service's fields being signals of that multiplexer value.
//
// SYNC is DLC 0 (no counter, 0x1019 = 0) or DLC 1 (counter 1..240). A DBC message has one DLC and
// one message per ID, so Sync is declared with DLC 1 and its SyncCounter; a 0-byte SYNC is that
// message truncated, with no signal. canmatrix's Frame.decode() refuses any frame whose length is
// not the DBC's DLC (DecodingFrameLength), and cantools' decode_message() raises DecodeError for
// a short frame unless allow_truncated=True, which then returns the signals wholly present (none).
// Declaring DLC 0 instead would lose the counter (cantools drops excess bytes, canmatrix refuses
// the 1-byte frame), so DLC 1 it is.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace inclino::protocol {

// DbcSignal::mux: a plain signal, or the multiplexer switch ("M"); any value >= 0 is the switch
// value under which the signal is present ("m<value>").
inline constexpr int kDbcPlain = -1;
inline constexpr int kDbcMultiplexer = -2;

// One fixed (non-SDO) signal of a message, as the DBC describes it.
struct DbcSignal {
  std::string_view name;
  int start_bit;  // little-endian (Intel) start bit
  int size_bits;
  bool is_signed;
  int divisor;           // physical = raw / divisor
  std::int64_t raw_min;  // range in raw units
  std::int64_t raw_max;
  std::string_view unit;
  std::string_view comment;
  int mux = kDbcPlain;  // kDbcPlain, kDbcMultiplexer, or the multiplexer value
};

// One message of the DBC (the SDO messages add their multiplexed signals from the OD).
struct DbcMessage {
  std::string_view name;
  std::uint32_t base;  // COB-ID = base + node; network-wide messages: COB-ID = base
  int dlc;
  bool from_device;  // transmitter Inclino (else Gateway, the master)
  int cycle_ms;      // GenMsgCycleTime, 0 when event-driven
  std::string_view comment;
  std::span<const DbcSignal> signals;
  bool network = false;  // network-wide: the same COB-ID whatever the node
};

// The per-node messages with fixed signals: Tilt, Accel, Raw, Alarm, Heartbeat, Emcy (cycle
// times from the OD defaults).
std::vector<DbcMessage> dbc_messages();
// The network-wide messages (network = true): Nmt, Sync, LssRequest, LssResponse.
std::vector<DbcMessage> dbc_network_messages();
// The DBC text for `node` (1..127).
std::string dbc_text(int node);
// The SDO multiplexer value of index:sub in the DBC (the 24 bits 8..31: index | sub << 16).
constexpr std::uint32_t dbc_object_mux(std::uint16_t index, std::uint8_t sub) {
  return static_cast<std::uint32_t>(index) | (static_cast<std::uint32_t>(sub) << 16);
}
// The DBC signal name of an OD entry name ("heartbeat_period" -> "HeartbeatPeriod").
std::string dbc_signal_name(std::string_view od_name);

}  // namespace inclino::protocol
