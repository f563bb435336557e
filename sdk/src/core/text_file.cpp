#include "larmor/text_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <system_error>

#include "larmor/context.hpp"

namespace larmor {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t block_bytes = std::size_t{1} << 16;

const char* const nul_byte =
    "a NUL byte (0x00): a binary file, or UTF-16 text without a byte-order mark?";

// The length of the UTF-8 sequence at `at` (Unicode's table 3-7: no overlong forms, no
// surrogates, nothing above U+10FFFF), or 0 when the bytes there are not one.
std::size_t utf8_sequence_length(std::string_view text, std::size_t at) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[at + k]); };
  const unsigned char lead = byte(0);
  if (lead < 0x80) return 1;
  std::size_t length = 0;
  unsigned char low = 0x80, high = 0xBF;  // range of the second byte
  if (lead >= 0xC2 && lead <= 0xDF) {
    length = 2;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    length = 3;
    if (lead == 0xE0) low = 0xA0;
    if (lead == 0xED) high = 0x9F;
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    length = 4;
    if (lead == 0xF0) low = 0x90;
    if (lead == 0xF4) high = 0x8F;
  } else {
    return 0;
  }
  if (at + length > text.size()) return 0;
  if (byte(1) < low || byte(1) > high) return 0;
  for (std::size_t k = 2; k < length; ++k)
    if (byte(k) < 0x80 || byte(k) > 0xBF) return 0;
  return length;
}

TextDefect defect_at(std::string_view text, std::size_t at, std::size_t first_line) {
  const auto before = text.substr(0, at);
  const auto line_end = before.rfind('\n');
  TextDefect defect;
  defect.line =
      first_line + static_cast<std::size_t>(std::count(before.begin(), before.end(), '\n'));
  defect.column = at - (line_end == std::string_view::npos ? 0 : line_end + 1) + 1;
  const auto byte = static_cast<unsigned char>(text[at]);
  if (byte == 0)
    defect.what = nul_byte;
  else
    defect.what = fmt::format(
        "byte 0x{:02X} is not part of a UTF-8 character (Latin-1 or Windows-1252 text?)", byte);
  return defect;
}

std::string located(const fs::path& file,
                    std::size_t line,
                    std::size_t column,
                    const std::string& detail) {
  if (line == 0) return fmt::format("{}: {}", file.string(), detail);
  if (column == 0) return fmt::format("{}:{}: {}", file.string(), line, detail);
  return fmt::format("{}:{}:{}: {}", file.string(), line, column, detail);
}

}  // namespace

TextFileError::TextFileError(const fs::path& file,
                             std::size_t line_number,
                             std::size_t column_number,
                             std::string message)
    : DataError(located(file, line_number, column_number, message)),
      line(line_number),
      column(column_number),
      detail(std::move(message)) {}

std::optional<TextDefect> find_text_defect(std::string_view text, std::size_t first_line) {
  std::size_t at = 0;
  const std::size_t size = text.size();
  while (at < size) {
    // Plain ASCII without NUL bytes, eight bytes at a time: no byte with its top bit set, and
    // none that borrows when one is taken from each byte (a zero byte).
    if (at + 8 <= size) {
      std::uint64_t word = 0;
      std::memcpy(&word, text.data() + at, 8);
      if (((word | (word - 0x0101010101010101ULL)) & 0x8080808080808080ULL) == 0) {
        at += 8;
        continue;
      }
    }
    if (text[at] == '\0') return defect_at(text, at, first_line);
    const std::size_t length = utf8_sequence_length(text, at);
    if (length == 0) return defect_at(text, at, first_line);
    at += length;
  }
  return std::nullopt;
}

std::optional<std::string_view> foreign_byte_order_mark(std::string_view head) {
  const auto starts = [&](std::string_view mark) { return head.starts_with(mark); };
  using namespace std::string_view_literals;
  if (starts("\xFF\xFE\x00\x00"sv)) return "UTF-32 LE";
  if (starts("\x00\x00\xFE\xFF"sv)) return "UTF-32 BE";
  if (starts("\xFF\xFE"sv)) return "UTF-16 LE";
  if (starts("\xFE\xFF"sv)) return "UTF-16 BE";
  return std::nullopt;
}

std::size_t utf8_byte_order_mark_length(std::string_view head) {
  return head.starts_with("\xEF\xBB\xBF") ? 3 : 0;
}

void throw_not_text(const fs::path& file, const TextDefect& defect, std::string_view expected) {
  throw TextFileError(file, defect.line, defect.column,
                      fmt::format("not UTF-8 text: {}; expected {}", defect.what, expected));
}

namespace {
[[noreturn]] void throw_foreign_encoding(const fs::path& file,
                                         std::string_view encoding,
                                         std::string_view expected) {
  throw TextFileError(file, 1, 0,
                      fmt::format("the file is {} text (it starts with that byte-order mark); "
                                  "expected UTF-8 text (save it as UTF-8): {}",
                                  encoding, expected));
}
}  // namespace

std::size_t check_text(const fs::path& file, std::string_view text, std::string_view expected) {
  if (const auto encoding = foreign_byte_order_mark(text))
    throw_foreign_encoding(file, *encoding, expected);
  const std::size_t start = utf8_byte_order_mark_length(text);
  if (const auto defect = find_text_defect(text.substr(start))) {
    auto shifted = *defect;
    if (shifted.line == 1) shifted.column += start;
    throw_not_text(file, shifted, expected);
  }
  return start;
}

TextFileLines::TextFileLines(fs::path file, std::string expected)
    : file_(std::move(file)), expected_(std::move(expected)) {
  std::error_code error;
  const auto status = fs::status(file_, error);
  if (error)
    throw TextFileError(
        file_, 0, 0, fmt::format("cannot open file ({}); expected {}", error.message(), expected_));
  if (fs::is_directory(status))
    throw TextFileError(file_, 0, 0,
                        fmt::format("cannot open file (it is a folder); expected {}", expected_));
  in_.open(file_, std::ios::binary);
  if (!in_)
    throw TextFileError(
        file_, 0, 0,
        fmt::format("cannot open file ({}); expected {}", std::strerror(errno), expected_));
  block_.resize(block_bytes);
}

bool TextFileLines::fill() {
  if (begin_ > 0) {
    std::memmove(block_.data(), block_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  if (end_ == block_.size()) block_.resize(block_.size() * 2);
  in_.read(block_.data() + end_, static_cast<std::streamsize>(block_.size() - end_));
  const auto count = static_cast<std::size_t>(in_.gcount());
  if (in_.bad())
    throw TextFileError(file_, line_number_ + 1, 0,
                        fmt::format("read error; expected {}", expected_));
  const std::size_t first_new = end_;
  end_ += count;
  const std::string_view pending(block_.data() + begin_, end_ - begin_);
  if (at_start_) {
    at_start_ = false;
    if (const auto encoding = foreign_byte_order_mark(pending))
      throw_foreign_encoding(file_, *encoding, expected_);
    begin_ += utf8_byte_order_mark_length(pending);
  }
  // A NUL byte is never text: reported as soon as it is read, so a binary file (a sparse file
  // of zeros) is not read on in search of its first line end.
  const std::string_view fresh(block_.data() + first_new, count);
  if (const auto nul = fresh.find('\0'); nul != std::string_view::npos) {
    const std::string_view upto(block_.data() + begin_, first_new + nul - begin_ + 1);
    throw_not_text(file_, defect_at(upto, upto.size() - 1, line_number_ + 1), expected_);
  }
  return count > 0;
}

bool TextFileLines::next(std::string& line) {
  std::size_t scanned = begin_;
  while (true) {
    const void* found = std::memchr(block_.data() + scanned, '\n', end_ - scanned);
    if (found != nullptr) {
      const auto stop = static_cast<std::size_t>(static_cast<const char*>(found) - block_.data());
      line.assign(block_.data() + begin_, stop - begin_);
      begin_ = stop + 1;
      break;
    }
    if (end_ - begin_ > max_line_bytes)
      throw TextFileError(
          file_, line_number_ + 1, 0,
          fmt::format("line longer than {} MiB without a line end: not a text file; expected {}",
                      max_line_bytes >> 20, expected_));
    const std::size_t unread = end_ - begin_;
    if (!fill()) {
      if (begin_ == end_) return false;
      line.assign(block_.data() + begin_, end_ - begin_);
      begin_ = end_;
      break;
    }
    scanned = begin_ + unread;
  }
  ++line_number_;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (const auto defect = find_text_defect(line, line_number_))
    throw_not_text(file_, *defect, expected_);
  return true;
}

std::string read_text_file(const fs::path& file, std::string_view expected) {
  TextFileLines lines(file, std::string(expected));
  std::string text, line;
  while (lines.next(line)) {
    text += line;
    text += '\n';
  }
  return text;
}

}  // namespace larmor
