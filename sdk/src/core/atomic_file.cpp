#include "larmor/atomic_file.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace larmor {

namespace fs = std::filesystem;

namespace {

// The reason a stream failed, as the system gives it (e.g. "File too large" past RLIMIT_FSIZE,
// "No space left on device"); errno is read right after the failing call.
std::string reason_of_last_error() {
  const int error = errno;
  return error == 0 ? std::string("the stream failed")
                    : std::error_code(error, std::generic_category()).message();
}

}  // namespace

void write_file_atomically(const fs::path& file, const std::function<void(std::ostream&)>& writer) {
  const fs::path temporary = file.parent_path() / ("." + file.filename().string() + ".partial");
  const auto fail = [&](const std::string& reason) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw std::runtime_error(fmt::format("cannot write {}: {}", file.string(), reason));
  };
  {
    errno = 0;
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) fail(reason_of_last_error());
    try {
      errno = 0;
      writer(out);
    } catch (...) {  // a writer that throws leaves no temporary file behind either
      out.close();
      std::error_code ignored;
      fs::remove(temporary, ignored);
      throw;
    }
    if (!out) fail(reason_of_last_error());  // a write inside the writer failed
    out.flush();
    if (!out) fail(reason_of_last_error());
    out.close();
    if (out.fail()) fail(reason_of_last_error());
  }
  std::error_code renamed;
  fs::rename(temporary, file, renamed);
  if (renamed) fail(renamed.message());
}

void write_file_atomically(const fs::path& file, const std::string& content) {
  write_file_atomically(file, [&](std::ostream& out) { out << content; });
}

}  // namespace larmor
