// J1939 codecs (layouts in j1939.hpp, sources in docs/j1939.md).
//   raw = round((physical - offset) / resolution), saturated to [0, raw_max];
//   physical = raw * resolution + offset.
#include "protocol/j1939.hpp"

#include <cmath>
#include <cstdio>

#include "protocol/hex.hpp"
#include "protocol/scaling.hpp"

namespace inclino::protocol::j1939 {

namespace {

constexpr std::uint32_t kError24 = 0xFE0000, kNotAvailable24 = 0xFFFFFF;
constexpr std::uint32_t kError16 = 0xFE00, kNotAvailable16 = 0xFFFF;
constexpr std::uint8_t kError8 = 0xFE, kNotAvailable8 = 0xFF;
constexpr double kLatencyResolutionMs = 0.5;
constexpr std::uint8_t kLatencyRawMax = 250;  // 125 ms

std::uint32_t get_le(std::span<const std::uint8_t> d, std::size_t at, int bytes) {
  std::uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | d[at + static_cast<std::size_t>(i)];
  return v;
}
template <std::size_t N>
void put_le(std::array<std::uint8_t, N>& d, std::size_t at, int bytes, std::uint32_t v) {
  for (int i = 0; i < bytes; ++i) d[at + static_cast<std::size_t>(i)] = (v >> (8 * i)) & 0xFF;
}

// The raw value of an optional scaled parameter of `bytes` bytes.
std::uint32_t scaled_raw(const std::optional<double>& value, bool error, double resolution,
                         double offset, std::uint32_t raw_max, int bytes) {
  const std::uint32_t err = bytes == 3 ? kError24 : (bytes == 2 ? kError16 : kError8);
  const std::uint32_t na = bytes == 3 ? kNotAvailable24 : (bytes == 2 ? kNotAvailable16 : 0xFF);
  if (error) return err;
  if (!value) return na;
  if (std::isnan(*value)) return err;
  return static_cast<std::uint32_t>(
      to_fixed(*value - offset, resolution, 0, static_cast<std::int32_t>(raw_max)));
}

// Splits a raw value into (physical or nullopt, error flag): valid below 0xFB.., error 0xFE..,
// not available otherwise (0xFF.. and the reserved 0xFB..0xFD..).
std::optional<double> scaled_value(std::uint32_t raw, int bytes, double resolution, double offset,
                                   bool& error) {
  const std::uint32_t high = raw >> (8 * (bytes - 1));
  error = high == 0xFE;
  if (high >= 0xFB) return std::nullopt;
  return raw * resolution + offset;
}

std::uint8_t latency_raw(const std::optional<double>& ms) {
  if (!ms) return kNotAvailable8;
  if (std::isnan(*ms)) return kError8;
  return static_cast<std::uint8_t>(to_fixed(*ms, kLatencyResolutionMs, 0, kLatencyRawMax));
}
std::optional<double> latency_value(std::uint8_t raw) {
  if (raw > kLatencyRawMax) return std::nullopt;
  return raw * kLatencyResolutionMs;
}

std::uint8_t two(auto v) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(v) & 3);
}

std::uint8_t fmi_byte(const Dtc& d) {
  return static_cast<std::uint8_t>(((d.spn >> 11) & 0xE0) | (d.fmi & 0x1F));
}
std::uint8_t oc_byte(const Dtc& d) {
  return d.occurrence > kOccurrenceNotAvailable ? kOccurrenceNotAvailable : d.occurrence;
}

std::string sanitize(std::string_view field) {
  std::string out(field);
  for (char& c : out)
    if (c == '*') c = '_';
  return out;
}

std::vector<std::uint8_t> padded(std::vector<std::uint8_t> data) {
  while (data.size() < 8) data.push_back(0xFF);
  return data;
}

// Splits '*'-ended fields from data[from..]; trailing 0xFF padding after the last '*' ignored.
std::optional<std::vector<std::string>> star_fields(std::span<const std::uint8_t> data,
                                                    std::size_t from) {
  std::vector<std::string> fields;
  std::string current;
  std::size_t end = from;
  for (std::size_t i = from; i < data.size(); ++i) {
    if (data[i] == '*') {
      fields.push_back(current);
      current.clear();
      end = i + 1;
    } else {
      current += static_cast<char>(data[i]);
    }
  }
  for (std::size_t i = end; i < data.size(); ++i)
    if (data[i] != 0xFF) return std::nullopt;  // an unterminated field
  return fields;
}

}  // namespace

std::array<std::uint8_t, 8> encode_ssi2(const Ssi2& s) {
  std::array<std::uint8_t, 8> d{};
  put_le(d, 0, 3,
         scaled_raw(s.pitch_deg, s.pitch_error, kSsi2Resolution, kSsi2Offset, kSsi2RawMax, 3));
  put_le(d, 3, 3,
         scaled_raw(s.roll_deg, s.roll_error, kSsi2Resolution, kSsi2Offset, kSsi2RawMax, 3));
  d[6] = static_cast<std::uint8_t>(two(s.pitch_compensation) | two(s.pitch_merit) << 2 |
                                   two(s.roll_compensation) << 4 | two(s.roll_merit) << 6);
  d[7] = latency_raw(s.latency_ms);
  return d;
}

std::optional<Ssi2> decode_ssi2(std::span<const std::uint8_t> d) {
  if (d.size() != 8) return std::nullopt;
  Ssi2 s;
  s.pitch_deg = scaled_value(get_le(d, 0, 3), 3, kSsi2Resolution, kSsi2Offset, s.pitch_error);
  s.roll_deg = scaled_value(get_le(d, 3, 3), 3, kSsi2Resolution, kSsi2Offset, s.roll_error);
  s.pitch_compensation = static_cast<Compensation>(d[6] & 3);
  s.pitch_merit = static_cast<FigureOfMerit>((d[6] >> 2) & 3);
  s.roll_compensation = static_cast<Compensation>((d[6] >> 4) & 3);
  s.roll_merit = static_cast<FigureOfMerit>((d[6] >> 6) & 3);
  s.latency_ms = latency_value(d[7]);
  return s;
}

std::array<std::uint8_t, 8> encode_ssi(const Ssi& s) {
  std::array<std::uint8_t, 8> d{};
  put_le(d, 0, 2,
         scaled_raw(s.pitch_deg, s.pitch_error, kSsiResolution, kSsiOffset, kSsiRawMax, 2));
  put_le(d, 2, 2, scaled_raw(s.roll_deg, s.roll_error, kSsiResolution, kSsiOffset, kSsiRawMax, 2));
  put_le(d, 4, 2,
         scaled_raw(s.pitch_rate_deg_s, s.pitch_rate_error, kSsiResolution, kSsiOffset, kSsiRawMax,
                    2));
  d[6] = static_cast<std::uint8_t>(two(s.pitch_merit) | two(s.roll_merit) << 2 |
                                   two(s.pitch_rate_merit) << 4 | two(s.compensation) << 6);
  d[7] = latency_raw(s.latency_ms);
  return d;
}

std::optional<Ssi> decode_ssi(std::span<const std::uint8_t> d) {
  if (d.size() != 8) return std::nullopt;
  Ssi s;
  s.pitch_deg = scaled_value(get_le(d, 0, 2), 2, kSsiResolution, kSsiOffset, s.pitch_error);
  s.roll_deg = scaled_value(get_le(d, 2, 2), 2, kSsiResolution, kSsiOffset, s.roll_error);
  s.pitch_rate_deg_s =
      scaled_value(get_le(d, 4, 2), 2, kSsiResolution, kSsiOffset, s.pitch_rate_error);
  s.pitch_merit = static_cast<FigureOfMerit>(d[6] & 3);
  s.roll_merit = static_cast<FigureOfMerit>((d[6] >> 2) & 3);
  s.pitch_rate_merit = static_cast<FigureOfMerit>((d[6] >> 4) & 3);
  s.compensation = static_cast<Compensation>((d[6] >> 6) & 3);
  s.latency_ms = latency_value(d[7]);
  return s;
}

std::uint64_t encode_name(const Name& n) {
  return (static_cast<std::uint64_t>(n.identity_number & 0x1FFFFF)) |
         (static_cast<std::uint64_t>(n.manufacturer_code & 0x7FF) << 21) |
         (static_cast<std::uint64_t>(n.ecu_instance & 0x7) << 32) |
         (static_cast<std::uint64_t>(n.function_instance & 0x1F) << 35) |
         (static_cast<std::uint64_t>(n.function) << 40) |
         (static_cast<std::uint64_t>(n.vehicle_system & 0x7F) << 49) |
         (static_cast<std::uint64_t>(n.vehicle_system_instance & 0xF) << 56) |
         (static_cast<std::uint64_t>(n.industry_group & 0x7) << 60) |
         (static_cast<std::uint64_t>(n.arbitrary_address_capable ? 1 : 0) << 63);
}

Name decode_name(std::uint64_t v) {
  Name n;
  n.identity_number = static_cast<std::uint32_t>(v & 0x1FFFFF);
  n.manufacturer_code = static_cast<std::uint16_t>((v >> 21) & 0x7FF);
  n.ecu_instance = static_cast<std::uint8_t>((v >> 32) & 0x7);
  n.function_instance = static_cast<std::uint8_t>((v >> 35) & 0x1F);
  n.function = static_cast<std::uint8_t>((v >> 40) & 0xFF);
  n.vehicle_system = static_cast<std::uint8_t>((v >> 49) & 0x7F);
  n.vehicle_system_instance = static_cast<std::uint8_t>((v >> 56) & 0xF);
  n.industry_group = static_cast<std::uint8_t>((v >> 60) & 0x7);
  n.arbitrary_address_capable = (v >> 63) != 0;
  return n;
}

std::optional<Name> parse_name_hex(std::string_view text) {
  if (text.size() != 16) return std::nullopt;
  std::uint64_t v = 0;
  for (const char c : text) {
    const int digit = hex_digit_value(c);
    if (digit < 0) return std::nullopt;
    v = (v << 4) | static_cast<std::uint64_t>(digit);
  }
  return decode_name(v);
}

std::string to_hex(std::uint64_t name) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llX", static_cast<unsigned long long>(name));
  return buf;
}

std::string to_hex(const Name& name) {
  return to_hex(encode_name(name));
}

Name default_name(std::uint32_t serial_number) {
  Name n;
  n.arbitrary_address_capable = true;
  n.industry_group = 0;
  n.vehicle_system = 0;
  n.vehicle_system_instance = 0;
  n.function = kFunctionNotAssigned;
  n.function_instance = 0;
  n.ecu_instance = 0;
  n.manufacturer_code = 0;
  n.identity_number = serial_number & 0x1FFFFF;
  return n;
}

std::array<std::uint8_t, 8> encode_address_claimed(const Name& name) {
  std::array<std::uint8_t, 8> d{};
  const std::uint64_t v = encode_name(name);
  for (std::size_t i = 0; i < 8; ++i) d[i] = static_cast<std::uint8_t>(v >> (8 * i));
  return d;
}

std::optional<Name> decode_address_claimed(std::span<const std::uint8_t> d) {
  if (d.size() != 8) return std::nullopt;
  std::uint64_t v = 0;
  for (std::size_t i = 8; i-- > 0;) v = (v << 8) | d[i];
  return decode_name(v);
}

std::array<std::uint8_t, 9> encode_commanded_address(const CommandedAddress& c) {
  std::array<std::uint8_t, 9> d{};
  const auto name = encode_address_claimed(c.name);
  for (std::size_t i = 0; i < 8; ++i) d[i] = name[i];
  d[8] = c.address;
  return d;
}

std::optional<CommandedAddress> decode_commanded_address(std::span<const std::uint8_t> d) {
  if (d.size() != 9) return std::nullopt;
  return CommandedAddress{*decode_address_claimed(d.first(8)), d[8]};
}

std::vector<std::uint8_t> encode_dm1(const Lamps& l, std::span<const Dtc> dtcs) {
  std::vector<std::uint8_t> d;
  d.push_back(static_cast<std::uint8_t>(two(l.mil) << 6 | two(l.red_stop) << 4 |
                                        two(l.amber_warning) << 2 | two(l.protect)));
  d.push_back(0xFF);  // flash: unavailable / do not flash
  const Dtc none{};
  const std::span<const Dtc> list = dtcs.empty() ? std::span<const Dtc>(&none, 1) : dtcs;
  for (const Dtc& dtc : list) {
    d.push_back(static_cast<std::uint8_t>(dtc.spn & 0xFF));
    d.push_back(static_cast<std::uint8_t>((dtc.spn >> 8) & 0xFF));
    d.push_back(fmi_byte(dtc));
    d.push_back(oc_byte(dtc));  // conversion method bit 8 = 0 (J1939-73 version 4)
  }
  if (list.size() == 1) d.insert(d.end(), {0xFF, 0xFF});
  return d;
}

std::optional<Dm1> decode_dm1(std::span<const std::uint8_t> d) {
  std::size_t count;
  if (d.size() == 8)
    count = 1;
  else if (d.size() >= 10 && (d.size() - 2) % 4 == 0)
    count = (d.size() - 2) / 4;
  else
    return std::nullopt;
  Dm1 m;
  m.lamps = {static_cast<std::uint8_t>(d[0] >> 6), static_cast<std::uint8_t>((d[0] >> 4) & 3),
             static_cast<std::uint8_t>((d[0] >> 2) & 3), static_cast<std::uint8_t>(d[0] & 3)};
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t at = 2 + 4 * i;
    if (d[at + 3] & 0x80) return std::nullopt;  // an older SPN conversion method
    Dtc dtc;
    dtc.spn = static_cast<std::uint32_t>(d[at]) | static_cast<std::uint32_t>(d[at + 1]) << 8 |
              static_cast<std::uint32_t>(d[at + 2] & 0xE0) << 11;
    dtc.fmi = d[at + 2] & 0x1F;
    dtc.occurrence = d[at + 3] & 0x7F;
    if (count == 1 && dtc.spn == 0 && dtc.fmi == 0) break;  // no active DTC
    m.dtcs.push_back(dtc);
  }
  return m;
}

Dm1 device_dm1(const DeviceDiagnostics& g) {
  Dm1 m;
  if (g.pitch_alarm) m.dtcs.push_back({kSpnPitchAlarm, kFmiAlarm, g.pitch_count});
  if (g.roll_alarm) m.dtcs.push_back({kSpnRollAlarm, kFmiAlarm, g.roll_count});
  if (g.sensor_no_data) m.dtcs.push_back({kSpnSensorFault, kFmiSensorNoData, g.sensor_count});
  if (g.sensor_implausible)
    m.dtcs.push_back({kSpnSensorFault, kFmiSensorImplausible, g.sensor_count});
  m.lamps.amber_warning = m.dtcs.empty() ? kLampOff : kLampOn;
  return m;
}

std::array<std::uint8_t, 3> encode_request(std::uint32_t pgn) {
  std::array<std::uint8_t, 3> d{};
  put_le(d, 0, 3, pgn & kPgnMax);
  return d;
}

std::optional<std::uint32_t> decode_request(std::span<const std::uint8_t> d) {
  if (d.size() != 3) return std::nullopt;
  const std::uint32_t pgn = get_le(d, 0, 3);
  if (pgn > kPgnMax) return std::nullopt;
  return pgn;
}

std::array<std::uint8_t, 8> encode_acknowledgement(const Acknowledgement& a) {
  std::array<std::uint8_t, 8> d{};
  d[0] = static_cast<std::uint8_t>(a.control);
  d[1] = a.group_function;
  d[2] = 0xFF;
  d[3] = 0xFF;
  d[4] = a.address;
  put_le(d, 5, 3, a.pgn & kPgnMax);
  return d;
}

std::array<std::uint8_t, 8> encode_nack(std::uint32_t pgn, std::uint8_t requester_address) {
  return encode_acknowledgement({AckControl::nack, 0xFF, requester_address, pgn});
}

std::array<std::uint8_t, 8> encode_ack(std::uint32_t pgn, std::uint8_t requester_address) {
  return encode_acknowledgement({AckControl::ack, 0xFF, requester_address, pgn});
}

std::optional<Acknowledgement> decode_acknowledgement(std::span<const std::uint8_t> d) {
  if (d.size() != 8 || d[0] > static_cast<std::uint8_t>(AckControl::cannot_respond))
    return std::nullopt;
  const std::uint32_t pgn = get_le(d, 5, 3);
  if (pgn > kPgnMax) return std::nullopt;
  return Acknowledgement{static_cast<AckControl>(d[0]), d[1], d[4], pgn};
}

bool answers_request(std::uint32_t pgn) {
  switch (pgn) {
    case kPgnSsi2:
    case kPgnSsi:
    case kPgnDm1:
    case kPgnAddressClaimed:
    case kPgnSoftwareId:
    case kPgnComponentId:
      return true;
    default:
      return false;
  }
}

RequestAnswer answer_request(std::uint32_t pgn, bool to_global) {
  if (answers_request(pgn)) return RequestAnswer::send;
  return to_global ? RequestAnswer::ignore : RequestAnswer::nack;
}

std::vector<std::uint8_t> encode_software_id(std::span<const std::string> fields) {
  std::vector<std::uint8_t> d;
  const std::size_t n = fields.size() > 255 ? 255 : fields.size();
  d.push_back(static_cast<std::uint8_t>(n));
  for (std::size_t i = 0; i < n; ++i) {
    for (const char c : sanitize(fields[i])) d.push_back(static_cast<std::uint8_t>(c));
    d.push_back('*');
  }
  return padded(std::move(d));
}

std::vector<std::uint8_t> encode_component_id(std::string_view make, std::string_view model,
                                              std::string_view serial, std::string_view unit) {
  std::vector<std::uint8_t> d;
  for (const std::string_view f : {make, model, serial, unit}) {
    for (const char c : sanitize(f)) d.push_back(static_cast<std::uint8_t>(c));
    d.push_back('*');
  }
  return padded(std::move(d));
}

std::optional<std::vector<std::string>> decode_software_id(std::span<const std::uint8_t> d) {
  if (d.empty()) return std::nullopt;
  auto fields = star_fields(d, 1);
  if (!fields || fields->size() != d[0]) return std::nullopt;
  return fields;
}

std::optional<std::array<std::string, 4>> decode_component_id(std::span<const std::uint8_t> d) {
  auto fields = star_fields(d, 0);
  if (!fields || fields->size() != 4) return std::nullopt;
  return std::array<std::string, 4>{(*fields)[0], (*fields)[1], (*fields)[2], (*fields)[3]};
}

}  // namespace inclino::protocol::j1939
