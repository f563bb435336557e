#pragma once
// Registration of stages and the plugin's C entry point.
//
// In each stage's file:   LARMOR_STAGE(FlightFolder, "telemetry.flight_folder", "one-line doc");
// In one file per plugin: LARMOR_PLUGIN("0.1.0");
//
// The entry point `larmor_plugin_entry` is the only symbol a plugin exports. Its first field
// is the SDK ABI version the plugin was built against, readable before anything else is
// touched; the host refuses a plugin whose version differs from its own.

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "larmor/stage.hpp"
#include "larmor/version.hpp"

namespace larmor {

struct StageInfo {
  const char* type;  // "family.name"
  const char* doc;   // one line
  std::unique_ptr<Stage> (*create)();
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
}  // namespace detail

}  // namespace larmor

extern "C" {
struct LarmorPluginEntry {
  int abi_version;  // first, so a host can read it from any plugin
  const char* plugin_name;
  const char* plugin_version;
  const larmor::StageInfo* stages;
  std::size_t stage_count;
};
using LarmorPluginEntryFunction = const LarmorPluginEntry* (*)();
}

#define LARMOR_PLUGIN_ENTRY_SYMBOL "larmor_plugin_entry"

#define LARMOR_DETAIL_CONCAT2(a, b) a##b
#define LARMOR_DETAIL_CONCAT(a, b) LARMOR_DETAIL_CONCAT2(a, b)
#define LARMOR_STAGE(Class, type_name, doc_line)                                            \
  namespace {                                                                               \
  const ::larmor::detail::StageRegistrar LARMOR_DETAIL_CONCAT(larmor_registrar_, __LINE__){ \
      ::larmor::StageInfo{type_name, doc_line, []() -> std::unique_ptr<::larmor::Stage> {   \
                            return std::make_unique<Class>();                               \
                          }}};                                                              \
  }

#ifndef LARMOR_PLUGIN_NAME
#define LARMOR_PLUGIN_NAME "unnamed"
#endif

#define LARMOR_PLUGIN(version_text)                                                                \
  extern "C" __attribute__((visibility("default"))) const LarmorPluginEntry*                       \
  larmor_plugin_entry() {                                                                          \
    static const LarmorPluginEntry entry{LARMOR_SDK_ABI_VERSION, LARMOR_PLUGIN_NAME, version_text, \
                                         ::larmor::detail::plugin_stages().data(),                 \
                                         ::larmor::detail::plugin_stages().size()};                \
    return &entry;                                                                                 \
  }
