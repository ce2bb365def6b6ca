#include "protocol/dbc_text.hpp"

namespace inclino::protocol {

namespace {

// The text inside a DBC string: '"' cannot be escaped there, so it becomes '\''.
std::string quote(std::string_view text) {
  std::string out;
  for (const char c : text) out += (c == '"') ? '\'' : c;
  return out;
}

}  // namespace

DbcText::DbcText(std::string_view version, std::initializer_list<const char*> symbols) {
  line("VERSION \"" + std::string(version) + "\"");
  line("");
  line("");
  line("NS_ :");
  for (const char* symbol : symbols) line(std::string("\t") + symbol);
  line("");
  line("BS_:");
  line("");
  line("BU_: Inclino Gateway");
  line("");
  line("");
}

void DbcText::line(std::string_view text) {
  out_ += text;
  out_ += '\n';
}

void DbcText::message(std::uint32_t id, std::string_view name, int dlc,
                      std::string_view transmitter) {
  line("BO_ " + std::to_string(id) + " " + std::string(name) + ": " + std::to_string(dlc) + " " +
       std::string(transmitter));
}

void DbcText::signal(std::string_view name, std::string_view mux, int start_bit, int size_bits,
                     bool is_signed, std::string_view factor, std::string_view offset,
                     std::string_view min, std::string_view max, std::string_view unit,
                     std::string_view receiver) {
  std::string s = " SG_ ";
  s += name;
  s += ' ';
  if (!mux.empty()) {
    s += mux;
    s += ' ';
  }
  s += ": " + std::to_string(start_bit) + "|" + std::to_string(size_bits) + "@1" +
       (is_signed ? "-" : "+") + " (";
  s += factor;
  s += ',';
  s += offset;
  s += ") [";
  s += min;
  s += '|';
  s += max;
  s += "] \"";
  s += unit;
  s += "\" ";
  s += receiver;
  line(s);
}

void DbcText::comment(std::string_view object, std::string_view text) {
  std::string s = "CM_ ";
  if (!object.empty()) {
    s += object;
    s += ' ';
  }
  comments_.push_back(s + "\"" + quote(text) + "\";");
}

void DbcText::message_comment(std::uint32_t id, std::string_view text) {
  comment("BO_ " + std::to_string(id), text);
}

void DbcText::signal_comment(std::uint32_t id, std::string_view signal, std::string_view text) {
  comment("SG_ " + std::to_string(id) + " " + std::string(signal), text);
}

void DbcText::attribute(std::string text) {
  attrs_.push_back(std::move(text));
}

void DbcText::values(std::uint32_t id, std::string_view signal, const Values& table) {
  if (table.empty()) return;
  std::string s = "VAL_ " + std::to_string(id) + " " + std::string(signal);
  for (const auto& [v, text] : table) {
    // Appended piecewise: GCC 12 at -O3 warns (-Wrestrict) on "literal" + std::string&&.
    s += ' ';
    s += std::to_string(v);
    s += " \"" + quote(text) + "\"";
  }
  vals_.push_back(s + " ;");
}

void DbcText::float_signal(std::uint32_t id, std::string_view signal) {
  valtypes_.push_back("SIG_VALTYPE_ " + std::to_string(id) + " " + std::string(signal) + " : 1;");
}

void DbcText::multiplexed(std::uint32_t id, std::string_view signal, std::string_view multiplexer,
                          const std::vector<std::pair<std::uint32_t, std::uint32_t>>& ranges) {
  std::string s = "SG_MUL_VAL_ " + std::to_string(id) + " " + std::string(signal) + " " +
                  std::string(multiplexer) + " ";
  for (std::size_t i = 0; i < ranges.size(); ++i)
    s += (i ? ", " : "") + std::to_string(ranges[i].first) + "-" + std::to_string(ranges[i].second);
  muls_.push_back(s + ";");
}

std::string DbcText::finish(std::initializer_list<std::string_view> definitions) && {
  line("");
  for (const auto& c : comments_) line(c);
  for (const auto d : definitions) line(d);
  for (const auto* part : {&attrs_, &vals_, &valtypes_, &muls_})
    for (const auto& l : *part) line(l);
  return std::move(out_);
}

}  // namespace inclino::protocol
