// A plugin that claims to be built against the next SDK ABI version, so the host must refuse
// it, naming the file and both versions, and carry on without it.
#include "larmor/plugin.hpp"

extern "C" __attribute__((visibility("default"))) const LarmorPluginEntry* larmor_plugin_entry() {
  static const LarmorPluginEntry entry{LARMOR_SDK_ABI_VERSION + 1, "wrong_abi", "0.0.0", nullptr,
                                       0};
  return &entry;
}
