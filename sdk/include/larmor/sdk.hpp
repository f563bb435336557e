#pragma once
// The SDK core: everything every plugin needs to declare and register stages. Domain types
// come from the domain libraries' headers (larmor/geo/, larmor/flight/, larmor/physics/),
// included where they are used, with the library linked (`larmor_add_plugin(... LIBRARIES
// Larmor::flight)`).
#include "larmor/atomic_file.hpp"
#include "larmor/context.hpp"
#include "larmor/csv.hpp"
#include "larmor/document.hpp"
#include "larmor/parameter.hpp"
#include "larmor/plugin.hpp"
#include "larmor/port.hpp"
#include "larmor/product.hpp"
#include "larmor/schema.hpp"
#include "larmor/stage.hpp"
#include "larmor/table.hpp"
