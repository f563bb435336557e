#pragma once
// Registration of stages and commands, and the plugin's C entry point.
//
// In each stage's file:   LARMOR_STAGE(FlightFolder, "telemetry.flight_folder", "one-line doc");
// In a command's file:    LARMOR_COMMAND(FieldCommand, "field", "doc"); (larmor/command.hpp)
// In one file per plugin: LARMOR_PLUGIN("0.1.0"); (with larmor/plugin_entry.hpp)
//
// The entry point `larmor_plugin_entry` is the only symbol a plugin exports. Its first field
// is the layout of the entry record, readable from a plugin of any SDK version; the second is
// the ABI tag the plugin was built with (version.hpp). The host refuses a plugin whose layout
// or tag differs from its own.

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "larmor/command.hpp"
#include "larmor/stage.hpp"

namespace larmor {

struct StageInfo {
  const char* type;  // "family.name"
  const char* doc;   // one line
  std::unique_ptr<Stage> (*create)();
};

// A subcommand of `larmor` (command.hpp).
struct CommandInfo {
  const char* name;  // "field": run as `larmor field`
  const char* doc;   // shown in `larmor --help`; may span lines
  std::unique_ptr<Command> (*create)();
};

namespace detail {
// Each plugin's own list of stages (hidden visibility: never shared between plugins).
__attribute__((visibility("hidden"))) inline std::vector<StageInfo>& plugin_stages() {
  static std::vector<StageInfo> stages;
  return stages;
}
struct StageRegistrar {
  explicit StageRegistrar(StageInfo info) { plugin_stages().push_back(info); }
};
__attribute__((visibility("hidden"))) inline std::vector<CommandInfo>& plugin_commands() {
  static std::vector<CommandInfo> commands;
  return commands;
}
struct CommandRegistrar {
  explicit CommandRegistrar(CommandInfo info) { plugin_commands().push_back(info); }
};
}  // namespace detail

}  // namespace larmor

extern "C" {
struct LarmorPluginEntry {
  int entry_layout;     // first, so a host can read it from any plugin
  const char* abi_tag;  // LARMOR_SDK_ABI_TAG as the plugin was compiled
  const char* plugin_name;
  const char* plugin_version;
  const larmor::StageInfo* stages;
  std::size_t stage_count;
  const larmor::CommandInfo* commands;
  std::size_t command_count;
};
using LarmorPluginEntryFunction = const LarmorPluginEntry* (*)();
}

#define LARMOR_PLUGIN_ENTRY_SYMBOL "larmor_plugin_entry"
// The layout of LarmorPluginEntry: its first field, readable from a plugin of any SDK version
// before anything else is touched.
#define LARMOR_PLUGIN_ENTRY_LAYOUT 3

#define LARMOR_DETAIL_CONCAT2(a, b) a##b
#define LARMOR_DETAIL_CONCAT(a, b) LARMOR_DETAIL_CONCAT2(a, b)
#define LARMOR_STAGE(Class, type_name, doc_line)                                            \
  namespace {                                                                               \
  const ::larmor::detail::StageRegistrar LARMOR_DETAIL_CONCAT(larmor_registrar_, __LINE__){ \
      ::larmor::StageInfo{type_name, doc_line, []() -> std::unique_ptr<::larmor::Stage> {   \
                            return std::make_unique<Class>();                               \
                          }}};                                                              \
  }
#define LARMOR_COMMAND(Class, command_name, doc_text)                                            \
  namespace {                                                                                    \
  const ::larmor::detail::CommandRegistrar LARMOR_DETAIL_CONCAT(larmor_command_, __LINE__){      \
      ::larmor::CommandInfo{command_name, doc_text, []() -> std::unique_ptr<::larmor::Command> { \
                              return std::make_unique<Class>();                                  \
                            }}};                                                                 \
  }
