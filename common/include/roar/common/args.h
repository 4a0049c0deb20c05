// A small command-line parser shared by every ROAR program: long options
// (--name VALUE, --name=VALUE, boolean --flag), positionals, generated --help,
// and errors as values naming the offending argument.
#pragma once

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace roar::cli {

// Exit codes shared by ROAR's programs.
inline constexpr int kExitOk = 0;
// Runtime failure (the work could not be done).
inline constexpr int kExitFailure = 1;
// The command line was wrong.
inline constexpr int kExitUsage = 2;
// What was asked about does not exist (e.g. an unknown object).
inline constexpr int kExitNotFound = 3;
// The server could not be reached or failed.
inline constexpr int kExitServer = 4;

// What Parse found besides the options it stored.
struct ParseResult {
  // True if --help or -h was given; the caller prints Help() and exits 0.
  bool help = false;
};

// Declarative parser: declare options bound to variables, then Parse. The
// current value of a bound variable is its default and is shown in --help.
class ArgParser {
 public:
  // `usage` is the synopsis after the program name, e.g. "[options] FILE".
  ArgParser(std::string program, std::string usage, std::string summary);

  // A boolean switch: present sets *out to true ("--no-NAME" sets false).
  ArgParser& Flag(const std::string& name, bool* out, const std::string& help);
  // Options taking a value; numbers are checked (range, trailing junk).
  ArgParser& Option(const std::string& name, std::string* out, const std::string& value_name,
                    const std::string& help);
  ArgParser& Option(const std::string& name, int* out, const std::string& value_name,
                    const std::string& help);
  ArgParser& Option(const std::string& name, int64_t* out, const std::string& value_name,
                    const std::string& help);
  ArgParser& Option(const std::string& name, double* out, const std::string& value_name,
                    const std::string& help);
  // Comma-separated list; repeating the option appends.
  ArgParser& Option(const std::string& name, std::vector<std::string>* out,
                    const std::string& value_name, const std::string& help);
  // A positional argument, in declaration order.
  ArgParser& Positional(const std::string& name, std::string* out, const std::string& help,
                        bool required = true);
  // Every further positional argument.
  ArgParser& Rest(const std::string& name, std::vector<std::string>* out, const std::string& help);
  // Extra text printed at the end of --help (e.g. a list of commands).
  ArgParser& Epilog(std::string text);

  // Declares --NAME FILE: a configuration file applied before the command
  // line, wherever --NAME appears in it, so that flags override the file.
  // The file holds `option = value` lines named like the long options
  // ("listen = 0.0.0.0:7700", "verbose = true"); blank lines and lines
  // starting with '#' are ignored; a value may be wrapped in double quotes
  // (to keep surrounding spaces); a list option on the command line replaces
  // the file's list.
  ArgParser& ConfigFile(const std::string& name, std::string* out, const std::string& help);
  // Options that belong on the command line only (e.g. --version): neither
  // accepted in nor written to a configuration file.
  ArgParser& CommandLineOnly(std::initializer_list<std::string> names);
  // Applies configuration text; `origin` names it in errors, which are
  // INVALID_ARGUMENT "ORIGIN:LINE: ...".
  absl::Status ApplyConfig(const std::string& text, const std::string& origin);
  // The current values of every option as a configuration file, each with
  // its help as a comment: before Parse, the documented defaults; after, the
  // effective configuration.
  std::string ConfigText() const;

  // Parses `args` (without the program name). Options may come before,
  // between or after positionals; "--" ends the options. Errors are
  // INVALID_ARGUMENT naming the argument.
  absl::StatusOr<ParseResult> Parse(std::span<const std::string> args);
  absl::StatusOr<ParseResult> Parse(int argc, char** argv);
  // Parse or exit, for a main() or a command: a wrong command line prints
  // "PREFIX: error" to stderr (PREFIX is `error_prefix`, else the program
  // name) and gives kExitUsage, --help prints Help() to stdout and gives
  // kExitOk; nothing is returned when the program should go on.
  std::optional<int> ParseOrExit(std::span<const std::string> args,
                                 std::string_view error_prefix = {});
  // The same for main()'s argv.
  std::optional<int> ParseMain(int argc, char** argv);

  // Whether `arg` is "--NAME" of a declared option that takes a value (the
  // next argument is then its value, not a positional).
  bool TakesValue(const std::string& arg) const;

  // The --help text.
  std::string Help() const;

 private:
  struct Opt {
    std::string name;
    std::string value_name;  // empty for flags
    std::string help;
    std::string default_text;
    std::function<absl::Status(const std::string&)> set;
    bool* flag = nullptr;
    // The current value as text (for ConfigText).
    std::function<std::string()> show;
    // For list options: makes the next set replace the list again.
    std::function<void()> restart;
    bool command_line_only = false;
  };
  struct Pos {
    std::string name;
    std::string help;
    bool required;
    std::string* out;
  };
  Opt* Find(const std::string& name);
  absl::Status ApplyConfigFile(std::span<const std::string> args);

  std::string program_, usage_, summary_, epilog_;
  std::vector<Opt> opts_;
  std::vector<Pos> positionals_;
  std::string rest_name_, rest_help_;
  std::vector<std::string>* rest_ = nullptr;
  std::string config_name_;
  std::string* config_ = nullptr;
};

}  // namespace roar::cli
