// The field-model plugin: geomagnetic field models a pipeline swaps per flight, their
// perturbations (field-aligned sheet currents), and the comparison of models along a flight.
#include "larmor/plugin_entry.hpp"

LARMOR_PLUGIN("0.1.0")
