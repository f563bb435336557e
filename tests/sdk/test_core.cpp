// SDK core: tables written as CSV.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "larmor/csv.hpp"
#include "larmor/table.hpp"

namespace larmor {
namespace {

TEST(TableCsv, TextWithSeparatorsOrQuotesIsQuotedSoColumnsStayAligned) {
  Table table;
  table
      .add_column("quantity", "",
                  std::vector<std::string>{"plain", "max, over 100-450 s", "a \"b\""})
      .add_column("value_nT", "nT", std::vector<double>{1.5, 2.0, -3.25});
  table.metadata["source"] = "test";
  std::ostringstream out;
  table.write(out);
  EXPECT_EQ(out.str(),
            "# source: test\n"
            "quantity,value_nT\n"
            "plain,1.5\n"
            "\"max, over 100-450 s\",2\n"
            "\"a \"\"b\"\"\",-3.25\n");
}

TEST(TableCsv, WhatTableWritesReadCsvReadsBack) {
  Table table;
  table.add_column("quantity", "", std::vector<std::string>{"max, over 100-450 s", "a \"b\""})
      .add_column("value_nT", "nT", std::vector<double>{2.0, -3.25});
  const auto file = std::filesystem::temp_directory_path() / "larmor-table-round-trip.csv";
  {
    std::ofstream out(file);
    table.write(out);
  }
  const auto doc = read_csv(file);
  std::filesystem::remove(file);
  ASSERT_EQ(doc.rows.size(), 2U);
  EXPECT_EQ(doc.rows[0].fields, (std::vector<std::string>{"max, over 100-450 s", "2"}));
  EXPECT_EQ(doc.rows[1].fields, (std::vector<std::string>{"a \"b\"", "-3.25"}));
  EXPECT_EQ(split_csv_fields(" x , y ,"), (std::vector<std::string>{"x", "y", ""}));
}

}  // namespace
}  // namespace larmor
