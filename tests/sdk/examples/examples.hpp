#pragma once
// What every example of sdk/README.md includes: the SDK core, the flight products and the
// quantities table (an out-of-tree plugin includes the same headers).

#include <algorithm>
#include <cstdint>
#include <memory>
#include <numeric>
#include <string>
#include <string_view>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/plugin.hpp"
#include "larmor/sdk.hpp"
