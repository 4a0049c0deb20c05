// Command-line parsing for ROAR's programs.
#include "roar/common/args.h"

#include <charconv>
#include <cmath>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"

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
  opts_.push_back(Opt{name, "", help, *out ? "on" : "", nullptr, out});
  return *this;
}

ArgParser& ArgParser::Option(const std::string& name, std::string* out,
                             const std::string& value_name, const std::string& help) {
  opts_.push_back(Opt{name, value_name, help, *out,
                      [out](const std::string& v) {
                        *out = v;
                        return absl::OkStatus();
                      },
                      nullptr});
  return *this;
}

ArgParser& ArgParser::Option(const std::string& name, int* out, const std::string& value_name,
                             const std::string& help) {
  opts_.push_back(Opt{name, value_name, help, std::to_string(*out),
                      [name, out](const std::string& v) { return ParseInteger(name, v, out); },
                      nullptr});
  return *this;
}

ArgParser& ArgParser::Option(const std::string& name, int64_t* out, const std::string& value_name,
                             const std::string& help) {
  opts_.push_back(Opt{name, value_name, help, std::to_string(*out),
                      [name, out](const std::string& v) { return ParseInteger(name, v, out); },
                      nullptr});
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
                      nullptr});
  return *this;
}

ArgParser& ArgParser::Option(const std::string& name, std::vector<std::string>* out,
                             const std::string& value_name, const std::string& help) {
  opts_.push_back(Opt{name, value_name, help, absl::StrJoin(*out, ","),
                      [out, fresh = true](const std::string& v) mutable {
                        if (fresh) out->clear();  // the first use replaces the default
                        fresh = false;
                        for (auto part : absl::StrSplit(v, ',', absl::SkipWhitespace())) {
                          out->emplace_back(absl::StripAsciiWhitespace(part));
                        }
                        return absl::OkStatus();
                      },
                      nullptr});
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

absl::StatusOr<ParseResult> ArgParser::Parse(int argc, char** argv) {
  std::vector<std::string> args(argv + (argc > 0 ? 1 : 0), argv + argc);
  return Parse(args);
}

absl::StatusOr<ParseResult> ArgParser::Parse(std::span<const std::string> args) {
  ParseResult result;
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
