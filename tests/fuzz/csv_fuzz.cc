// libFuzzer target: the CSV reader of `roar import` (RFC 4180 with quotes).
#include <cstddef>
#include <cstdint>
#include <string>

#include "cli_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  auto records = roar::cli::ParseCsv(text, "fuzz.csv");
  if (records.ok()) {
    int last = 0;
    for (const auto& r : *records) {
      // Records come in order, each naming the line it starts on.
      if (r.line < last || r.line < 1 || r.fields.empty()) __builtin_trap();
      last = r.line;
    }
  }
  return 0;
}
