// `decode --stats`: frames and wire bits per stream and for the whole log (gateway/decode/decode.hpp),
//   frames/s = frames / T,  bit/s = sum of frame bits / T,  load % = 100 * bit/s / bit rate,
// T the log's span (last minus first frame time); frame bits from protocol/bus_load.hpp, with
// worst-case stuffing and without.
#include <fmt/format.h>

#include <iterator>

#include "gateway/decode/decode.hpp"

namespace inclino::gateway {

namespace P = protocol;

void LogStats::add(const P::CanFrame& f, std::int64_t time_us) {
  if (total_.frames == 0) first_us_ = last_us_ = time_us;
  if (time_us < first_us_) first_us_ = time_us;
  if (time_us > last_us_) last_us_ = time_us;
  total_.frames++;
  const int bytes = f.rtr ? 0 : f.dlc;
  total_.bits_worst +=
      static_cast<std::uint64_t>(P::can_frame_bits(f.extended, bytes, P::Stuffing::kWorstCase));
  total_.bits_nominal +=
      static_cast<std::uint64_t>(P::can_frame_bits(f.extended, bytes, P::Stuffing::kNone));
}

void LogStats::add_stream(FrameKind kind, int address, const P::CanFrame& f) {
  Count& c = streams_[static_cast<int>(kind)][address & 0xFF];
  const int bytes = f.rtr ? 0 : f.dlc;
  c.frames++;
  c.bits_worst +=
      static_cast<std::uint64_t>(P::can_frame_bits(f.extended, bytes, P::Stuffing::kWorstCase));
  c.bits_nominal +=
      static_cast<std::uint64_t>(P::can_frame_bits(f.extended, bytes, P::Stuffing::kNone));
}

LogStats::Count LogStats::other() const {
  Count c = total_;
  for (const auto& kind : streams_)
    for (const auto& s : kind) {
      c.frames -= s.frames;
      c.bits_worst -= s.bits_worst;
      c.bits_nominal -= s.bits_nominal;
    }
  return c;
}

std::uint32_t pgn_of(FrameKind kind) {
  switch (kind) {
    case FrameKind::kSsi2:
      return P::j1939::kPgnSsi2;
    case FrameKind::kSsi:
      return P::j1939::kPgnSsi;
    case FrameKind::kDm1:
      return P::j1939::kPgnDm1;
    default:
      return 0;
  }
}

namespace {

bool protected_kind(FrameKind kind) {
  return kind == FrameKind::kTilt || kind == FrameKind::kRaw || kind == FrameKind::kAlarm;
}

// A count per second over span_us (> 0).
double per_s(std::uint64_t n, std::int64_t span_us) {
  return static_cast<double>(n) * 1e6 / static_cast<double>(span_us);
}

// Calls f(kind, address) for every stream with a frame, in kind then address order.
template <typename F>
void for_each_stream(const LogStats& stats, F f) {
  for (int k = 0; k < kFrameKinds; ++k)
    for (int a = 0; a < 256; ++a)
      if (stats.stream(static_cast<FrameKind>(k), a).frames > 0) f(static_cast<FrameKind>(k), a);
}

// Text: "  100.000" or "        -" when the log has no span.
void text_rate(std::string& out, std::uint64_t n, std::int64_t span_us, int width, int decimals) {
  if (span_us > 0)
    fmt::format_to(std::back_inserter(out), " {:>{}.{}f}", per_s(n, span_us), width, decimals);
  else
    fmt::format_to(std::back_inserter(out), " {:>{}}", "-", width);
}

void text_row(std::string& out, std::string_view name, const LogStats::Count& c,
              std::int64_t span_us) {
  fmt::format_to(std::back_inserter(out), "  {:<22} {:>9}", name, c.frames);
  text_rate(out, c.frames, span_us, 10, 3);
  text_rate(out, c.bits_worst, span_us, 12, 1);
  text_rate(out, c.bits_nominal, span_us, 13, 1);
}

// JSON: ,"name":123.456 or ,"name":null when the log has no span.
void json_rate(std::string& out, std::string_view name, std::uint64_t n, std::int64_t span_us,
               int decimals) {
  if (span_us > 0)
    fmt::format_to(std::back_inserter(out), ",\"{}\":{:.{}f}", name, per_s(n, span_us), decimals);
  else
    fmt::format_to(std::back_inserter(out), ",\"{}\":null", name);
}

void json_count(std::string& out, const LogStats::Count& c, std::int64_t span_us) {
  fmt::format_to(std::back_inserter(out), "\"frames\":{}", c.frames);
  json_rate(out, "frames_per_s", c.frames, span_us, 3);
  json_rate(out, "bits_per_s_worst", c.bits_worst, span_us, 1);
  json_rate(out, "bits_per_s_nominal", c.bits_nominal, span_us, 1);
}

}  // namespace

void append_stats_text(std::string& out, const LogStats& stats, const LogDecoder& decoder) {
  auto it = std::back_inserter(out);
  const auto span = stats.span_us();
  const auto& t = stats.total();
  fmt::format_to(it, "log: {} frames over {:.6f} s\n", t.frames, static_cast<double>(span) / 1e6);
  fmt::format_to(it, "bus load (frames of every id; worst-case stuffing / none):\n");
  for (const int rate : kStatsBitRates) {
    if (span > 0)
      fmt::format_to(it, "  {:>4} kbit/s {:>8.3f} % / {:>8.3f} %\n", rate / 1000,
                     P::load_percent(per_s(t.bits_worst, span), rate),
                     P::load_percent(per_s(t.bits_nominal, span), rate));
    else
      fmt::format_to(it, "  {:>4} kbit/s        - % /        - %\n", rate / 1000);
  }
  fmt::format_to(it, "  {:<22} {:>9} {:>10} {:>12} {:>13}  e2e\n", "stream", "frames", "frames/s",
                 "bit/s worst", "bit/s nominal");
  text_row(out, "all", t, span);
  out += '\n';
  for_each_stream(stats, [&](FrameKind kind, int a) {
    const std::string name =
        is_j1939(kind) ? fmt::format("sa {:>3} {} (PGN {})", a, to_string(kind), pgn_of(kind))
                       : fmt::format("node {:>3} {}", a, to_string(kind));
    text_row(out, name, stats.stream(kind, a), span);
    const auto& e = decoder.stats(kind, a);
    if (protected_kind(kind))
      fmt::format_to(it, "  ok {}, lost {} in {} gaps, repeated {}, crc {}", e.ok, e.lost_frames,
                     e.gaps, e.repeated, e.crc);
    if (e.malformed > 0) fmt::format_to(it, ", malformed {}", e.malformed);
    if (e.refused > 0) fmt::format_to(it, ", refused {}", e.refused);
    out += '\n';
  });
  text_row(out, "other (not inclino)", stats.other(), span);
  out += '\n';
}

void append_stats_json(std::string& out, const LogStats& stats, const LogDecoder& decoder) {
  auto it = std::back_inserter(out);
  const auto span = stats.span_us();
  const auto& t = stats.total();
  fmt::format_to(it, "{{\"type\":\"stats\",\"span_s\":{:.6f},", static_cast<double>(span) / 1e6);
  json_count(out, t, span);
  out += ",\"bus_load_percent\":[";
  bool first = true;
  for (const int rate : kStatsBitRates) {
    fmt::format_to(it, "{}{{\"bit_rate\":{}", first ? "" : ",", rate);
    first = false;
    if (span > 0)
      fmt::format_to(it, ",\"worst\":{:.3f},\"nominal\":{:.3f}}}",
                     P::load_percent(per_s(t.bits_worst, span), rate),
                     P::load_percent(per_s(t.bits_nominal, span), rate));
    else
      out += ",\"worst\":null,\"nominal\":null}";
  }
  out += "],\"streams\":[";
  first = true;
  for_each_stream(stats, [&](FrameKind kind, int a) {
    out += first ? "{" : ",{";
    first = false;
    if (is_j1939(kind))
      fmt::format_to(it, "\"sa\":{},\"pgn\":{},", a, pgn_of(kind));
    else
      fmt::format_to(it, "\"node\":{},", a);
    fmt::format_to(it, "\"frame\":\"{}\",", to_string(kind));
    json_count(out, stats.stream(kind, a), span);
    const auto& e = decoder.stats(kind, a);
    if (protected_kind(kind))
      fmt::format_to(it, ",\"ok\":{},\"lost\":{},\"gaps\":{},\"repeated\":{},\"crc\":{}", e.ok,
                     e.lost_frames, e.gaps, e.repeated, e.crc);
    fmt::format_to(it, ",\"malformed\":{},\"refused\":{}}}", e.malformed, e.refused);
  });
  out += "],\"other\":{";
  json_count(out, stats.other(), span);
  out += "}}\n";
}

}  // namespace inclino::gateway
