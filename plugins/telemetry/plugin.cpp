// The telemetry plugin: readers for the flight folder formats of docs/formats.md.
#include "larmor/plugin.hpp"

LARMOR_PLUGIN("0.1.0")
