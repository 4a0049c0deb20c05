// Helpers of the roar command-line client: tables, CSV reading, JSON output.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace google::protobuf {
class Message;
}

namespace roar::cli {

// A table for people: columns aligned, numbers right-aligned.
class Table {
 public:
  explicit Table(std::vector<std::string> headers);
  void Add(std::vector<std::string> row);
  std::string Render() const;
  bool empty() const { return rows_.empty(); }

 private:
  std::vector<std::string> headers_;
  std::vector<std::vector<std::string>> rows_;
};

// A number as a table shows it (3 decimals).
std::string Fixed(double v, int decimals = 3);

// One record of a CSV file with the line it started on.
struct CsvRecord {
  int line = 0;
  std::vector<std::string> fields;
};

// Reads a CSV file (RFC 4180: commas, optional double quotes with "" inside).
// Errors name the file and line.
absl::StatusOr<std::vector<CsvRecord>> ReadCsv(const std::string& path, std::string* contents);
// The same for text in memory; `path` names it in errors.
absl::StatusOr<std::vector<CsvRecord>> ParseCsv(const std::string& text, const std::string& path);

// The message as JSON (proto field names, every field printed).
std::string ToJson(const google::protobuf::Message& message);

// A stable 64-bit FNV-1a hash (for request ids derived from file contents).
uint64_t Fnv1a(const std::string& data);

}  // namespace roar::cli
