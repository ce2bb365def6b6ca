// Read Device Identification (Modbus Application Protocol v1.1b3 §6.21). Dates: days to civil
// date by H. Hinnant's algorithm ("chrono-Compatible Low-Level Date Algorithms", days_from_civil
// inverse): z = days + 719468, era = z / 146097, and the 400-year cycle from March 1st.
#include "protocol/modbus_device_id.hpp"

#include <algorithm>
#include <cstdio>

#include "protocol/object_dictionary.hpp"
#include "protocol/utc_time.hpp"

namespace inclino::protocol {

namespace {

std::string od_text(std::uint16_t index) {
  const auto e = find_entry(index, 0);
  return e ? std::string((*e)->text) : std::string();
}

// Objects of read code 1..3 have ids up to this.
std::uint8_t category_last_id(std::uint8_t code) {
  return code == 1 ? 0x02 : code == 2 ? 0x7F : 0xFF;
}

// A value is cut to what fits a PDU alone (so every object can be sent).
constexpr std::size_t kMaxValueBytes = kModbusMaxPduBytes - kDeviceIdHeaderBytes - 2;

void append_object(std::vector<std::uint8_t>& pdu, const DeviceIdObject& o) {
  const std::size_t n = std::min(o.value.size(), kMaxValueBytes);
  pdu.push_back(o.id);
  pdu.push_back(static_cast<std::uint8_t>(n));
  pdu.insert(pdu.end(), o.value.begin(), o.value.begin() + static_cast<std::ptrdiff_t>(n));
}

std::size_t object_bytes(const DeviceIdObject& o) {
  return 2 + std::min(o.value.size(), kMaxValueBytes);
}

}  // namespace

std::vector<DeviceIdObject> device_id_objects(const DeviceIdentity& id) {
  char crc[16];
  std::snprintf(crc, sizeof crc, "0x%08X", id.calib_crc);
  return {
      {kIdVendorName, std::string(kModbusVendorName)},
      {kIdProductCode, std::to_string(id.product_code)},
      {kIdMajorMinorRevision,
       std::to_string(id.revision >> 16) + "." + std::to_string(id.revision & 0xFFFF)},
      {kIdProductName, od_text(0x1008)},
      {kIdModelName, od_text(0x1009)},
      {kIdUserApplicationName, od_text(0x100A)},
      {kIdSerialNumber, std::to_string(id.serial)},
      {kIdCalibrationDate,
       id.cert_time_s == 0 ? "not recorded" : iso8601_utc(id.cert_time_s) + "Z"},
      {kIdCalibrationCrc, crc},
  };
}

Result<std::vector<std::uint8_t>> device_id_response(std::span<const std::uint8_t> request,
                                                     std::span<const DeviceIdObject> objects) {
  if (request.size() < 2 || request[0] != kModbusFcMei) return Error::kInvalidCommand;
  if (request[1] != kMeiReadDeviceId) return Error::kInvalidCommand;  // another MEI type: 01
  if (request.size() != 4) return Error::kLengthMismatch;
  const std::uint8_t code = request[2];
  const std::uint8_t object_id = request[3];
  if (code < 1 || code > 4) return Error::kOutOfRange;  // 03

  std::vector<std::uint8_t> pdu{
      kModbusFcMei, kMeiReadDeviceId, code, kDeviceIdConformity, 0x00, 0x00, 0x00};
  if (code == 4) {
    const auto it = std::find_if(objects.begin(), objects.end(),
                                 [&](const DeviceIdObject& o) { return o.id == object_id; });
    if (it == objects.end()) return Error::kNoObject;  // 02
    append_object(pdu, *it);
    pdu[6] = 1;
    return pdu;
  }
  const std::uint8_t last = category_last_id(code);
  // The stream starts at the object asked for, or at the first when it is not one of the
  // category's objects.
  std::size_t first = 0;
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (objects[i].id == object_id && objects[i].id <= last) first = i;
  std::uint8_t count = 0;
  for (std::size_t i = first; i < objects.size() && objects[i].id <= last; ++i) {
    if (pdu.size() + object_bytes(objects[i]) > kModbusMaxPduBytes) {
      pdu[4] = 0xFF;  // more follows
      pdu[5] = objects[i].id;
      break;
    }
    append_object(pdu, objects[i]);
    ++count;
  }
  pdu[6] = count;
  return pdu;
}

}  // namespace inclino::protocol
