// A small CSV reader.
#include "csv.h"

#include "absl/strings/str_cat.h"
#include "roar/common/status.h"

namespace roar::learners::internal {
namespace {

// The length of the UTF-8 sequence at text[i], or 0 if none starts there
// (a stray continuation byte, an overlong form, a surrogate, beyond U+10FFFF,
// or cut short).
size_t Utf8Length(std::string_view text, size_t i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char b = byte(i);
  if (b < 0x80) return 1;
  size_t n;
  unsigned char low = 0x80, high = 0xBF;  // the second byte's range
  if (b >= 0xC2 && b <= 0xDF) {
    n = 2;
  } else if (b >= 0xE0 && b <= 0xEF) {
    n = 3;
    if (b == 0xE0) low = 0xA0;
    if (b == 0xED) high = 0x9F;
  } else if (b >= 0xF0 && b <= 0xF4) {
    n = 4;
    if (b == 0xF0) low = 0x90;
    if (b == 0xF4) high = 0x8F;
  } else {
    return 0;
  }
  if (i + n > text.size()) return 0;
  if (byte(i + 1) < low || byte(i + 1) > high) return 0;
  for (size_t k = 2; k < n; ++k) {
    if (byte(i + k) < 0x80 || byte(i + k) > 0xBF) return 0;
  }
  return n;
}

// OK if `text` is UTF-8; otherwise INVALID_ARGUMENT naming `name`, the line
// and the byte column of the first byte that is not.
absl::Status CheckUtf8(std::string_view text, const std::string& name) {
  size_t line = 1, line_start = 0;
  for (size_t i = 0; i < text.size();) {
    const size_t n = Utf8Length(text, i);
    if (n == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, ":", line, ":", i - line_start + 1, ": byte 0x",
                       absl::Hex(static_cast<unsigned char>(text[i]), absl::kZeroPad2),
                       " is not valid UTF-8 (names are UTF-8 text; convert the file, e.g. with "
                       "iconv -f latin1 -t utf-8)"));
    }
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
    i += n;
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::vector<CsvRow>> ParseCsv(std::string_view text, const std::string& name) {
  ROAR_RETURN_IF_ERROR(CheckUtf8(text, name));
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
