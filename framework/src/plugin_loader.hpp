#pragma once
// Plugin discovery and loading. Plugins are shared libraries named larmor_*.so found on the
// plugin path: the host's own plugin folder first, then LARMOR_PLUGIN_PATH, then each
// --plugin-path, never the current directory. Each is opened with RTLD_LOCAL and never
// unloaded; its ABI version is checked before anything else is read from it.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "larmor/plugin.hpp"

namespace larmor::host {

struct LoadedStage {
  StageInfo info;
  std::filesystem::path plugin_file;
  std::string plugin_name;
  std::string plugin_version;
};

struct LoadedCommand {
  CommandInfo info;
  std::filesystem::path plugin_file;
  std::string plugin_name;
};

class StageRegistry {
 public:
  // Loads every plugin on the path. Problems (a broken or mismatched plugin, a duplicate
  // stage type or command) are collected as warnings: a plugin the pipeline does not need must not
  // stop it.
  void load_path(const std::vector<std::filesystem::path>& directories);
  // Loads one plugin file; returns an empty string or the problem.
  std::string load_file(const std::filesystem::path& file);

  [[nodiscard]] const LoadedStage* find(const std::string& type) const;
  [[nodiscard]] const std::map<std::string, LoadedStage>& stages() const { return stages_; }
  // The subcommands plugins register (`larmor field`, `larmor simulate`), by name.
  [[nodiscard]] const std::map<std::string, LoadedCommand>& commands() const { return commands_; }
  [[nodiscard]] const std::vector<std::string>& warnings() const { return warnings_; }
  [[nodiscard]] const std::vector<std::filesystem::path>& searched() const { return searched_; }
  [[nodiscard]] std::vector<std::string> type_names() const;

 private:
  std::map<std::string, LoadedStage> stages_;
  std::map<std::string, LoadedCommand> commands_;
  std::vector<std::string> warnings_;
  std::vector<std::filesystem::path> searched_;
};

// The folder of the project's pipelines: share/larmor/pipelines of an installation, else the
// source tree's pipelines/ (a build tree). Empty when neither exists.
std::filesystem::path pipeline_folder();

// The default plugin path: the host's own folder, then LARMOR_PLUGIN_PATH, then `extra`.
std::vector<std::filesystem::path> plugin_path(const std::vector<std::filesystem::path>& extra);

}  // namespace larmor::host
