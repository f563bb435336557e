#pragma once
// A YAML file read by a plugin: every message names the file and the line and column of the
// node it is about, and a file that cannot be read or parsed is a DataError saying which.
// Shared by the plugins that read YAML (flight.yaml, scenarios, reference values); header-only,
// for plugins that link yaml-cpp.

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>

#include "larmor/context.hpp"
#include "larmor/text_file.hpp"

namespace larmor::plugin_support {

class YamlFile {
 public:
  explicit YamlFile(std::filesystem::path file) : file_(std::move(file)) {}

  [[nodiscard]] const std::filesystem::path& file() const { return file_; }

  // "file:line:column" of a node, or the file alone for a node without a place.
  [[nodiscard]] std::string where(const YAML::Node& node) const {
    const auto mark = node.Mark();
    return mark.line < 0 ? file_.string()
                         : fmt::format("{}:{}:{}", file_.string(), mark.line + 1, mark.column + 1);
  }
  [[noreturn]] void fail(const YAML::Node& node, const std::string& message) const {
    throw DataError(fmt::format("{}: {}", where(node), message));
  }

  // The whole document. `unreadable` is the message when the file cannot be read ("cannot
  // read the reference file"); `syntax` starts the message for a parse error ("not valid YAML").
  // A file that is not UTF-8 text (binary garbage, UTF-16, Latin-1) is a DataError naming the
  // line and column of the first bad byte (larmor/text_file.hpp), before yaml-cpp sees it.
  [[nodiscard]] YAML::Node load(std::string_view unreadable, std::string_view syntax) const {
    std::error_code error;
    if (!std::filesystem::is_regular_file(file_, error))
      throw DataError(fmt::format("{}: {}{}", file_.string(), unreadable,
                                  error ? fmt::format(" ({})", error.message()) : ""));
    const std::string text = read_text_file(file_, "UTF-8 text holding YAML");
    try {
      return YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw DataError(fmt::format("{}:{}:{}: {}: {}", file_.string(), e.mark.line + 1,
                                  e.mark.column + 1, syntax, e.msg));
    }
  }

  // The same for a file that must hold a map: anything else (an empty file, a list, a single
  // value) is a DataError "FILE: not a YAML map (the document is ...); expected EXPECTED".
  [[nodiscard]] YAML::Node load_map(std::string_view unreadable,
                                    std::string_view syntax,
                                    std::string_view expected) const {
    YAML::Node root = load(unreadable, syntax);
    if (!root.IsMap())
      throw DataError(fmt::format("{}: not a YAML map (the document is {}); expected {}",
                                  file_.string(),
                                  root.IsNull()       ? "empty"
                                  : root.IsSequence() ? "a list"
                                                      : "a single value",
                                  expected));
    return root;
  }

 private:
  std::filesystem::path file_;
};

}  // namespace larmor::plugin_support
