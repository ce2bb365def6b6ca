// The device side of the object dictionary. Each entry of protocol/od_table.cpp is bound to its
// storage (a DeviceConfig field) and, where it needs behaviour, to its own read or write hook,
// as CANopenNode binds an OD entry to its variable and OD_extension_init() adds hooks. The SDO
// server, the Modbus server and the parameter store (config_json) all go through this table:
// ranges and access rules come from the protocol table, storage and behaviour from here.
//
//   read:  access (wo refused) -> hook, or field, or the table's constant -> wire value
//   write: access, unlock, length, range (protocol::check_write) -> hook, or field
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "device/config.hpp"
#include "protocol/error.hpp"
#include "protocol/object_dictionary.hpp"

namespace inclino::device {

struct NodeState;  // device/node_state.hpp

// Where a request comes from: each has its own security seed and unlock.
enum class Channel { kCan, kModbus };

// One access: the node's state (its lock held by the caller), the time and the channel.
struct OdCall {
  NodeState& state;
  std::int64_t now_us;
  Channel channel;
};

// A DeviceConfig field as a number in the entry's wire unit.
struct OdField {
  double (*get)(const DeviceConfig&);
  void (*set)(DeviceConfig&, double);
};

// Reads an entry's wire value (little-endian bytes in a uint32).
using OdReadHook = protocol::Result<std::uint32_t> (*)(const OdCall&, const protocol::OdEntry&);
// Writes an entry: `value` decoded and range-checked by the table, `data` the raw bytes.
using OdWriteHook = protocol::Status (*)(const OdCall&, const protocol::OdEntry&, double value,
                                         std::uint32_t data);

struct OdBinding {
  std::uint16_t index;
  std::uint8_t sub;
  std::optional<OdField> field;  // storage: reads and writes use it unless a hook is set
  OdReadHook read = nullptr;
  OdWriteHook write = nullptr;
  std::string_view store_key = {};  // the parameter store's JSON key of a stored field
};

// Every binding, in the order of the protocol table.
std::span<const OdBinding> od_bindings();
// The binding of index:sub, or nullptr (constants need none).
const OdBinding* find_binding(std::uint16_t index, std::uint8_t sub);

// Reads `entry` as it goes on the wire; kWriteOnly for a wo entry.
protocol::Result<std::uint32_t> od_read(const OdCall& call, const protocol::OdEntry& entry);
// Writes `size` bytes (0: the type's size) of `data` to `entry` after the table's checks (access,
// the channel's unlock, length, range) and the binding's own.
protocol::Status od_write(const OdCall& call, const protocol::OdEntry& entry, std::uint32_t data,
                          std::uint8_t size);

}  // namespace inclino::device
