// Tests of the CSV reader.
#include "csv.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace roar::learners::internal
