// days_from_civil's inverse (H. Hinnant, "chrono-Compatible Low-Level Date Algorithms"):
//   z = days + 719468 (days since 0000-03-01), era = floor(z / 146097), doe = z - 146097 era,
//   yoe = (doe - doe/1460 + doe/36524 - doe/146096) / 365, doy = doe - (365 yoe + yoe/4 - yoe/100),
//   mp = (5 doy + 2) / 153, day = doy - (153 mp + 2)/5 + 1, month = mp < 10 ? mp + 3 : mp - 9.
#include "protocol/utc_time.hpp"

#include <cstdio>

namespace inclino::protocol {

std::string iso8601_utc(std::int64_t unix_s) {
  // Floor division: the seconds of the day stay in 0..86399 before 1970 too.
  std::int64_t days = unix_s >= 0 ? unix_s / 86400 : -((-unix_s + 86399) / 86400);
  const std::int64_t sod = unix_s - days * 86400;
  days += 719468;
  const std::int64_t era = (days >= 0 ? days : days - 146096) / 146097;
  const std::int64_t doe = days - era * 146097;
  const std::int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const std::int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const std::int64_t mp = (5 * doy + 2) / 153;
  const std::int64_t day = doy - (153 * mp + 2) / 5 + 1;
  const std::int64_t month = mp < 10 ? mp + 3 : mp - 9;
  const std::int64_t year = yoe + era * 400 + (month <= 2 ? 1 : 0);
  // Month 1..12, day 1..31, the time of day 0..86399 s: unsigned, so that the format's widths hold.
  const auto u = [](std::int64_t v) { return static_cast<unsigned>(v); };
  char text[80];
  std::snprintf(text, sizeof text, "%04lld-%02u-%02uT%02u:%02u:%02u", static_cast<long long>(year),
                u(month) % 100, u(day) % 100, u(sod / 3600) % 100, u(sod / 60 % 60) % 100,
                u(sod % 60) % 100);
  return text;
}

}  // namespace inclino::protocol
