// The simulation plugin: builds a flight folder (formats.md) and its truth files from a
// scenario, with the SDK's forward models, so every reduction can be scored against truth.
#include "larmor/plugin_entry.hpp"

LARMOR_PLUGIN("0.1.0")
