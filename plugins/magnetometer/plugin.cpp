// The magnetometer plugin: scalar magnetometer with bias coil, reduced per spin.
#include "larmor/plugin_entry.hpp"

LARMOR_PLUGIN("0.1.0")
