#pragma once
// Reading the project's text files (CSV, YAML, coefficient tables, catalogues) as what they
// must be: UTF-8 text. A leading UTF-8 byte-order mark and CRLF line ends, as spreadsheet
// programs write them, are accepted. Anything else that is not UTF-8 text (a UTF-16 or UTF-32
// byte-order mark, a NUL byte, Latin-1 bytes, a binary file) is a DataError that names the file,
// the line and column, what was found and what was expected. The check runs as the bytes are
// read, so a binary file is rejected at its first block, never read whole into memory.

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "larmor/context.hpp"

namespace larmor {

// Every error below: what() is "FILE:LINE:COLUMN: DETAIL" ("FILE:LINE: ..." without a column,
// "FILE: ..." without a line); the parts are kept for a caller that places messages itself
// (the host's pipeline loader).
class TextFileError : public DataError {
 public:
  TextFileError(const std::filesystem::path& file,
                std::size_t line,
                std::size_t column,
                std::string detail);
  std::size_t line = 0, column = 0;  // 0: not known
  std::string detail;
};

// The first place where `text` is not UTF-8 text: a NUL byte or a byte sequence that is not
// UTF-8. Lines and columns are 1-based and counted from `first_line`; columns count bytes.
struct TextDefect {
  std::size_t line = 0, column = 0;
  std::string what;  // e.g. "byte 0xE4 is not UTF-8 (Latin-1 or Windows-1252 text?)"
};
std::optional<TextDefect> find_text_defect(std::string_view text, std::size_t first_line = 1);

// The encoding a byte-order mark at the start of `head` declares when it is not UTF-8
// ("UTF-16 LE", "UTF-16 BE", "UTF-32 LE", "UTF-32 BE"); nothing otherwise.
std::optional<std::string_view> foreign_byte_order_mark(std::string_view head);

// The length of a leading UTF-8 byte-order mark (3) or 0.
std::size_t utf8_byte_order_mark_length(std::string_view head);

// Throws TextFileError "FILE:LINE:COLUMN: not UTF-8 text: WHAT; expected EXPECTED".
[[noreturn]] void throw_not_text(const std::filesystem::path& file,
                                 const TextDefect& defect,
                                 std::string_view expected);

// Checks a whole text held in memory (e.g. a memory-mapped file) as the reader below checks a
// file, and returns the offset of its first byte after a UTF-8 byte-order mark. Throws the
// same DataErrors.
std::size_t check_text(const std::filesystem::path& file,
                       std::string_view text,
                       std::string_view expected);

// A text file read line by line. Lines come without their line end ("\n" or "\r\n") and
// without a leading UTF-8 byte-order mark. `expected` says what the file should be ("a CSV
// file with a header row") and ends every message.
class TextFileLines {
 public:
  // Throws DataError "FILE: cannot open file (REASON); expected EXPECTED" when it cannot
  // be read (missing, a folder, a symlink loop, no permission).
  TextFileLines(std::filesystem::path file, std::string expected);

  // The next line into `line` (false at the end of the file). Throws the DataErrors above at
  // the first defect, and for a line longer than max_line_bytes.
  bool next(std::string& line);
  // The number of the last line returned (1-based).
  [[nodiscard]] std::size_t line_number() const { return line_number_; }
  [[nodiscard]] const std::filesystem::path& file() const { return file_; }

  static constexpr std::size_t max_line_bytes = std::size_t{16} << 20;

 private:
  bool fill();

  std::filesystem::path file_;
  std::string expected_;
  std::ifstream in_;
  std::vector<char> block_;
  std::size_t begin_ = 0, end_ = 0;  // unread bytes of block_
  std::size_t line_number_ = 0;
  bool at_start_ = true;
};

// A whole text file, checked as TextFileLines checks it, its lines joined by "\n" (a UTF-8
// byte-order mark and CRs of CRLF removed), for a parser that takes a string (yaml-cpp).
std::string read_text_file(const std::filesystem::path& file, std::string_view expected);

}  // namespace larmor
