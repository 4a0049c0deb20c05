// libFuzzer target: roar-learn's input path, from a CSV file to its --json
// output. The learners' CSV reader refuses any byte that is not UTF-8, so
// that every name it returns can be dumped as JSON strictly (nlohmann throws
// on invalid UTF-8: roar-learn once aborted on such a name).
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  auto rows = roar::learners::internal::ParseCsv(text, "fuzz.csv");
  if (!rows.ok()) return 0;
  nlohmann::json out = nlohmann::json::array();
  size_t last = 0;
  for (const auto& row : *rows) {
    // Rows come in order, each naming the line it starts on.
    if (row.line < 1 || row.line < last) __builtin_trap();
    last = row.line;
    out.push_back(row.fields);
  }
  try {
    (void)out.dump();  // strict: throws on a string that is not UTF-8
  } catch (const nlohmann::json::exception&) {
    __builtin_trap();
  }
  return 0;
}
