#include "protocol/candump.hpp"

#include <cstdio>
#include <cstring>

#include "protocol/hex.hpp"

namespace inclino::protocol {

namespace {

constexpr std::int64_t kMaxSeconds = 9'000'000'000'000;  // < INT64_MAX / 1e6

// Parses "(SECS.USECS) IFACE ID#" and the data (at most 8 bytes) or the remote frame's 'R' from
// p on, never past `end`, as parse_candump describes; in a buffer of lines (Line) the interface
// stops at a newline too. The end of what it parsed (after the data, or after the 'R'), or
// nullptr. Everything after is the caller's to check.
template <bool Line>
const char* parse_fields(const char* p, const char* const end, std::int64_t& time_us,
                         std::string_view& iface, CanFrame& f) {
  if (end - p < 16 || *p++ != '(') return nullptr;
  std::int64_t secs = 0;
  const char* const secs_begin = p;
  // Twelve digits stay below kMaxSeconds; beyond them each digit is checked (before an int64
  // could overflow).
  const char* const unchecked_end = end - p > 12 ? p + 12 : end;
  while (p < unchecked_end && *p >= '0' && *p <= '9') secs = secs * 10 + (*p++ - '0');
  while (p < end && *p >= '0' && *p <= '9') {
    secs = secs * 10 + (*p++ - '0');
    if (secs > kMaxSeconds) return nullptr;
  }
  if (p == secs_begin || end - p < 8 || *p++ != '.') return nullptr;
  std::int64_t usecs = 0;
  for (int i = 0; i < 6; ++i, ++p) {
    if (*p < '0' || *p > '9') return nullptr;
    usecs = usecs * 10 + (*p - '0');
  }
  if (*p++ != ')' || p == end || *p++ != ' ') return nullptr;
  const char* const iface_begin = p;
  while (p < end && *p != ' ' && (!Line || *p != '\n')) ++p;
  if (p == iface_begin || p == end || *p != ' ') return nullptr;
  iface = std::string_view(iface_begin, static_cast<std::size_t>(p - iface_begin));
  ++p;
  std::uint32_t id = 0;
  const char* const id_begin = p;
  for (int v; p < end && (v = hex_digit_value(*p)) >= 0; ++p)
    id = (id << 4) | static_cast<std::uint32_t>(v);
  const auto id_digits = p - id_begin;
  if (p == end || *p++ != '#' || (id_digits != 3 && id_digits != 8)) return nullptr;
  const bool extended = id_digits == 8;
  if (id > (extended ? 0x1FFFFFFFu : 0x7FFu)) return nullptr;
  f.id = id;
  f.extended = extended;
  f.data = {};
  time_us = secs * 1000000 + usecs;
  std::uint8_t dlc = 0;
  for (; dlc < 8 && end - p >= 2; ++dlc, p += 2) {
    const int hi = hex_digit_value(p[0]), lo = hex_digit_value(p[1]);
    if ((hi | lo) < 0) break;
    f.data[dlc] = static_cast<std::uint8_t>((hi << 4) | lo);
  }
  f.dlc = dlc;
  // A remote frame: 'R' where the data would start ('R' is no hex digit, so no byte was read).
  f.rtr = dlc == 0 && p < end && (*p == 'R' || *p == 'r');
  return f.rtr ? p + 1 : p;
}

}  // namespace

std::string format_candump(const CandumpLine& line) {
  char head[64];
  const auto secs = line.time_us / 1000000;
  const auto usecs = line.time_us % 1000000;
  std::snprintf(head, sizeof head, "(%lld.%06lld) ", static_cast<long long>(secs),
                static_cast<long long>(usecs));
  std::string out = head;
  out += line.iface;
  char id[16];
  if (line.frame.extended) {
    std::snprintf(id, sizeof id, " %08X#", static_cast<unsigned>(line.frame.id & 0x1FFFFFFFu));
  } else {
    std::snprintf(id, sizeof id, " %03X#", static_cast<unsigned>(line.frame.id & 0x7FFu));
  }
  out += id;
  if (line.frame.rtr) {
    out += 'R';
    return out;
  }
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (std::uint8_t i = 0; i < line.frame.dlc && i < 8; ++i) {
    out += kHex[line.frame.data[i] >> 4];
    out += kHex[line.frame.data[i] & 0xF];
  }
  return out;
}

std::optional<CandumpLine> parse_candump(std::string_view text) {
  const auto view = parse_candump_view(text);
  if (!view) return std::nullopt;
  return CandumpLine{view->time_us, std::string(view->iface), view->frame};
}

std::optional<CandumpView> parse_candump_view(std::string_view text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' '))
    text.remove_suffix(1);
  CandumpView line;
  const char* const end = text.data() + text.size();
  const char* const q = parse_fields<false>(text.data(), end, line.time_us, line.iface, line.frame);
  // A remote frame's line may go on after the 'R'; a data frame's ends with its data.
  if (q == nullptr || (!line.frame.rtr && q != end)) return std::nullopt;
  return line;
}

const char* parse_candump_line(const char* p, const char* end, std::int64_t& time_us,
                               std::string_view& iface, CanFrame& frame) {
  const char* q = parse_fields<true>(p, end, time_us, iface, frame);
  if (q == nullptr) return nullptr;
  if (q < end && *q == '\n') return q;  // the common line: its newline right after the data
  if (frame.rtr)
    return static_cast<const char*>(std::memchr(q, '\n', static_cast<std::size_t>(end - q)));
  while (q < end && (*q == '\r' || *q == ' ')) ++q;
  return q < end && *q == '\n' ? q : nullptr;
}

}  // namespace inclino::protocol
