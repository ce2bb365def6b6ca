// The text of a DBC file, as both generators write it (dbc_writer.cpp for the CANopen node,
// j1939_dbc.cpp for the J1939 one):
//   VERSION "..."  NS_ : <symbols>  BS_:  BU_: Inclino Gateway
//   BO_ <id> <name>: <dlc> <transmitter>          one per message, each followed by
//    SG_ <name> [<mux> ]: <start>|<size>@1<+|-> (<factor>,<offset>) [<min>|<max>] "<unit>" <rx>
//   CM_ ...;                                       the comments, in the order given
//   <the caller's definitions>                     BA_DEF_, BA_DEF_DEF_ and the global BA_
//   BA_ ...;  VAL_ ...;  SIG_VALTYPE_ ...;  SG_MUL_VAL_ ...;
// Numbers are the caller's text (the two files write them differently); in comment and value
// texts a '"' becomes '\''.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace inclino::protocol {

class DbcText {
 public:
  // A value table: raw value, text.
  using Values = std::vector<std::pair<std::int64_t, std::string>>;

  // Starts the file: VERSION "<version>", NS_ with `symbols`, BS_, BU_: Inclino Gateway.
  DbcText(std::string_view version, std::initializer_list<const char*> symbols);

  // One line of the message section, as it is.
  void line(std::string_view text);
  // BO_ <id> <name>: <dlc> <transmitter>.
  void message(std::uint32_t id, std::string_view name, int dlc, std::string_view transmitter);
  // One SG_ line of the message begun last; `mux` empty for a plain signal.
  void signal(std::string_view name, std::string_view mux, int start_bit, int size_bits,
              bool is_signed, std::string_view factor, std::string_view offset,
              std::string_view min, std::string_view max, std::string_view unit,
              std::string_view receiver);
  // CM_ "<text>"; or CM_ <object> "<text>"; (object: "BU_ Inclino", "BO_ 385", ...).
  void comment(std::string_view object, std::string_view text);
  // CM_ BO_ <id> "<text>";
  void message_comment(std::uint32_t id, std::string_view text);
  // CM_ SG_ <id> <signal> "<text>";
  void signal_comment(std::uint32_t id, std::string_view signal, std::string_view text);
  // One BA_ line (the whole line, with its ';').
  void attribute(std::string text);
  // VAL_ <id> <signal> <value> "<text>" ... ;  (nothing for an empty table)
  void values(std::uint32_t id, std::string_view signal, const Values& table);
  // SIG_VALTYPE_ <id> <signal> : 1;  (an IEEE float signal)
  void float_signal(std::uint32_t id, std::string_view signal);
  // SG_MUL_VAL_ <id> <signal> <switch> lo-hi, ...;
  void multiplexed(std::uint32_t id, std::string_view signal, std::string_view multiplexer,
                   const std::vector<std::pair<std::uint32_t, std::uint32_t>>& ranges);

  // The file: the message section, a blank line, the comments, `definitions` (one line each),
  // the attributes, the value tables, the value types and the extended multiplexing.
  std::string finish(std::initializer_list<std::string_view> definitions) &&;

 private:
  std::string out_;
  std::vector<std::string> comments_, attrs_, vals_, valtypes_, muls_;
};

}  // namespace inclino::protocol
