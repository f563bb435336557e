// The fluxgate plugin's entry point: exactly one file per plugin holds LARMOR_PLUGIN. Each stage
// registers itself in its own file with LARMOR_STAGE.
#include "larmor/plugin_entry.hpp"

LARMOR_PLUGIN("0.1.0")
