// The star-sensor plugin: from the raw detector stream or the ground station's pulse list to
// identified stars and the attitude (physics.md sec. 5, 5.1; method in README.md).
#include "larmor/plugin_entry.hpp"

LARMOR_PLUGIN("0.1.0")
