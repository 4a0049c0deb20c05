// Structured log lines: one event per line, `key=value` pairs, on stderr.
#pragma once

#include <sstream>
#include <string>
#include <string_view>

namespace roar::log {

// Severity of a log line.
enum class Level { kDebug, kInfo, kWarning, kError };

// Minimum level written (default kInfo; ROAR_LOG_LEVEL=debug|info|warning|error).
Level MinLevel();
void SetMinLevel(Level level);

// Builds one line `ts=... level=... event=NAME k=v ...` and writes it to
// stderr atomically when destroyed. Values with spaces or quotes are quoted.
class Line {
 public:
  Line(Level level, std::string_view event);
  ~Line();
  Line(const Line&) = delete;
  Line& operator=(const Line&) = delete;

  // Appends `key=value`.
  Line& Kv(std::string_view key, std::string_view value);
  Line& Kv(std::string_view key, const char* value) { return Kv(key, std::string_view(value)); }
  Line& Kv(std::string_view key, const std::string& value) {
    return Kv(key, std::string_view(value));
  }
  template <typename T>
  Line& Kv(std::string_view key, const T& value) {
    std::ostringstream s;
    s << value;
    return Kv(key, std::string_view(s.str()));
  }

 private:
  bool enabled_;
  std::string text_;
};

inline Line Info(std::string_view event) { return Line(Level::kInfo, event); }
inline Line Warning(std::string_view event) { return Line(Level::kWarning, event); }
inline Line Error(std::string_view event) { return Line(Level::kError, event); }
inline Line Debug(std::string_view event) { return Line(Level::kDebug, event); }

}  // namespace roar::log
