#include "larmor/atomic_file.hpp"

#include <fmt/format.h>

#include <fstream>
#include <stdexcept>

namespace larmor {

namespace fs = std::filesystem;

void write_file_atomically(const fs::path& file, const std::function<void(std::ostream&)>& writer) {
  const fs::path temporary = file.parent_path() / ("." + file.filename().string() + ".partial");
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(fmt::format("cannot write {}", temporary.string()));
    try {
      writer(out);
    } catch (...) {  // a writer that throws leaves no temporary file behind either
      out.close();
      std::error_code ignored;
      fs::remove(temporary, ignored);
      throw;
    }
    out.flush();
    if (!out) {
      std::error_code ignored;
      fs::remove(temporary, ignored);
      throw std::runtime_error(fmt::format("error while writing {}", temporary.string()));
    }
  }
  fs::rename(temporary, file);
}

void write_file_atomically(const fs::path& file, const std::string& content) {
  write_file_atomically(file, [&](std::ostream& out) { out << content; });
}

}  // namespace larmor
