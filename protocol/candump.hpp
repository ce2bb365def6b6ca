// candump's log format, as written by `candump -L` and read by `canplayer` and `log2asc`:
//   (1700000000.123456) vcan0 181#A00F000000000047
//   (1700000000.123456) vcan0 12345678#DEAD      (29-bit id: 8 hex digits)
//   (1700000000.123456) vcan0 123#R              (remote frame)
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "protocol/can_frame.hpp"

namespace inclino::protocol {

struct CandumpLine {
  std::int64_t time_us = 0;  // microseconds since the Unix epoch
  std::string iface;
  CanFrame frame;
};

// Formats one log line (without the newline).
std::string format_candump(const CandumpLine& line);

// One log line as parse_candump_view gives it: the interface is a view into the parsed text.
struct CandumpView {
  std::int64_t time_us = 0;  // microseconds since the Unix epoch
  std::string_view iface;
  CanFrame frame;
};

// Parses one log line; nullopt when it is not a well-formed classic CAN log line. The grammar,
// after trailing '\n', '\r' and ' ' are dropped:
//   "(" SECS "." USECS ") " IFACE " " ID "#" (DATA | ("R" | "r") ANY)
// SECS one or more decimal digits worth at most 9,000,000,000,000 (so that the microseconds fit
// an int64), USECS six decimal digits, IFACE one or more characters other than ' ', ID three
// (11-bit, at most 7FF) or eight (29-bit, at most 1FFFFFFF) hex digits, DATA 0..8 bytes of two
// hex digits each.
std::optional<CandumpLine> parse_candump(std::string_view text);
// Parses one log line as parse_candump does, without copying the interface name.
std::optional<CandumpView> parse_candump_view(std::string_view text);
// Parses the line at p in a buffer ending at `end` as parse_candump_view parses it without its
// newline, into the three outputs (`iface` a view into the buffer): the address of the line's
// newline, or nullptr when the line is not well-formed or no newline follows it before `end`.
// No pass looks for the newline first (for remote frames aside). The outputs are unspecified on
// nullptr.
const char* parse_candump_line(const char* p, const char* end, std::int64_t& time_us,
                               std::string_view& iface, CanFrame& frame);

}  // namespace inclino::protocol
