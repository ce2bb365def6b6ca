#include "protocol/candump.hpp"

#include <charconv>
#include <cstdio>

namespace inclino::protocol {

namespace {

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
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
  if (text.size() < 4 || text.front() != '(') return std::nullopt;
  const auto close = text.find(')');
  const auto dot = text.find('.');
  if (close == std::string_view::npos || dot == std::string_view::npos || dot > close)
    return std::nullopt;
  long long secs = 0;
  long long frac = 0;
  const auto sec_text = text.substr(1, dot - 1);
  const auto frac_text = text.substr(dot + 1, close - dot - 1);
  if (frac_text.size() != 6 || sec_text.empty()) return std::nullopt;
  // Digits only (no sign: candump never writes a negative time), every character used, and
  // seconds small enough that the microseconds fit an int64 (found by fuzz_candump: "-1.5"
  // printed back as "0.-500000", and 8.9e15 s overflowing).
  auto digits = [](std::string_view t, long long& v) {
    if (t.empty() || t.front() < '0' || t.front() > '9') return false;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
    return r.ec == std::errc{} && r.ptr == t.data() + t.size();
  };
  constexpr long long kMaxSeconds = 9'000'000'000'000;  // < INT64_MAX / 1e6
  if (!digits(sec_text, secs) || !digits(frac_text, frac) || secs > kMaxSeconds)
    return std::nullopt;
  line.time_us = secs * 1000000 + frac;
  auto rest = text.substr(close + 1);
  if (rest.empty() || rest.front() != ' ') return std::nullopt;
  rest.remove_prefix(1);
  const auto space = rest.find(' ');
  if (space == std::string_view::npos || space == 0) return std::nullopt;
  line.iface = rest.substr(0, space);
  rest = rest.substr(space + 1);
  const auto hash = rest.find('#');
  if (hash != 3 && hash != 8) return std::nullopt;
  std::uint32_t id = 0;
  for (std::size_t i = 0; i < hash; ++i) {
    const int v = hex_value(rest[i]);
    if (v < 0) return std::nullopt;
    id = (id << 4) | static_cast<std::uint32_t>(v);
  }
  line.frame.extended = hash == 8;
  if ((line.frame.extended && id > 0x1FFFFFFFu) || (!line.frame.extended && id > 0x7FFu))
    return std::nullopt;
  line.frame.id = id;
  auto data = rest.substr(hash + 1);
  if (!data.empty() && (data.front() == 'R' || data.front() == 'r')) {
    line.frame.rtr = true;
    return line;
  }
  if (data.size() % 2 != 0 || data.size() > 16) return std::nullopt;
  line.frame.dlc = static_cast<std::uint8_t>(data.size() / 2);
  for (std::size_t i = 0; i < line.frame.dlc; ++i) {
    const int hi = hex_value(data[2 * i]);
    const int lo = hex_value(data[2 * i + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    line.frame.data[i] = static_cast<std::uint8_t>((hi << 4) | lo);
  }
  return line;
}

}  // namespace inclino::protocol
