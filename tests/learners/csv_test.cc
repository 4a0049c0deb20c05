// Tests of the CSV reader.
#include "csv.h"

#include <gtest/gtest.h>

#include "roar_testing_core.h"

namespace roar::learners::internal {
namespace {

TEST(Csv, SplitsQuotedFieldsAndTracksLines) {
  auto rows = ParseCsv("a,b\n\n\"x, y\",\"say \"\"hi\"\"\"\r\nlast,\n", "f.csv");
  ASSERT_TRUE(rows.ok()) << rows.status();
  ASSERT_EQ(rows->size(), 3u);
  EXPECT_EQ((*rows)[1].fields, (std::vector<std::string>{"x, y", "say \"hi\""}));
  EXPECT_EQ((*rows)[1].line, 3u);
  EXPECT_EQ((*rows)[2].fields, (std::vector<std::string>{"last", ""}));
}

TEST(Csv, NamesFileLineAndColumnOfAnUnterminatedQuote) {
  auto rows = ParseCsv("a,b\nok,\"open\n", "f.csv");
  ASSERT_FALSE(rows.ok());
  EXPECT_EQ(rows.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(rows.status().message().find("f.csv:2:4"), std::string::npos) << rows.status();
}

TEST(Csv, RefusesBytesThatAreNotUtf8NamingLineAndColumn) {
  ROAR_EXPECT_OK(
      ParseCsv("object,action,role\ncr\xC3\xA8me,\xE2\x9C\x82,\xF0\x9F\x8D\x8C\n", "ok.csv"));
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"a,b\ncaf\xE9,x\n", "f.csv:2:4: byte 0xe9 is not valid UTF-8"},  // Latin-1
      {"a,b\nx,\xC0\xAF\n", "f.csv:2:3: byte 0xc0"},                    // overlong
      {"a,b\nx,\xED\xA0\x80\n", "f.csv:2:3: byte 0xed"},                // surrogate
      {"a,\x80\n", "f.csv:1:3: byte 0x80"},                             // continuation
      {"a,b\nx,\"y\ny\",\xE2\x9C", "f.csv:3:4: byte 0xe2"}};            // cut short
  for (const auto& [text, message] : bad) {
    auto rows = ParseCsv(text, "f.csv");
    ASSERT_FALSE(rows.ok()) << message;
    EXPECT_EQ(rows.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(rows.status().message().find(message), std::string::npos) << rows.status();
  }
}

}  // namespace
}  // namespace roar::learners::internal
