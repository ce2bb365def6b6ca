// Calendar time as text: Unix seconds to the proleptic Gregorian UTC date and time of day.
#pragma once

#include <cstdint>
#include <string>

namespace inclino::protocol {

// "YYYY-MM-DDTHH:MM:SS" (ISO 8601, no zone suffix) for `unix_s` seconds since 1970-01-01 UTC;
// negative times are before 1970.
std::string iso8601_utc(std::int64_t unix_s);

}  // namespace inclino::protocol
