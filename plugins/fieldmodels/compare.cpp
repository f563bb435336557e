// fieldmodels.compare: several field models side by side along a flight, in the form of the
// thesis's Table 3-1 (F, D, I at given flight times, and the dip rate), and each model's
// differences from the first.
//
// The dip rate dI/dt is the total time derivative at the payload: the field is evaluated at the
// moving position and the advancing year, and differenced centrally in flight time over
// +-dip_rate_step_s (one-sided where the trajectory ends), so it includes the motion through
// the field's gradient as well as any secular variation. The default 1 s matches the radar's
// 1 Hz fixes, between which the trajectory is interpolated linearly: a shorter step would
// difference across a single linear segment and see its velocity jumps.

#include <algorithm>
#include <cmath>
#include <vector>

#include "comparison.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/physics/polynomial.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"

namespace larmor::fieldmodels {

namespace {

using units::degree;
namespace column = comparison;
constexpr double most_samples_per_model = 1e6;

// One model's values along the flight.
struct Track {
  std::vector<double> year, F_nT, D_deg, I_deg, dI_dt_deg_per_s;
};

}  // namespace

class Compare final : public Stage {
 public:
  InputList<FieldModel> models{this, "models",
                               "field models to compare; differences are from the first"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (launch_utc, for the year)"};
  Output<Table> comparison{this, "comparison", "F, D, I and dip rate per model and time",
                           column::values_schema()};
  Output<Table> differences{this, "differences", "each model after the first minus the first",
                            column::differences_schema()};

  Param<double> step{this,
                     {.name = "step_s",
                      .unit = "s",
                      .doc = "flight-time step between rows",
                      .default_value = 10.0,
                      .min = 0.0}};
  Param<double> t_begin{this,
                        {.name = "t_begin_s",
                         .unit = "s",
                         .doc = "first flight time (default: the trajectory's first)",
                         .optional = true}};
  Param<double> t_end{this,
                      {.name = "t_end_s",
                       .unit = "s",
                       .doc = "last flight time (default: the trajectory's last)",
                       .optional = true}};
  Param<double> dip_rate_step{this,
                              {.name = "dip_rate_step_s",
                               .unit = "s",
                               .doc = "half-width of the central difference for dI_dt",
                               .default_value = 1.0,
                               .min = 0.0}};

  void run(StageContext& context) override {
    const auto& track = trajectory.get();
    const double first = track.first_time_s(), last = track.last_time_s();
    const double begin_s = t_begin.get().value_or(first);
    const double end_s = t_end.get().value_or(last);
    check_span(begin_s, end_s, first, last);
    const geo::FlightClock clock = flight->clock();
    const double half_width_s = dip_rate_step();
    // The dip rate's differences reach half_width_s beyond the rows, within the trajectory.
    const double field_begin_s = std::max(first, begin_s - half_width_s);
    const double field_end_s = std::min(last, end_s + half_width_s);

    const auto rows = static_cast<std::size_t>(std::floor((end_s - begin_s) / step() + 1e-9)) + 1;
    std::vector<double> times(rows);
    std::vector<geo::Geodetic> positions(rows);
    for (std::size_t k = 0; k < rows; ++k) {
      times[k] = std::min(begin_s + static_cast<double>(k) * step(), end_s);
      positions[k] = track.geodetic_at(times[k]);
    }

    track.warn_interpolation_across_gaps(context, begin_s, end_s, "comparison rows");
    std::vector<Track> tracks;
    for (std::size_t i = 0; i < models.size(); ++i) {
      const FlightField field(models[i], clock, field_begin_s, field_end_s, context);
      const auto position = track.cursor();
      auto dip_at = [&](double t) {
        const auto sample = field.at(t, position.geodetic_at(t));
        return field_elements(sample.field.ned_nT).I_rad;
      };
      Track values;
      for (std::size_t k = 0; k < rows; ++k) {
        const double t = times[k];
        const auto elements = field_elements(field.at(t, positions[k]).field.ned_nT);
        const double t_low = std::max(field_begin_s, t - half_width_s);
        const double t_high = std::min(field_end_s, t + half_width_s);
        const double dip_rate = (dip_at(t_high) - dip_at(t_low)) / (t_high - t_low);
        if (!std::isfinite(elements.F_nT) || !std::isfinite(elements.D_rad) ||
            !std::isfinite(elements.I_rad) || !std::isfinite(dip_rate))
          throw DataError(fmt::format("field model '{}' ({}) gives a non-finite field at t = {} s",
                                      models[i].info().name, models.source(i), t));
        values.year.push_back(field.decimal_year(t));
        values.F_nT.push_back(elements.F_nT);
        values.D_deg.push_back(elements.D_rad / degree);
        values.I_deg.push_back(elements.I_rad / degree);
        values.dI_dt_deg_per_s.push_back(dip_rate / degree);
      }
      tracks.push_back(std::move(values));
    }

    auto table = comparison.make();
    auto difference_table = differences.make();
    fill_comparison(*table, times, positions, tracks);
    fill_differences(*difference_table, times, tracks);
    summarise(*table, times, tracks, context);
    difference_table->metadata["reference_model"] = models.source(0);
    comparison.put(std::move(table));
    differences.put(std::move(difference_table));
  }

 private:
  void check_span(double begin_s, double end_s, double first, double last) const {
    if (!(step() > 0)) throw DataError(fmt::format("step_s is {}: expected > 0 s", step()));
    if (!(dip_rate_step() > 0))
      throw DataError(fmt::format("dip_rate_step_s is {}: expected > 0 s", dip_rate_step()));
    if (!(begin_s >= first && begin_s <= last))
      throw DataError(fmt::format(
          "t_begin_s ({} s) is outside the trajectory: expected a flight time in [{}, {}] s",
          begin_s, first, last));
    if (!(end_s >= first && end_s <= last))
      throw DataError(fmt::format(
          "t_end_s ({} s) is outside the trajectory: expected a flight time in [{}, {}] s", end_s,
          first, last));
    if (!(end_s > begin_s))
      throw DataError(
          fmt::format("t_end_s ({} s) is not after t_begin_s ({} s): expected "
                      "t_begin_s < t_end_s",
                      end_s, begin_s));
    if ((end_s - begin_s) / step() > most_samples_per_model)
      throw DataError(
          fmt::format("step_s ({} s) makes more than {:g} rows per model over {} s: "
                      "expected a larger step",
                      step(), most_samples_per_model, end_s - begin_s));
  }

  void fill_comparison(Table& table,
                       const std::vector<double>& times,
                       const std::vector<geo::Geodetic>& positions,
                       const std::vector<Track>& tracks) const {
    std::vector<std::string> source, name;
    std::vector<double> t_s, year, lat, lon, height, F, D, I, dI_dt;
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      for (std::size_t k = 0; k < times.size(); ++k) {
        source.push_back(models.source(i));
        name.push_back(models[i].info().name);
        t_s.push_back(times[k]);
        year.push_back(tracks[i].year[k]);
        lat.push_back(positions[k].latitude / degree);
        lon.push_back(positions[k].longitude / degree);
        height.push_back(positions[k].height);
        F.push_back(tracks[i].F_nT[k]);
        D.push_back(tracks[i].D_deg[k]);
        I.push_back(tracks[i].I_deg[k]);
        dI_dt.push_back(tracks[i].dI_dt_deg_per_s[k]);
      }
    }
    table.set(column::model, std::move(source))
        .set(column::model_name, std::move(name))
        .set(column::t_s, std::move(t_s))
        .set(column::year, std::move(year))
        .set(column::lat_deg, std::move(lat))
        .set(column::lon_deg, std::move(lon))
        .set(column::height_m, std::move(height))
        .set(column::F_nT, std::move(F))
        .set(column::D_deg, std::move(D))
        .set(column::I_deg, std::move(I))
        .set(column::dI_dt_deg_per_s, std::move(dI_dt));
  }

  void fill_differences(Table& table,
                        const std::vector<double>& times,
                        const std::vector<Track>& tracks) const {
    std::vector<std::string> source, name;
    std::vector<double> t_s, dF, dD, dI, d_dI_dt;
    const Track& reference = tracks.front();
    for (std::size_t i = 1; i < tracks.size(); ++i) {
      for (std::size_t k = 0; k < times.size(); ++k) {
        source.push_back(models.source(i));
        name.push_back(models[i].info().name);
        t_s.push_back(times[k]);
        dF.push_back(tracks[i].F_nT[k] - reference.F_nT[k]);
        dD.push_back(geo::wrap_180(tracks[i].D_deg[k] - reference.D_deg[k]));
        dI.push_back(tracks[i].I_deg[k] - reference.I_deg[k]);
        d_dI_dt.push_back(tracks[i].dI_dt_deg_per_s[k] - reference.dI_dt_deg_per_s[k]);
      }
    }
    table.set(column::model, std::move(source))
        .set(column::model_name, std::move(name))
        .set(column::t_s, std::move(t_s))
        .set(column::dF_nT, std::move(dF))
        .set(column::dD_deg, std::move(dD))
        .set(column::dI_deg, std::move(dI))
        .set(column::d_dI_dt_deg_per_s, std::move(d_dI_dt));
  }

  void summarise(Table& table,
                 const std::vector<double>& times,
                 const std::vector<Track>& tracks,
                 StageContext& context) const {
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      const auto& values = tracks[i];
      const auto mean = [](const std::vector<double>& v) {
        double sum = 0;
        for (double x : v) sum += x;
        return sum / static_cast<double>(v.size());
      };
      // The least-squares line; through two rows it is the line through them (the SDK's fit
      // wants a residual degree of freedom).
      const bool enough = times.size() >= 2;
      const double slope = !enough ? 0.0
                           : times.size() == 2
                               ? (values.I_deg[1] - values.I_deg[0]) / (times[1] - times[0])
                               : physics::fit_polynomial(times, values.I_deg, 1).coefficients[1];
      const auto slope_text =
          enough ? fmt::format("{:.4e} deg/s", slope) : std::string("n/a (one row)");
      context.info(
          "{} ({}): {} rows, {}-{} s; mean F {:.1f} nT, D {:.3f} deg, I {:.3f} deg; "
          "mean dip rate (least-squares slope of I) {}",
          models.source(i), models[i].info().name, times.size(), times.front(), times.back(),
          mean(values.F_nT), mean(values.D_deg), mean(values.I_deg), slope_text);
      if (enough)
        table.metadata["dip_rate_slope_deg_per_s." + models.source(i)] =
            fmt::format("{:.9e}", slope);
    }
  }
};

}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::Compare,
             "fieldmodels.compare",
             "Field models side by side along a flight: F, D, I, dip rate, and differences");
