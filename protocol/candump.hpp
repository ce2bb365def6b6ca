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

// Parses one log line; nullopt when it is not a well-formed classic CAN log line.
std::optional<CandumpLine> parse_candump(std::string_view text);
// Parses one log line as parse_candump does, without copying the interface name.
std::optional<CandumpView> parse_candump_view(std::string_view text);

}  // namespace inclino::protocol
