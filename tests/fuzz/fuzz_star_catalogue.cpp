// Fuzz target: the star catalogue in the xplanet BSC5 layout, read by read_star_catalogue
// (the starsensor.catalogue stage's reader). Its promises are checked on every catalogue it
// returns: a finite V magnitude, RA in [0, 360) deg, Dec in [-90, 90] deg, a positive BSN.

#include <cmath>

#include "fuzz_support.hpp"
#include "larmor/flight/stars.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "catalogue.bsc");
  std::shared_ptr<StarCatalogue> stars;
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(file, stars = read_star_catalogue(file, 6.5));
  if (!stars) return 0;
  const auto bsn = (*stars)[StarCatalogue::bsn];
  const auto mag = (*stars)[StarCatalogue::V_mag];
  const auto ra = (*stars)[StarCatalogue::ra_deg];
  const auto de = (*stars)[StarCatalogue::de_deg];
  for (std::size_t i = 0; i < stars->rows(); ++i) {
    fuzz::require(bsn[i] >= 1, "a BSN below 1");
    fuzz::require(std::isfinite(mag[i]) && mag[i] <= 6.5, "a V magnitude not finite or too faint");
    fuzz::require(ra[i] >= 0 && ra[i] < 360, "RA outside [0, 360) deg");
    fuzz::require(std::abs(de[i]) <= 90, "Dec outside [-90, 90] deg");
  }
  return 0;
}
