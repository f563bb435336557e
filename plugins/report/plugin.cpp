// The report plugin: the summary that puts every family's quantities beside truth and a
// reference file, the simulator truth and the per-spin scores as quantities.
#include "larmor/plugin_entry.hpp"

LARMOR_PLUGIN("0.2.0")
