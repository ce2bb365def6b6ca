// protocol/utc_time.hpp: the expected texts are `date -u -d @SECONDS +%FT%T`.
#include "protocol/utc_time.hpp"

#include <gtest/gtest.h>

namespace inclino::protocol {
namespace {

TEST(UtcTime, Iso8601MatchesDateMinusU) {
  EXPECT_EQ(iso8601_utc(0), "1970-01-01T00:00:00");
  EXPECT_EQ(iso8601_utc(951782400), "2000-02-29T00:00:00");
  EXPECT_EQ(iso8601_utc(1709210096), "2024-02-29T12:34:56");
  EXPECT_EQ(iso8601_utc(1766000000), "2025-12-17T19:33:20");
  EXPECT_EQ(iso8601_utc(1798761600), "2027-01-01T00:00:00");
  EXPECT_EQ(iso8601_utc(1797496967), "2026-12-17T08:42:47");
  EXPECT_EQ(iso8601_utc(4102444800), "2100-01-01T00:00:00");
  EXPECT_EQ(iso8601_utc(4294967295), "2106-02-07T06:28:15");  // the last uint32 second
  EXPECT_EQ(iso8601_utc(253402300799), "9999-12-31T23:59:59");
}

TEST(UtcTime, BeforeTheEpochCountsBack) {
  EXPECT_EQ(iso8601_utc(-1), "1969-12-31T23:59:59");
  EXPECT_EQ(iso8601_utc(-86400), "1969-12-31T00:00:00");
  EXPECT_EQ(iso8601_utc(-62135596800), "0001-01-01T00:00:00");
}

}  // namespace
}  // namespace inclino::protocol
