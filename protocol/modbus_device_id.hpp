// Modbus Read Device Identification (function 43, MEI type 14), Modbus Application Protocol
// Specification v1.1b3 §6.21. Request PDU: 2B 0E code object; response PDU: 2B 0E code
// conformity more_follows next_object count, then count x (id, length, value bytes).
//
//   code 01 basic stream     objects 0x00..0x02 (VendorName, ProductCode, MajorMinorRevision)
//   code 02 regular stream   0x00..0x7F (plus VendorUrl 0x03, ProductName 0x04, ModelName 0x05,
//                            UserApplicationName 0x06)
//   code 03 extended stream  0x00..0xFF (plus the private objects 0x80..0xFF)
//   code 04 one object       the object named by the request
//
// A stream starts at the request's object id; an id that is not an object of the category
// starts it at the first object ("as if object 0 were pointed out"). Objects go in while the
// PDU stays within 253 bytes; the first that does not fit is the next object id, with more
// follows = 0xFF (the client asks again from there). Exceptions: a read code outside 1..4 answers
// 03, code 04 with an unknown object 02, another MEI type 01, a request that is not 4 bytes 03.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "protocol/error.hpp"

namespace inclino::protocol {

inline constexpr std::uint8_t kModbusFcMei = 0x2B;         // Encapsulated Interface Transport
inline constexpr std::uint8_t kMeiReadDeviceId = 0x0E;     // MEI type 14
inline constexpr std::uint8_t kDeviceIdConformity = 0x83;  // extended, stream and individual
inline constexpr std::size_t kModbusMaxPduBytes = 253;     // §4.1
inline constexpr std::size_t kDeviceIdHeaderBytes = 7;     // FC .. number of objects
inline constexpr std::string_view kModbusVendorName = "inclino";  // no OD entry names a vendor

// Object ids of §6.21 (basic and regular) and this device's private ones.
enum DeviceIdObjectId : std::uint8_t {
  kIdVendorName = 0x00,
  kIdProductCode = 0x01,
  kIdMajorMinorRevision = 0x02,
  kIdProductName = 0x04,
  kIdModelName = 0x05,
  kIdUserApplicationName = 0x06,
  kIdSerialNumber = 0x80,
  kIdCalibrationDate = 0x81,
  kIdCalibrationCrc = 0x82,
};

struct DeviceIdObject {
  std::uint8_t id;
  std::string value;  // ASCII
};

// The identity values that are not constant text of the object dictionary.
struct DeviceIdentity {
  std::uint32_t product_code = 0;  // 0x1018:2
  std::uint32_t revision = 0;      // 0x1018:3, major << 16 | minor
  std::uint32_t serial = 0;        // 0x1018:4
  std::uint32_t cert_time_s = 0;   // 0x2101:8, seconds since 1970 UTC, 0 = not recorded
  std::uint32_t calib_crc = 0;     // 0x2100:13
};

// The device's objects, sorted by id: VendorName kModbusVendorName, ProductCode 0x1018:2 in
// decimal, MajorMinorRevision 0x1018:3 as "major.minor", ProductName 0x1008, ModelName 0x1009,
// UserApplicationName 0x100A (the OD's text), 0x80 serial 0x1018:4 in decimal, 0x81 the
// calibration time as ISO 8601 UTC or "not recorded", 0x82 the calibration CRC as 0x%08X.
std::vector<DeviceIdObject> device_id_objects(const DeviceIdentity& identity);

// The response PDU (from the function code on) to the request PDU `request` (2B 0E code
// object) over `objects` (sorted by id); an error maps to the exception (modbus_exception).
Result<std::vector<std::uint8_t>> device_id_response(std::span<const std::uint8_t> request,
                                                     std::span<const DeviceIdObject> objects);

}  // namespace inclino::protocol
