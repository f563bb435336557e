#include "plugin_loader.hpp"

#include <dlfcn.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <system_error>

#include "larmor/version.hpp"

namespace larmor::host {

namespace fs = std::filesystem;

namespace {

const char* name_of(const StageInfo& info) {
  return info.type;
}
const char* name_of(const CommandInfo& info) {
  return info.name;
}

// Adds a plugin's stages or commands; a name another plugin took first is a warning.
template <class Info, class Loaded, class Make>
void add_each(std::map<std::string, Loaded>& known,
              const Info* items,
              std::size_t count,
              const char* what,
              const fs::path& file,
              std::vector<std::string>& warnings,
              Make make) {
  for (std::size_t i = 0; i < count; ++i) {
    const auto* name = name_of(items[i]);
    if (auto existing = known.find(name); existing != known.end()) {
      warnings.push_back(fmt::format("{} '{}' of {} is ignored: {} already provides it", what, name,
                                     file.string(), existing->second.plugin_file.string()));
      continue;
    }
    known.emplace(name, make(items[i]));
  }
}

}  // namespace

std::string StageRegistry::load_file(const fs::path& file) {
  void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) return fmt::format("cannot load plugin {}: {}", file.string(), dlerror());
  auto entry_function =
      reinterpret_cast<LarmorPluginEntryFunction>(dlsym(handle, LARMOR_PLUGIN_ENTRY_SYMBOL));
  if (entry_function == nullptr)
    return fmt::format("{} is not a Larmor plugin: it has no '{}' entry point", file.string(),
                       LARMOR_PLUGIN_ENTRY_SYMBOL);
  const LarmorPluginEntry* entry = entry_function();
  if (entry == nullptr) return fmt::format("{}: its entry point returned nothing", file.string());
  if (entry->entry_layout != LARMOR_PLUGIN_ENTRY_LAYOUT)
    return fmt::format(
        "plugin {} has plugin entry layout {}, but this larmor reads layout {} (an SDK of "
        "another generation): rebuild the plugin against this SDK",
        file.string(), entry->entry_layout, LARMOR_PLUGIN_ENTRY_LAYOUT);
  if (std::string_view(entry->abi_tag) != LARMOR_SDK_ABI_TAG)
    return fmt::format(
        "plugin {} was built against Larmor SDK ABI {}, but this larmor uses ABI {}: rebuild "
        "the plugin against this SDK",
        file.string(), entry->abi_tag, LARMOR_SDK_ABI_TAG);
  add_each(stages_, entry->stages, entry->stage_count, "stage type", file, warnings_,
           [&](const StageInfo& info) {
             return LoadedStage{info, file, entry->plugin_name, entry->plugin_version};
           });
  add_each(commands_, entry->commands, entry->command_count, "command", file, warnings_,
           [&](const CommandInfo& info) {
             return LoadedCommand{info, file, entry->plugin_name};
           });
  return {};
}

void StageRegistry::load_path(const std::vector<fs::path>& directories) {
  for (const auto& directory : directories) {
    searched_.push_back(directory);
    std::error_code error;
    if (!fs::is_directory(directory, error)) {
      warnings_.push_back(fmt::format("plugin folder {} does not exist", directory.string()));
      continue;
    }
    std::vector<fs::path> files;
    for (const auto& item : fs::directory_iterator(directory, error)) {
      const auto name = item.path().filename().string();
      if (item.is_regular_file() && name.starts_with("larmor_") && name.ends_with(".so"))
        files.push_back(item.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& file : files)
      if (auto problem = load_file(file); !problem.empty()) warnings_.push_back(problem);
  }
}

const LoadedStage* StageRegistry::find(const std::string& type) const {
  auto it = stages_.find(type);
  return it == stages_.end() ? nullptr : &it->second;
}

std::vector<std::string> StageRegistry::type_names() const {
  std::vector<std::string> names;
  for (const auto& [name, stage] : stages_) names.push_back(name);
  return names;
}

namespace {
fs::path executable_directory() {
  std::error_code error;
  auto self = fs::read_symlink("/proc/self/exe", error);
  return error ? fs::path() : self.parent_path();
}
}  // namespace

fs::path pipeline_folder() {
  std::error_code error;
  for (const auto& candidate : {executable_directory() / LARMOR_INSTALL_PIPELINE_RELDIR,
                                fs::path(LARMOR_SOURCE_PIPELINE_DIR)})
    if (fs::is_directory(candidate, error)) return fs::weakly_canonical(candidate, error);
  return {};
}

std::vector<fs::path> plugin_path(const std::vector<fs::path>& extra) {
  std::vector<fs::path> path;
  // The build tree keeps plugins beside bin/; an installed host under lib/larmor/plugins.
  const auto bin = executable_directory();
  for (const auto& candidate : {bin / ".." / "plugins", bin / LARMOR_INSTALL_PLUGIN_RELDIR}) {
    std::error_code error;
    if (fs::is_directory(candidate, error)) {
      path.push_back(fs::weakly_canonical(candidate, error));
      break;
    }
  }
  if (const char* env = std::getenv("LARMOR_PLUGIN_PATH")) {
    std::string_view list(env);
    while (!list.empty()) {
      const auto colon = list.find(':');
      const auto item = list.substr(0, colon);
      if (!item.empty()) path.emplace_back(std::string(item));
      if (colon == std::string_view::npos) break;
      list.remove_prefix(colon + 1);
    }
  }
  path.insert(path.end(), extra.begin(), extra.end());
  return path;
}

}  // namespace larmor::host
