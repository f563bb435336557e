#include "larmor/document.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <ostream>
#include <stdexcept>

namespace larmor {

namespace {
bool is_plain_file_name(std::string_view name) {
  if (name.empty() || name.front() == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
}
}  // namespace

Document::Document(std::string extension) : extension_(std::move(extension)) {
  if (!is_plain_file_name(extension_))
    throw std::logic_error(fmt::format(
        "document extension '{}': expected letters, digits, '_', '-', '.'", extension_));
}

void Document::write(std::ostream& out) const {
  out << text;
}

void Document::add_file(std::string name, std::string content) {
  if (!is_plain_file_name(name))
    throw std::logic_error(fmt::format(
        "document file name '{}': expected letters, digits, '_', '-', '.' (not first)", name));
  if (std::any_of(files_.begin(), files_.end(), [&](const File& f) { return f.name == name; }))
    throw std::logic_error(fmt::format("document file '{}' added twice", name));
  files_.push_back({std::move(name), std::move(content)});
}

}  // namespace larmor
