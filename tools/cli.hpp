// Shared pieces of the safehull command line: the subcommand registry, argument parsing,
// JSON output and progress display. Each subcommand lives in its own cmd_*.cpp and registers
// itself with SAFEHULL_COMMAND.
#pragma once

#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace safehull::cli {

/// Parsed arguments of one subcommand: positionals in order, options by name ("--vertices").
class Args {
 public:
  /// `valued` lists options that take a value, `flags` those that do not; anything else is an
  /// error. Repeated valued options keep every value in order.
  Args(int argc, char** argv, const std::vector<std::string>& valued,
       const std::vector<std::string>& flags);

  const std::vector<std::string>& positional() const { return positional_; }
  bool has(const std::string& name) const { return values_.count(name) != 0; }
  bool flag(const std::string& name) const { return has(name); }
  std::string get(const std::string& name, const std::string& fallback = "") const;
  const std::vector<std::string>& all(const std::string& name) const;
  double get_double(const std::string& name, double fallback) const;
  long get_int(const std::string& name, long fallback) const;

 private:
  std::vector<std::string> positional_;
  std::map<std::string, std::vector<std::string>> values_;
};

/// A length option: "0.01" in mesh units or "1.5%" of `diagonal`. Throws on a malformed value.
double parse_length(const std::string& option, const std::string& text, double diagonal);

/// Thrown for a malformed command line; main prints it with the usage and exits 2.
struct UsageError {
  std::string message;
};

struct Command {
  const char* name;
  const char* usage;                  ///< one line: arguments and options
  const char* summary;                ///< one line: what it does
  int (*run)(int argc, char** argv);  ///< argv[0] is the subcommand name
  const char* help = nullptr;         ///< `safehull NAME --help`: the options, one per line
};

bool register_command(const Command& command);
const std::map<std::string, Command>& commands();

#define SAFEHULL_COMMAND(var, ...) \
  static const bool var = ::safehull::cli::register_command(::safehull::cli::Command{__VA_ARGS__})

/// A minimal deterministic JSON writer (keys in insertion order, fixed number formatting).
class Json {
 public:
  Json& begin_object(const std::string& key = "");
  Json& end_object();
  Json& begin_array(const std::string& key = "");
  Json& end_array();
  Json& value(const std::string& key, double v);
  Json& value(const std::string& key, long long v);
  Json& value(const std::string& key, std::size_t v) { return value(key, (long long)v); }
  Json& value(const std::string& key, int v) { return value(key, (long long)v); }
  Json& value(const std::string& key, bool v);
  Json& value(const std::string& key, const std::string& v);
  Json& value(const std::string& key, const char* v) { return value(key, std::string(v)); }
  const std::string& str() const { return out_; }

 private:
  void prefix(const std::string& key);
  std::string out_;
  std::vector<bool> first_;
};
/// The body of a JSON string for the bytes `s` (every JSON text the CLI writes goes through it):
/// quote, backslash and control characters escaped, well-formed UTF-8 passed through, and each
/// byte that is not part of well-formed UTF-8 replaced by \ufffd, so the output is valid UTF-8.
std::string json_escape(const std::string& s);

/// Progress on stderr when it is a terminal and not quiet: "label [=====   ] 12/40".
class Progress {
 public:
  Progress(std::string label, std::size_t total, bool quiet);
  ~Progress();
  void update(std::size_t done);
  void finish();

 private:
  std::string label_;
  std::size_t total_;
  bool enabled_;
  int last_percent_ = -1;
};

}  // namespace safehull::cli
