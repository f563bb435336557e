// A plugin written as LARMOR_PLUGIN would, but with the ABI tag of another SDK (its headers
// changed): the host must refuse it, naming the file and both tags, and carry on without it.
#include "larmor/plugin_entry.hpp"

extern "C" __attribute__((visibility("default"))) const LarmorPluginEntry* larmor_plugin_entry() {
  static const LarmorPluginEntry entry{LARMOR_PLUGIN_ENTRY_LAYOUT,
                                       "sdk-0000000000000000/" LARMOR_DETAIL_CXX_ABI
                                       "/" LARMOR_DETAIL_STDLIB_ABI,
                                       "wrong_abi",
                                       "0.0.0",
                                       nullptr,
                                       0,
                                       nullptr,
                                       0};
  return &entry;
}
