#pragma once
// Everything a plugin author needs.
#include "larmor/context.hpp"
#include "larmor/csv.hpp"
#include "larmor/fieldmodel.hpp"
#include "larmor/flight.hpp"
#include "larmor/parameter.hpp"
#include "larmor/plugin.hpp"
#include "larmor/port.hpp"
#include "larmor/product.hpp"
#include "larmor/stage.hpp"
#include "larmor/table.hpp"
#include "larmor/version.hpp"
