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

#include "larmor/context.hpp"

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
  [[nodiscard]] YAML::Node load(std::string_view unreadable, std::string_view syntax) const {
    try {
      return YAML::LoadFile(file_.string());
    } catch (const YAML::BadFile&) {
      throw DataError(fmt::format("{}: {}", file_.string(), unreadable));
    } catch (const YAML::Exception& e) {
      throw DataError(fmt::format("{}:{}:{}: {}: {}", file_.string(), e.mark.line + 1,
                                  e.mark.column + 1, syntax, e.msg));
    }
  }

 private:
  std::filesystem::path file_;
};

}  // namespace larmor::plugin_support
