// Placeholder until the fit lands (helper "fgfit"): it reports every zone as unsolved.
#include "calibration_fit.hpp"

namespace larmor_fluxgate {

ZoneFit fit_zone(const ZoneSamples&, const ApparentSpin& apparent, const FitOptions&) {
  ZoneFit fit;
  fit.t_ref_s = apparent.t_ref_s;
  fit.reason = "the calibration fit is not built yet";
  return fit;
}

}  // namespace larmor_fluxgate
