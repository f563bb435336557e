// The current-sheet plugin: field-aligned sheet currents from Delta phi_c and from the vector
// field (physics.md sec. 4.5, 6).
#include "larmor/plugin_entry.hpp"

LARMOR_PLUGIN("0.1.0")
