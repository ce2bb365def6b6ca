// The traceability record a calibration leaves on the device (0x2101:9..15, beside the
// certificate 0x2101:1..8) and in result.json's "record":
//
//   0x2101:9   temperature      INTEGER16   0.01 degC   the capture's mean temperature (0x2020:4);
//                                                       -32768 when the sensor has none
//   0x2101:10  residual RMS     UNSIGNED16  0.001 mg    RMS over every sample of |calibrated -
//                                                       expected| (noise included; solve.hpp)
//   0x2101:11  residual max     UNSIGNED16  0.001 mg    largest |residual| of one axis in one
//                                                       face's mean (what the fit leaves)
//   0x2101:12  capture CRC      UNSIGNED32              CRC-32 (zlib) of capture.log's bytes
//   0x2101:13  gateway version  VISIBLE_STRING          `inclino-gateway --version`
//   0x2101:14  station          VISIBLE_STRING          --station (default: the host name)
//   0x2101:15  operator         VISIBLE_STRING          --operator (default: the login name)
//
// The date is 0x2101:8 and the predicted accuracy 0x2101:1..3 (the certificate). Residuals of
// 65.535 mg or more read 65535. Texts hold at most 32 ISO 646 visible characters (0x20..0x7E).
// The gateway writes the record after the certificate and before the store; the session puts
// it back with the certificate when the calibration is not stored.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gateway/report/report.hpp"

namespace inclino::gateway {

// Bytes a record text may hold: the max length of its OD entry (0x2101:13..15, one length).
std::size_t record_text_max_bytes();
// 0x2101:9 when the sensor reports no temperature.
inline constexpr std::int16_t kNoTemperature = -32768;

struct CalibrationRecord {
  std::int16_t temperature_cdegc = kNoTemperature;
  std::uint16_t residual_rms_ug = 0;
  std::uint16_t residual_max_ug = 0;
  std::uint32_t capture_crc = 0;
  std::string gateway_version, station, operator_name;
};

// The record in the OD's units (rounded half away from zero; residuals saturate at 65535).
CalibrationRecord make_record(std::optional<double> temperature_c, double residual_rms_mg,
                              double residual_max_mg, std::uint32_t capture_crc,
                              std::string gateway_version, std::string station,
                              std::string operator_name);
// The largest |after_mg| of every axis at every face (the face means' residuals).
double largest_residual_mg(const std::vector<PositionResidual>& rows);
// result.json's "record".
nlohmann::json record_json(const CalibrationRecord& record);

// Why `text` cannot be a record text ("--station: 40 bytes, at most 32"), or "" when it can.
std::string record_text_error(std::string_view option, std::string_view text);
// --station's default: the host name, cut to record_text_max_bytes() ("" when unknown).
std::string default_station();
// --operator's default: the login name of the process's user, cut likewise ("" when unknown).
std::string default_operator();

}  // namespace inclino::gateway
