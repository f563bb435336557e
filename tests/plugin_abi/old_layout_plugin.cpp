// A plugin of an older SDK generation: its entry record has layout 2 (no commands). The host
// reads only the first field and refuses it before touching the rest.
extern "C" {
struct OldLarmorPluginEntry {
  int entry_layout;
  const char* abi_tag;
};
__attribute__((visibility("default"))) const OldLarmorPluginEntry* larmor_plugin_entry() {
  static const OldLarmorPluginEntry entry{2, "sdk-old"};
  return &entry;
}
}
