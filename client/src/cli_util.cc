// Tables, CSV and JSON for the roar CLI.
#include "cli_util.h"

#include <google/protobuf/util/json_util.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"

namespace roar::cli {
namespace {

bool LooksNumeric(const std::string& s) {
  if (s.empty()) return false;
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

}  // namespace

Table::Table(std::vector<std::string> headers) : headers_(std::move(headers)) {}

void Table::Add(std::vector<std::string> row) { rows_.push_back(std::move(row)); }

std::string Table::Render() const {
  std::vector<size_t> width(headers_.size());
  for (size_t c = 0; c < headers_.size(); ++c) width[c] = headers_[c].size();
  for (const auto& r : rows_) {
    for (size_t c = 0; c < r.size() && c < width.size(); ++c)
      width[c] = std::max(width[c], r[c].size());
  }
  std::ostringstream out;
  auto line = [&](const std::vector<std::string>& r, bool header) {
    for (size_t c = 0; c < width.size(); ++c) {
      std::string v = c < r.size() ? r[c] : "";
      bool right = !header && LooksNumeric(v);
      std::string pad(width[c] - v.size(), ' ');
      out << (right ? pad + v : v + (c + 1 < width.size() ? pad : ""));
      if (c + 1 < width.size()) out << "  ";
    }
    out << "\n";
  };
  line(headers_, true);
  for (const auto& r : rows_) line(r, false);
  return out.str();
}

std::string Fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

absl::StatusOr<std::vector<CsvRecord>> ReadCsv(const std::string& path, std::string* contents) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read '", path, "'"));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (contents != nullptr) *contents = text;
  return ParseCsv(text, path);
}

absl::StatusOr<std::vector<CsvRecord>> ParseCsv(const std::string& text, const std::string& path) {
  std::vector<CsvRecord> records;
  CsvRecord rec;
  std::string field;
  int line = 1;
  rec.line = 1;
  bool quoted = false, in_quotes = false, at_start = true;
  auto end_field = [&] {
    rec.fields.push_back(field);
    field.clear();
    quoted = false;
    at_start = true;
  };
  auto end_record = [&] {
    end_field();
    bool blank = rec.fields.size() == 1 && rec.fields[0].empty();
    if (!blank) records.push_back(std::move(rec));
    rec = CsvRecord{};
    rec.line = line;
  };
  for (size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (in_quotes) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          in_quotes = false;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == '"' && at_start) {
      in_quotes = quoted = true;
      at_start = false;
    } else if (c == '"') {
      return absl::InvalidArgumentError(absl::StrCat(
          path, ":", line, ": a quote inside an unquoted field (quote the whole field)"));
    } else if (c == ',') {
      end_field();
    } else if (c == '\n') {
      ++line;
      end_record();
    } else if (c == '\r') {
      // CRLF line ends
    } else {
      if (quoted) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ":", line, ": text after a closing quote"));
      }
      field += c;
      at_start = false;
    }
  }
  if (in_quotes) {
    return absl::InvalidArgumentError(absl::StrCat(path, ":", line, ": unterminated quoted field"));
  }
  if (!field.empty() || !rec.fields.empty()) end_record();
  return records;
}

std::string ToJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string out;
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

uint64_t Fnv1a(const std::string& data) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : data) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace roar::cli
