#pragma once
// The plugin's entry point, LARMOR_PLUGIN("version"), written once per plugin. It carries the
// ABI tag (version.hpp), which changes with every SDK header: only the file that expands this
// macro has to be recompiled when it does.

#include "larmor/plugin.hpp"
#include "larmor/version.hpp"

#ifndef LARMOR_PLUGIN_NAME
#define LARMOR_PLUGIN_NAME "unnamed"
#endif

#define LARMOR_PLUGIN(version_text)                                                   \
  extern "C" __attribute__((visibility("default"))) const LarmorPluginEntry*          \
  larmor_plugin_entry() {                                                             \
    static const LarmorPluginEntry entry{LARMOR_PLUGIN_ENTRY_LAYOUT,                  \
                                         LARMOR_SDK_ABI_TAG,                          \
                                         LARMOR_PLUGIN_NAME,                          \
                                         version_text,                                \
                                         ::larmor::detail::plugin_stages().data(),    \
                                         ::larmor::detail::plugin_stages().size(),    \
                                         ::larmor::detail::plugin_commands().data(),  \
                                         ::larmor::detail::plugin_commands().size()}; \
    return &entry;                                                                    \
  }
