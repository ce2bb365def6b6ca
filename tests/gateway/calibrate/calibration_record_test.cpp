// The traceability record's values (gateway/calibrate/calibration_record.hpp), worked out by hand in the
// OD's units: 0.01 degC, 0.001 mg, texts of at most 32 visible characters.
#include "gateway/calibrate/calibration_record.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace inclino::gateway {
namespace {

TEST(CalibrationRecord, ValuesAreInTheOdUnits) {
  const auto r =
      make_record(25.004, 0.0123, 0.0456, 0xCAFEBABE, "inclino-gateway 0.2.0", "EOL-3", "jdoe");
  EXPECT_EQ(r.temperature_cdegc, 2500);  // 2500.4 -> 2500
  EXPECT_EQ(r.residual_rms_ug, 12);      // 12.3 ug
  EXPECT_EQ(r.residual_max_ug, 46);      // 45.6 ug
  EXPECT_EQ(r.capture_crc, 0xCAFEBABEu);
  EXPECT_EQ(r.gateway_version, "inclino-gateway 0.2.0");
  const auto j = record_json(r);
  EXPECT_EQ(j["temperature_cdegc"], 2500);
  EXPECT_EQ(j["capture_crc"], "0xCAFEBABE");
  EXPECT_EQ(j["station"], "EOL-3");
  EXPECT_EQ(j["operator"], "jdoe");
  EXPECT_EQ(make_record(-12.3, 0, 0, 0, "", "", "").temperature_cdegc, -1230);
}

// No temperature: -32768 on the device, null in result.json. Residuals of 65.535 mg or more
// (or not a number) read 65535.
TEST(CalibrationRecord, MissingAndOversizedValuesHaveTheirMarkers) {
  const auto r = make_record(std::nullopt, 70.0, std::numeric_limits<double>::quiet_NaN(), 0,
                             std::string(40, 'v'), "", "");
  EXPECT_EQ(r.temperature_cdegc, -32768);
  EXPECT_EQ(r.residual_rms_ug, 65535);
  EXPECT_EQ(r.residual_max_ug, 65535);
  EXPECT_EQ(r.gateway_version, std::string(32, 'v'));  // cut to the OD entry's length
  EXPECT_TRUE(record_json(r)["temperature_cdegc"].is_null());
  EXPECT_EQ(make_record(20, 65.5344, 65.5355, 0, "", "", "").residual_rms_ug, 65534);
  EXPECT_EQ(make_record(20, 65.5344, 65.5355, 0, "", "", "").residual_max_ug, 65535);
}

TEST(CalibrationRecord, LargestResidualIsOverEveryAxisAndFace) {
  std::vector<PositionResidual> rows(2);
  rows[0].after_mg = {0.1, -0.3, 0.2};
  rows[0].before_mg = {9, 9, 9};  // the old parameters' residuals do not count
  rows[1].after_mg = {-0.05, 0, 0.25};
  EXPECT_DOUBLE_EQ(largest_residual_mg(rows), 0.3);
  EXPECT_DOUBLE_EQ(largest_residual_mg({}), 0.0);
}

TEST(CalibrationRecord, TextsAreRefusedWithTheReason) {
  EXPECT_EQ(record_text_error("--station", ""), "");
  EXPECT_EQ(record_text_error("--station", std::string(32, 's')), "");
  EXPECT_EQ(record_text_error("--station", std::string(33, 's')),
            "--station: 33 bytes, at most 32 (the device's 0x2101 record)");
  EXPECT_EQ(record_text_error("--operator", "J\xC3\xBCrgen"),
            "--operator: only ASCII letters, digits, spaces and punctuation (0x20..0x7E)");
  // The defaults are valid record texts whatever this machine is called.
  EXPECT_EQ(record_text_error("--station", default_station()), "");
  EXPECT_EQ(record_text_error("--operator", default_operator()), "");
}

}  // namespace
}  // namespace inclino::gateway
