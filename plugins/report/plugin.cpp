// The report plugin: tables that put a reduction's results beside truth and the thesis.
#include "larmor/plugin_entry.hpp"

LARMOR_PLUGIN("0.1.0")
