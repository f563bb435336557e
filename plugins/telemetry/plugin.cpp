// The telemetry plugin: readers for the flight folder formats of docs/formats.md.
#include "larmor/plugin_entry.hpp"

LARMOR_PLUGIN("0.1.0")
