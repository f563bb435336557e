// starsensor.catalogue: the star catalogue the simulator and the reduction share (BSC5 from
// Debian's xplanet package by default; any file in its layout with `path`).

#include "larmor/flight/stars.hpp"
#include "larmor/sdk.hpp"

namespace larmor::starsensor {

class Catalogue final : public Stage {
 public:
  Output<StarCatalogue> catalogue{this, "catalogue",
                                  "bsn, name, V_mag, ra_deg, de_deg (J2000, no proper motion)"};
  Param<Path> path{this,
                   {.name = "path",
                    .doc = "catalogue in the xplanet BSC5 layout (Dec deg, RA hours, Mag, "
                           "\"Name\", BSN, HD, SAO)",
                    .default_value = Path{debian_bsc5_path}}};
  Param<double> faintest{this,
                         {.name = "faintest_V_mag",
                          .unit = "mag",
                          .doc = "keep the stars of this V magnitude or brighter",
                          .default_value = 6.5}};

  void run(StageContext& context) override {
    auto stars = read_star_catalogue(path().value, faintest());
    context.record_input_file(path().value);
    context.info("{}: {} stars to V {}", path().value.string(), stars->rows(), faintest());
    catalogue.put(std::move(stars));
  }
};

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::Catalogue,
             "starsensor.catalogue",
             "Star catalogue in the xplanet BSC5 layout (default: Debian's BSC5)");
