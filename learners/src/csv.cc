// A small CSV reader.
#include "csv.h"

#include "absl/strings/str_cat.h"

namespace roar::learners::internal {

absl::StatusOr<std::vector<CsvRow>> ParseCsv(std::string_view text, const std::string& name) {
  std::vector<CsvRow> rows;
  size_t line = 1, i = 0, line_start = 0;
  while (i < text.size()) {
    CsvRow row;
    row.line = line;
    std::string field;
    bool any = false;
    for (;;) {
      if (i < text.size() && text[i] == '"') {
        const size_t start_line = line, start_col = i - line_start + 1;
        ++i;
        for (;;) {
          if (i >= text.size()) {
            return absl::InvalidArgumentError(
                absl::StrCat(name, ":", start_line, ":", start_col, ": unterminated quoted field"));
          }
          if (text[i] == '"') {
            if (i + 1 < text.size() && text[i + 1] == '"') {
              field += '"';
              i += 2;
              continue;
            }
            ++i;
            break;
          }
          if (text[i] == '\n') {
            ++line;
            line_start = i + 1;
          }
          field += text[i++];
        }
        any = true;
      }
      while (i < text.size() && text[i] != ',' && text[i] != '\n' && text[i] != '\r') {
        field += text[i++];
        any = true;
      }
      if (i < text.size() && text[i] == ',') {
        row.fields.push_back(std::move(field));
        field.clear();
        any = true;
        ++i;
        continue;
      }
      if (i < text.size() && text[i] == '\r') ++i;
      if (i < text.size() && text[i] == '\n') ++i;
      ++line;
      line_start = i;
      break;
    }
    if (any) {
      row.fields.push_back(std::move(field));
      rows.push_back(std::move(row));
    }
  }
  return rows;
}

}  // namespace roar::learners::internal
