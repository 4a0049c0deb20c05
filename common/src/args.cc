// Command-line parsing for ROAR's programs.
#include "roar/common/args.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace roar::cli {
namespace {

template <typename T>
absl::Status ParseInteger(const std::string& name, const std::string& text, T* out) {
  T value{};
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec == std::errc::invalid_argument || ptr != end) {
    return absl::InvalidArgumentError(
        absl::StrCat("--", name, ": expected an integer, got '", text, "'"));
  }
  if (ec == std::errc::result_out_of_range) {
    return absl::InvalidArgumentError(absl::StrCat("--", name, ": '", text, "' is out of range"));
  }
  *out = value;
  return absl::OkStatus();
}

std::string QuoteDefault(const std::string& s) {
  return s.empty() ? "" : absl::StrCat(" (default: ", s, ")");
}

}  // namespace

ArgParser::ArgParser(std::string program, std::string usage, std::string summary)
    : program_(std::move(program)), usage_(std::move(usage)), summary_(std::move(summary)) {}

ArgParser::Opt* ArgParser::Find(const std::string& name) {
  for (auto& o : opts_) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

ArgParser& ArgParser::Flag(const std::string& name, bool* out, const std::string& help) {
  opts_.push_back(Opt{name, "", help, *out ? "on" : "", nullptr, out,
                      [out] { return std::string(*out ? "true" : "false"); }, nullptr});
  return *this;
}

ArgParser& ArgParser::Option(const std::string& name, std::string* out,
                             const std::string& value_name, const std::string& help) {
  opts_.push_back(Opt{name, value_name, help, *out,
                      [out](const std::string& v) {
                        *out = v;
                        return absl::OkStatus();
                      },
                      nullptr, [out] { return *out; }, nullptr});
  return *this;
}

ArgParser& ArgParser::Option(const std::string& name, int* out, const std::string& value_name,
                             const std::string& help) {
  opts_.push_back(Opt{name, value_name, help, std::to_string(*out),
                      [name, out](const std::string& v) { return ParseInteger(name, v, out); },
                      nullptr, [out] { return std::to_string(*out); }, nullptr});
  return *this;
}

ArgParser& ArgParser::Option(const std::string& name, int64_t* out, const std::string& value_name,
                             const std::string& help) {
  opts_.push_back(Opt{name, value_name, help, std::to_string(*out),
                      [name, out](const std::string& v) { return ParseInteger(name, v, out); },
                      nullptr, [out] { return std::to_string(*out); }, nullptr});
  return *this;
}

ArgParser& ArgParser::Option(const std::string& name, double* out, const std::string& value_name,
                             const std::string& help) {
  std::ostringstream def;
  def << *out;
  opts_.push_back(Opt{name, value_name, help, def.str(),
                      [name, out](const std::string& v) {
                        char* end = nullptr;
                        errno = 0;
                        double d = std::strtod(v.c_str(), &end);
                        if (v.empty() || end != v.c_str() + v.size() || errno == ERANGE ||
                            !std::isfinite(d)) {
                          return absl::InvalidArgumentError(
                              absl::StrCat("--", name, ": expected a number, got '", v, "'"));
                        }
                        *out = d;
                        return absl::OkStatus();
                      },
                      nullptr,
                      [out] {
                        std::ostringstream text;
                        text.precision(17);
                        text << *out;
                        return text.str();
                      },
                      nullptr});
  return *this;
}

ArgParser& ArgParser::Option(const std::string& name, std::vector<std::string>* out,
                             const std::string& value_name, const std::string& help) {
  auto fresh = std::make_shared<bool>(true);
  opts_.push_back(Opt{name, value_name, help, absl::StrJoin(*out, ","),
                      [out, fresh](const std::string& v) {
                        if (*fresh) out->clear();  // the first use replaces the default
                        *fresh = false;
                        for (auto part : absl::StrSplit(v, ',', absl::SkipWhitespace())) {
                          out->emplace_back(absl::StripAsciiWhitespace(part));
                        }
                        return absl::OkStatus();
                      },
                      nullptr, [out] { return absl::StrJoin(*out, ","); },
                      [fresh] { *fresh = true; }});
  return *this;
}

ArgParser& ArgParser::Positional(const std::string& name, std::string* out, const std::string& help,
                                 bool required) {
  positionals_.push_back(Pos{name, help, required, out});
  return *this;
}

ArgParser& ArgParser::Rest(const std::string& name, std::vector<std::string>* out,
                           const std::string& help) {
  rest_name_ = name;
  rest_help_ = help;
  rest_ = out;
  return *this;
}

ArgParser& ArgParser::Epilog(std::string text) {
  epilog_ = std::move(text);
  return *this;
}

ArgParser& ArgParser::ConfigFile(const std::string& name, std::string* out,
                                 const std::string& help) {
  Option(name, out, "FILE", help);
  opts_.back().command_line_only = true;
  config_name_ = name;
  config_ = out;
  return *this;
}

ArgParser& ArgParser::CommandLineOnly(std::initializer_list<std::string> names) {
  for (const auto& name : names) {
    if (Opt* opt = Find(name); opt != nullptr) opt->command_line_only = true;
  }
  return *this;
}

absl::Status ArgParser::ApplyConfig(const std::string& text, const std::string& origin) {
  std::map<std::string, int> seen;
  int line_no = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_no;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line.front() == '#') continue;
    auto where = [&] { return absl::StrCat(origin, ":", line_no, ": "); };
    size_t eq = line.find('=');
    if (eq == absl::string_view::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat(where(), "expected 'option = value', got '", std::string(line), "'"));
    }
    std::string key(absl::StripAsciiWhitespace(line.substr(0, eq)));
    std::string value(absl::StripAsciiWhitespace(line.substr(eq + 1)));
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"') {
      value = value.substr(1, value.size() - 2);
    }
    Opt* opt = Find(key);
    if (opt == nullptr || opt->command_line_only) {
      return absl::InvalidArgumentError(absl::StrCat(
          where(), opt == nullptr ? "unknown option '" : "option not allowed in a file: '", key,
          "' (see ", program_, " --help)"));
    }
    if (auto [it, fresh] = seen.emplace(key, line_no); !fresh) {
      return absl::InvalidArgumentError(
          absl::StrCat(where(), "'", key, "' is set twice (first on line ", it->second, ")"));
    }
    if (opt->flag != nullptr) {
      if (value == "true" || value == "1" || value == "on") {
        *opt->flag = true;
      } else if (value == "false" || value == "0" || value == "off") {
        *opt->flag = false;
      } else {
        return absl::InvalidArgumentError(
            absl::StrCat(where(), key, ": expected true or false, got '", value, "'"));
      }
      continue;
    }
    if (absl::Status s = opt->set(value); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(where(), s.message()));
    }
  }
  // The command line replaces lists the file set rather than appending.
  for (auto& o : opts_) {
    if (o.restart) o.restart();
  }
  return absl::OkStatus();
}

absl::Status ArgParser::ApplyConfigFile(std::span<const std::string> args) {
  if (config_ == nullptr) return absl::OkStatus();
  std::string path;
  const std::string flag = "--" + config_name_;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--") break;
    if (args[i] == flag) {
      if (i + 1 >= args.size()) return absl::OkStatus();  // Parse reports the missing value
      path = args[++i];
    } else if (args[i].starts_with(flag + "=")) {
      path = args[i].substr(flag.size() + 1);
    }
  }
  if (path.empty()) path = *config_;  // a default configuration file, if any
  if (path.empty()) return absl::OkStatus();
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return absl::InvalidArgumentError(absl::StrCat("--", config_name_,
                                                   ": cannot read configuration file '", path,
                                                   "': ", std::strerror(errno)));
  }
  std::ostringstream text;
  text << in.rdbuf();
  *config_ = path;
  return ApplyConfig(text.str(), path);
}

std::string ArgParser::ConfigText() const {
  std::ostringstream out;
  out << "# " << program_ << " configuration: `option = value` lines named like its long options;\n"
      << "# command-line flags override them. Blank lines and lines starting with '#' are\n"
      << "# ignored; wrap a value in double quotes to keep surrounding spaces.\n";
  for (const auto& o : opts_) {
    if (o.command_line_only || !o.show) continue;
    out << "\n# " << absl::StrReplaceAll(o.help, {{"\n", "\n# "}}) << "\n";
    std::string value = o.show();
    bool quote = !value.empty() && (value.front() == ' ' || value.back() == ' ' ||
                                    (value.front() == '"' && value.back() == '"'));
    out << o.name << " =" << (value.empty() ? "" : " ") << (quote ? "\"" : "") << value
        << (quote ? "\"" : "") << "\n";
  }
  return out.str();
}

absl::StatusOr<ParseResult> ArgParser::Parse(int argc, char** argv) {
  std::vector<std::string> args(argv + (argc > 0 ? 1 : 0), argv + argc);
  return Parse(args);
}

std::optional<int> ArgParser::ParseOrExit(std::span<const std::string> args,
                                          std::string_view error_prefix) {
  auto parsed = Parse(args);
  if (!parsed.ok()) {
    std::cerr << (error_prefix.empty() ? std::string_view(program_) : error_prefix) << ": "
              << parsed.status().message() << "\n";
    return kExitUsage;
  }
  if (parsed->help) {
    std::cout << Help();
    return kExitOk;
  }
  return std::nullopt;
}

std::optional<int> ArgParser::ParseMain(int argc, char** argv) {
  std::vector<std::string> args(argv + (argc > 0 ? 1 : 0), argv + argc);
  return ParseOrExit(args);
}

bool ArgParser::TakesValue(const std::string& arg) const {
  if (!arg.starts_with("--") || arg.find('=') != std::string::npos) return false;
  for (const auto& o : opts_) {
    if (o.name == arg.substr(2)) return !o.value_name.empty();
  }
  return false;
}

absl::StatusOr<ParseResult> ArgParser::Parse(std::span<const std::string> args) {
  ParseResult result;
  if (std::find(args.begin(), args.end(), "--help") == args.end() &&
      std::find(args.begin(), args.end(), "-h") == args.end()) {
    if (absl::Status s = ApplyConfigFile(args); !s.ok()) return s;
  }
  size_t next_positional = 0;
  bool options_done = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (!options_done && arg == "--") {
      options_done = true;
      continue;
    }
    if (!options_done && (arg == "--help" || arg == "-h")) {
      result.help = true;
      continue;
    }
    if (!options_done && arg.size() > 2 && arg.starts_with("--")) {
      std::string name = arg.substr(2);
      std::string value;
      bool has_value = false;
      if (auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        has_value = true;
      }
      Opt* opt = Find(name);
      if (opt == nullptr && !has_value && name.starts_with("no-")) {
        Opt* neg = Find(name.substr(3));
        if (neg != nullptr && neg->flag != nullptr) {
          *neg->flag = false;
          continue;
        }
      }
      if (opt == nullptr) {
        return absl::InvalidArgumentError(
            absl::StrCat("unknown option '--", name, "' (see ", program_, " --help)"));
      }
      if (opt->flag != nullptr) {
        if (has_value) {
          if (value == "true" || value == "1" || value == "on") {
            *opt->flag = true;
          } else if (value == "false" || value == "0" || value == "off") {
            *opt->flag = false;
          } else {
            return absl::InvalidArgumentError(
                absl::StrCat("--", name, ": expected true or false, got '", value, "'"));
          }
        } else {
          *opt->flag = true;
        }
        continue;
      }
      if (!has_value) {
        if (i + 1 >= args.size()) {
          return absl::InvalidArgumentError(
              absl::StrCat("option --", name, " needs a value (", opt->value_name, ")"));
        }
        value = args[++i];
      }
      if (absl::Status s = opt->set(value); !s.ok()) return s;
      continue;
    }
    if (!options_done && arg.size() > 1 && arg[0] == '-' &&
        !std::isdigit(static_cast<unsigned char>(arg[1])) && arg[1] != '.') {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown option '", arg, "' (see ", program_, " --help)"));
    }
    if (next_positional < positionals_.size()) {
      *positionals_[next_positional++].out = arg;
    } else if (rest_ != nullptr) {
      rest_->push_back(arg);
    } else {
      return absl::InvalidArgumentError(
          absl::StrCat("unexpected argument '", arg, "' (see ", program_, " --help)"));
    }
  }
  if (result.help) return result;
  for (size_t p = next_positional; p < positionals_.size(); ++p) {
    if (positionals_[p].required) {
      return absl::InvalidArgumentError(
          absl::StrCat("missing argument ", positionals_[p].name, " (see ", program_, " --help)"));
    }
  }
  return result;
}

std::string ArgParser::Help() const {
  std::ostringstream out;
  out << "usage: " << program_ << " " << usage_ << "\n\n" << summary_ << "\n";
  if (!positionals_.empty() || rest_ != nullptr) {
    out << "\narguments:\n";
    for (const auto& p : positionals_) {
      out << "  " << p.name << (p.required ? "" : " (optional)") << "\n      " << p.help << "\n";
    }
    if (rest_ != nullptr) out << "  " << rest_name_ << "...\n      " << rest_help_ << "\n";
  }
  out << "\noptions:\n";
  for (const auto& o : opts_) {
    out << "  --" << o.name;
    if (!o.value_name.empty()) out << " " << o.value_name;
    out << "\n      " << o.help << QuoteDefault(o.default_text) << "\n";
  }
  out << "  --help\n      show this help and exit\n";
  if (!epilog_.empty()) out << "\n" << epilog_ << (epilog_.ends_with('\n') ? "" : "\n");
  return out.str();
}

}  // namespace roar::cli
