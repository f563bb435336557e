// SDK core: tables written as CSV.

#include <gtest/gtest.h>

#include <sstream>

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

}  // namespace
}  // namespace larmor
