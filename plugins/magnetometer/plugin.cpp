// The magnetometer plugin: scalar magnetometer with bias coil, reduced per spin.
#include "larmor/plugin.hpp"

LARMOR_PLUGIN("0.1.0")
