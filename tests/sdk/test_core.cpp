// SDK core: tables written as CSV.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "larmor/context.hpp"
#include "larmor/csv.hpp"
#include "larmor/table.hpp"
#include "larmor/text_file.hpp"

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

// A file written byte for byte, removed when the test ends.
class BytesFile {
 public:
  BytesFile(const std::string& name, std::string_view bytes)
      : path_(std::filesystem::temp_directory_path() /
              ("larmor-core-" + name + "-" + std::to_string(::getpid()))) {
    std::ofstream(path_, std::ios::binary)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  ~BytesFile() { std::filesystem::remove(path_); }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  [[nodiscard]] std::string error_of_read_csv() const {
    try {
      (void)read_csv(path_);
    } catch (const DataError& error) {
      return error.what();
    }
    return "no error";
  }

 private:
  std::filesystem::path path_;
};

TEST(ReadCsv, TakesASpreadsheetsByteOrderMarkAndCrlfLineEnds) {
  const BytesFile file("bom-crlf", "\xEF\xBB\xBFspin,R1\r\n# note\r\n1,2\r\n3,4");
  const auto doc = read_csv(file.path());
  EXPECT_EQ(doc.header, (std::vector<std::string>{"spin", "R1"}));
  ASSERT_EQ(doc.rows.size(), 2U);
  EXPECT_EQ(doc.rows[0].line, 3U);
  EXPECT_EQ(doc.rows[1].fields, (std::vector<std::string>{"3", "4"}));
}

TEST(ReadCsv, OtherEncodingsNameTheFileTheLineAndWhatWasFound) {
  using namespace std::string_view_literals;
  const std::string expected = "expected UTF-8 text (save it as UTF-8): a CSV file";
  const BytesFile utf16("utf16", "\xFF\xFEs\0p\0i\0n\0\n\0"sv);
  EXPECT_EQ(utf16.error_of_read_csv(),
            utf16.path().string() +
                ":1: the file is UTF-16 LE text (it starts with that byte-order mark); " +
                expected + ": UTF-8 text, a header row of column names, ',' separators");
  const BytesFile latin1("latin1",
                         "spin,T_\xB0"
                         "C\n1,2\n");
  EXPECT_EQ(latin1.error_of_read_csv(),
            latin1.path().string() +
                ":1:8: not UTF-8 text: byte 0xB0 is not part of a UTF-8 character (Latin-1 or "
                "Windows-1252 text?); expected a CSV file: UTF-8 text, a header row of column "
                "names, ',' separators");
  const BytesFile nul("nul", "spin,R1\n1,2\n3\0,4\n"sv);
  EXPECT_NE(nul.error_of_read_csv().find(nul.path().string() + ":3:2: not UTF-8 text: a NUL byte"),
            std::string::npos)
      << nul.error_of_read_csv();
  const BytesFile twice("twice", "spin,R1,spin\n1,2,3\n");
  EXPECT_EQ(twice.error_of_read_csv(),
            twice.path().string() +
                ":1: column 'spin' appears twice in the header (columns 1 and 3); expected each "
                "column name once");
}

TEST(TextFile, FindsTheFirstDefectAcrossTheFastPath) {
  // Eight-byte words of ASCII pass at once; the defect after them is still placed exactly.
  const std::string text = "abcdefgh\nijklmnopqrstuvwx\xC3\x28yz";
  const auto defect = find_text_defect(text);
  ASSERT_TRUE(defect.has_value());
  EXPECT_EQ(defect->line, 2U);
  EXPECT_EQ(defect->column, 17U);
  EXPECT_FALSE(find_text_defect("h\xC3\xA9llo, \xE2\x82\xAC and \xF0\x9F\x9A\x80").has_value());
  EXPECT_TRUE(find_text_defect("\xED\xA0\x80").has_value());  // a UTF-16 surrogate
  EXPECT_TRUE(find_text_defect("\xC0\xAF").has_value());      // an overlong '/'
}

}  // namespace
}  // namespace larmor
