// starsensor.identify: each pulse's catalogue star, lost in space by default or inside the
// magnetometer's prior on C (physics.md sec. 5.1, "Identification"; the method is README.md).
//
// A single slit gives only transit times. The stage finds the spin period in the pulse train,
// the spin axis whose catalogue pattern of azimuths and magnitudes matches a spin, verifies the
// match by the probability that it is chance, and tracks the attitude along the flight with
// windowed fits of the sec. 3 model, assigning each pulse to its star within a few timing
// sigmas. Blends and the photometric zero point A0 (pulse area = A0 10^(-0.4 V)) come last.
// Without a credible match every pulse gets bsn 0 and the table is marked undetermined, with
// the false-alarm probability of the best match found: never a wrong identification passed on.

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "identify_method.hpp"
#include "larmor/flight/coning.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/spin.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/geo/celestial.hpp"
#include "larmor/sdk.hpp"

namespace larmor::starsensor {

class Identify final : public Stage {
 public:
  Input<TimedStarPulses> pulses{
      this,
      "pulses",
      "pulses on payload time; flagged rows are passed on unmatched",
      {TimedStarPulses::t_s, TimedStarPulses::sigma_t_s, TimedStarPulses::amplitude,
       TimedStarPulses::sigma_amplitude.optional(), TimedStarPulses::t_rx_s.optional()}};
  Input<StarCatalogue> catalogue{this, "catalogue", "star catalogue (to V 6.5 for the blends)"};
  Input<FlightMeta> flight{this, "flight", "flight metadata: the star_sensor block"};
  OptionalInput<ConingCenter> center{
      this,
      "center",
      "the magnetometer's C: when connected, the spin axis is searched only near it",
      {ConingCenter::t_s, ConingCenter::ra, ConingCenter::de}};
  OptionalInput<ConingParameters> coning{this,
                                         "coning",
                                         "the magnetometer's coning: rho widens the prior's cap",
                                         {ConingParameters::rho}};
  Output<StarIdentification> identification{
      this, "identification",
      "one row per input pulse: bsn (0 unmatched), V, RA/DE, blend, false-alarm probability"};
  Output<Quantities> quantities{
      this, "quantities",
      "identified fraction, false-alarm probability, A0 and spin period of the match"};

  Param<double> window{this,
                       {.name = "window_s",
                        .unit = "s",
                        .doc = "data the lost-in-space search uses",
                        .default_value = 10.0,
                        .min = 1.0}};
  Param<double> period_min{this,
                           {.name = "spin_period_min_s",
                            .unit = "s",
                            .doc = "shortest spin period searched",
                            .default_value = 0.05,
                            .min = 1e-3}};
  Param<double> period_max{this,
                           {.name = "spin_period_max_s",
                            .unit = "s",
                            .doc = "longest spin period searched (at most half the window)",
                            .default_value = 3.0,
                            .min = 1e-3}};
  Param<double> axis_step{this,
                          {.name = "coarse_axis_step_deg",
                           .unit = "deg",
                           .doc = "spacing of the coarse grid of spin axes",
                           .default_value = 1.4,
                           .min = 0.1,
                           .max = 10.0}};
  Param<std::int64_t> pattern_pulses{
      this,
      {.name = "pattern_pulses",
       .doc = "brightest pulses of a spin that the coarse search matches",
       .default_value = std::int64_t{25},
       .min = 8.0}};
  Param<double> false_alarm{this,
                            {.name = "false_alarm_limit",
                             .doc = "a match is credible when its chance probability (with the "
                                    "look-elsewhere factor of the search) is below this",
                             .default_value = 1e-6,
                             .min = 0.0,
                             .max = 1.0}};
  Param<double> timing_sigmas{this,
                              {.name = "timing_sigmas",
                               .doc = "a pulse is its star's when within this many sigmas "
                                      "(pulse and model) of the predicted transit",
                               .default_value = 5.0,
                               .min = 1.0}};
  Param<double> track_window{this,
                             {.name = "track_window_s",
                              .unit = "s",
                              .doc = "span of each windowed attitude fit along the flight",
                              .default_value = 10.0,
                              .min = 1.0}};
  Param<std::int64_t> attempts{
      this,
      {.name = "max_attempts",
       .doc = "lost-in-space windows tried, one after the other, before the "
              "identification is undetermined",
       .default_value = std::int64_t{6},
       .min = 1.0}};
  Param<double> prior_radius{this,
                             {.name = "prior_radius_deg",
                              .unit = "deg",
                              .doc = "with a center input: radius of the cap searched around C "
                                     "(rho added)",
                              .default_value = 5.0,
                              .min = 0.0}};
  Param<double> blend_ratio{this,
                            {.name = "blend_flux_ratio",
                             .doc = "a pulse is a blend when the catalogue transits (to the "
                                    "catalogue's limit) overlapping its star carry this share of "
                                    "its flux",
                             .default_value = 0.05,
                             .min = 0.0}};
  Param<double> default_sigma{this,
                              {.name = "default_sigma_t_s",
                               .unit = "s",
                               .doc = "timing sigma for a pulse whose own is missing or not "
                                      "positive",
                               .default_value = 2e-5,
                               .min = 0.0}};

  void run(StageContext& context) override {
    const auto& input = pulses.get();
    const std::size_t n = input.rows();
    auto table = identification.make();
    QuantitiesBuilder q("starsensor.identify");

    // Every row passes through, unmatched until shown otherwise.
    const auto t = input[TimedStarPulses::t_s];
    const auto sigma = input[TimedStarPulses::sigma_t_s];
    const auto amplitude = input[TimedStarPulses::amplitude];
    std::vector<std::int64_t> bsn(n, 0), blend(n, 0);
    std::vector<double> V(n, no_value), ra(n, no_value), de(n, no_value), fap(n, 1.0);
    std::vector<std::uint32_t> flags(n, star_id_flag::unmatched);

    if (n == 0) {
      context.info("no star data: no pulses");
      finish(*table, input, bsn, V, ra, de, blend, fap, flags);
      table->metadata["status"] = std::string(star_status::no_star_data);
      identification.put(std::move(table));
      quantities.put(undetermined(q).build());
      return;
    }
    const auto& meta = flight.get();
    if (!meta.star_sensor)
      throw DataError(
          fmt::format("flight '{}': pulses given but flight.yaml has no star_sensor "
                      "block (eta_deg, fov_deg, slit_width_deg)",
                      meta.name));
    const auto& sensor = *meta.star_sensor;
    identification::SlitGeometry slit{
        .polar_min = (sensor.eta_deg - 0.5 * sensor.fov_deg) * deg_to_rad,
        .polar_max = (sensor.eta_deg + 0.5 * sensor.fov_deg) * deg_to_rad,
        .width = sensor.slit_width_deg * deg_to_rad};

    // Good rows in time order; upstream flags, non-finite values, duplicates are excluded.
    const auto sigma_amplitude = input.find(TimedStarPulses::sigma_amplitude);
    std::vector<identification::Pulse> good;
    std::size_t excluded = 0, duplicates = 0, reordered = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (input.flags()[i] != 0 || !std::isfinite(t[i]) || !std::isfinite(amplitude[i]) ||
          !(amplitude[i] > 0)) {
        flags[i] |= star_id_flag::excluded;
        ++excluded;
        continue;
      }
      const double s = std::isfinite(sigma[i]) && sigma[i] > 0 ? sigma[i] : default_sigma();
      good.push_back(
          {t[i], s, amplitude[i], sigma_amplitude ? (*sigma_amplitude)[i] : no_value, i});
    }
    for (std::size_t k = 1; k < good.size(); ++k)
      if (good[k].t_s < good[k - 1].t_s) ++reordered;
    std::stable_sort(good.begin(), good.end(),
                     [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
    {
      std::vector<identification::Pulse> unique;
      for (const auto& p : good) {
        if (!unique.empty() && std::abs(p.t_s - unique.back().t_s) < 1e-9) {
          flags[p.row] |= star_id_flag::excluded;
          ++duplicates;
          continue;
        }
        unique.push_back(p);
      }
      good.swap(unique);
    }
    if (excluded + duplicates > 0 || reordered > 0)
      context.warn(
          "{} pulse rows excluded (flagged upstream or not finite), {} "
          "duplicates excluded, {} out of time order sorted",
          excluded, duplicates, reordered);

    // The catalogue, brightest first.
    const auto& stars = catalogue.get();
    std::vector<identification::Star> sky;
    {
      const auto numbers = stars[StarCatalogue::bsn];
      const auto mags = stars[StarCatalogue::V_mag];
      const auto ras = stars[StarCatalogue::ra_deg];
      const auto des = stars[StarCatalogue::de_deg];
      for (std::size_t i = 0; i < stars.rows(); ++i) {
        if (!std::isfinite(mags[i]) || !std::isfinite(ras[i]) || !std::isfinite(des[i])) continue;
        sky.push_back({numbers[i], mags[i], ras[i], des[i],
                       geo::unit_vector({ras[i] * deg_to_rad, des[i] * deg_to_rad})});
      }
      std::stable_sort(sky.begin(), sky.end(),
                       [](const auto& a, const auto& b) { return a.V_mag < b.V_mag; });
    }

    identification::Settings settings;
    settings.window_s = window();
    settings.spin_period_min_s = period_min();
    settings.spin_period_max_s = period_max();
    settings.coarse_axis_step = axis_step() * deg_to_rad;
    settings.pattern_pulses = static_cast<int>(pattern_pulses());
    settings.false_alarm_limit = false_alarm();
    settings.timing_sigmas = timing_sigmas();
    settings.track_window_s = track_window();
    settings.max_attempts = static_cast<int>(attempts());
    settings.blend_flux_ratio = blend_ratio();
    if (const auto* c = center.get(); c && c->rows() > 0) {
      const double ra_c = c->value(ConingCenter::ra), de_c = c->value(ConingCenter::de);
      if (std::isfinite(ra_c) && std::isfinite(de_c)) {
        double rho = 0;
        if (const auto* k = coning.get();
            k && k->rows() > 0 && std::isfinite(k->value(ConingParameters::rho)))
          rho = std::abs(k->value(ConingParameters::rho));
        settings.prior_axis = geo::unit_vector({ra_c * deg_to_rad, de_c * deg_to_rad});
        settings.prior_radius = (prior_radius() + rho) * deg_to_rad;
        context.info("prior: spin axis within {:.2f} deg of C (RA {:.2f}, DE {:.2f})",
                     prior_radius() + rho, ra_c, de_c);
      }
    }

    const auto result = identification::identify(good, sky, slit, settings);

    std::size_t matched = 0, blends = 0;
    if (result.identified) {
      for (std::size_t k = 0; k < good.size(); ++k) {
        const auto& r = result.pulses[k];
        const std::size_t row = good[k].row;
        if (r.star < 0) continue;
        const auto& star = sky[static_cast<std::size_t>(r.star)];
        bsn[row] = star.bsn;
        V[row] = star.V_mag;
        ra[row] = star.ra_deg;
        de[row] = star.de_deg;
        blend[row] = r.blend ? 1 : 0;
        fap[row] = r.false_alarm_probability;
        flags[row] = r.blend ? star_id_flag::blend : 0;
        ++matched;
        blends += r.blend ? 1 : 0;
      }
    }
    finish(*table, input, bsn, V, ra, de, blend, fap, flags);
    table->metadata["false_alarm_probability"] =
        fmt::format("{:.3g}", result.false_alarm_probability);
    if (result.identified) {
      table->metadata["status"] = std::string(star_status::identified);
      table->metadata["A0"] = fmt::format("{:.6g}", result.zero_point);
      table->metadata["spin_period_s"] = fmt::format("{:.9f}", result.spin_period_s);
      context.info(
          "identified {} of {} pulses ({} blends), false-alarm probability {:.2g}, spin period "
          "{:.6f} s, A0 {:.4g}",
          matched, good.size(), blends, result.false_alarm_probability, result.spin_period_s,
          result.zero_point);
      const double fraction = good.empty() ? 0.0 : static_cast<double>(matched) / good.size();
      q.measured("star_identified_fraction", fraction, no_value, "")
          .measured("star_id_false_alarm_probability", result.false_alarm_probability, no_value, "")
          .measured("star_A0", result.zero_point, no_value, "detector*s")
          .measured("star_spin_period", result.spin_period_s, no_value, "s");
    } else {
      table->metadata["status"] = std::string(star_status::undetermined);
      context.warn(
          "star identification undetermined ({}): best false-alarm "
          "probability {:.2g}; every pulse left unmatched",
          result.message, result.false_alarm_probability);
      undetermined(q);
    }
    identification.put(std::move(table));
    quantities.put(q.build());
  }

 private:
  static constexpr double deg_to_rad = 3.14159265358979323846 / 180.0;

  static QuantitiesBuilder& undetermined(QuantitiesBuilder& q) {
    return q.undetermined("star_identified_fraction", "")
        .undetermined("star_id_false_alarm_probability", "")
        .undetermined("star_A0", "detector*s")
        .undetermined("star_spin_period", "s");
  }

  static void finish(StarIdentification& table,
                     const TimedStarPulses& input,
                     std::vector<std::int64_t>& bsn,
                     std::vector<double>& V,
                     std::vector<double>& ra,
                     std::vector<double>& de,
                     std::vector<std::int64_t>& blend,
                     std::vector<double>& fap,
                     std::vector<std::uint32_t>& flags) {
    const auto t = input[TimedStarPulses::t_s];
    const auto sigma = input[TimedStarPulses::sigma_t_s];
    const auto amplitude = input[TimedStarPulses::amplitude];
    table.set(StarIdentification::t_s, std::vector<double>(t.begin(), t.end()));
    table.set(StarIdentification::sigma_t_s, std::vector<double>(sigma.begin(), sigma.end()));
    table.set(StarIdentification::amplitude,
              std::vector<double>(amplitude.begin(), amplitude.end()));
    if (const auto t_rx = input.find(TimedStarPulses::t_rx_s))
      table.set(StarIdentification::t_rx_s, std::vector<double>(t_rx->begin(), t_rx->end()));
    table.set(StarIdentification::bsn, std::move(bsn));
    table.set(StarIdentification::V_mag, std::move(V));
    table.set(StarIdentification::ra_deg, std::move(ra));
    table.set(StarIdentification::de_deg, std::move(de));
    table.set(StarIdentification::blend, std::move(blend));
    table.set(StarIdentification::false_alarm_probability, std::move(fap));
    table.set_flags(std::move(flags));
    table.always_write_flags = true;
  }
};

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::Identify,
             "starsensor.identify",
             "Each star pulse's catalogue star: lost in space, or with the magnetometer's prior");
