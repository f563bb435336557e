#pragma once
// Writing files so that a reader never sees half of one: the content goes to a temporary file
// in the same folder, which is then renamed over the target.

#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>

namespace larmor {

// Writes `content` to `file` atomically; throws std::runtime_error naming the file.
void write_file_atomically(const std::filesystem::path& file, const std::string& content);

// The same, for content produced by a writer into a stream (e.g. Table::write).
void write_file_atomically(const std::filesystem::path& file,
                           const std::function<void(std::ostream&)>& writer);

}  // namespace larmor
