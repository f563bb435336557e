// fieldmodels.satellite_residual: a field model along a satellite's track, in the track's
// geocentric North-East-Centre basis, and the residual B_NEC - model (e.g. Swarm's MAGx_LR_1B
// minus IGRF), with a summary by latitude band.
//
// The model gives its field in the geodetic north-east-down basis and in ECEF
// (FieldModel::field). The satellite's vector is in the geocentric NEC basis, which is turned
// from the geodetic one about East by (geodetic - geocentric latitude), 0.17 deg at 60 deg: a
// 50,000 nT field read in the wrong basis is off by about 150 nT in N and C. So the model's
// ECEF vector is projected onto geo::nec_to_ecef at the sample's geocentric latitude and
// longitude; the geodetic position the model needs comes from the geocentric one through ECEF.
// The model's year is the sample's UTC decimal year (the IGRF convention).

#include <fmt/format.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "larmor/csv.hpp"
#include "larmor/flight/satellite.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/sdk.hpp"
#include "larmor/stats.hpp"
#include "larmor/units.hpp"

namespace larmor::fieldmodels {

namespace {

using units::degree;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

inline constexpr RealColumn lat_min_deg{"lat_min_deg", "deg", "band's lower geocentric latitude"};
inline constexpr RealColumn lat_max_deg{"lat_max_deg", "deg", "band's upper geocentric latitude"};
inline constexpr IntegerColumn samples{"samples", "", "unflagged samples in the band"};
inline constexpr RealColumn dN_min{"dN_min_nT", "nT", "smallest dN"};
inline constexpr RealColumn dN_median{"dN_median_nT", "nT", "median dN"};
inline constexpr RealColumn dN_max{"dN_max_nT", "nT", "largest dN"};
inline constexpr RealColumn dE_min{"dE_min_nT", "nT", "smallest dE"};
inline constexpr RealColumn dE_median{"dE_median_nT", "nT", "median dE"};
inline constexpr RealColumn dE_max{"dE_max_nT", "nT", "largest dE"};
inline constexpr RealColumn dC_min{"dC_min_nT", "nT", "smallest dC"};
inline constexpr RealColumn dC_median{"dC_median_nT", "nT", "median dC"};
inline constexpr RealColumn dC_max{"dC_max_nT", "nT", "largest dC"};
inline constexpr RealColumn BF_min{"B_minus_F_min_nT", "nT", "smallest |B_NEC| - F"};
inline constexpr RealColumn BF_max{"B_minus_F_max_nT", "nT", "largest |B_NEC| - F"};
const Schema& bands_schema() {
  static const Schema schema{
      .name = "residual_bands",
      .doc =
          "the residual's range by geocentric latitude band (unflagged samples; empty bands "
          "have no row)",
      .columns = {lat_min_deg, lat_max_deg, samples, dN_min, dN_median, dN_max, dE_min, dE_median,
                  dE_max, dC_min, dC_median, dC_max, BF_min, BF_max}};
  return schema;
}

// "-90,-45,0,45,90" -> increasing edges; DataError naming the parameter otherwise.
std::vector<double> parse_edges(const std::string& text) {
  std::vector<double> edges;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    const auto begin = item.find_first_not_of(" \t");
    const auto end = item.find_last_not_of(" \t");
    const auto value = begin == std::string::npos
                           ? std::nullopt
                           : parse_csv_double(item.substr(begin, end - begin + 1));
    if (!value || *value < -90.0 || *value > 90.0 || (!edges.empty() && *value <= edges.back()))
      throw DataError(fmt::format(
          "band_edges_deg: '{}' is not an increasing list of latitudes in [-90, 90] (at '{}')",
          text, item));
    edges.push_back(*value);
  }
  if (edges.size() < 2)
    throw DataError(fmt::format("band_edges_deg: '{}' needs at least two edges", text));
  return edges;
}

}  // namespace

class SatelliteResidualStage final : public Stage {
 public:
  Input<SatelliteTrack> track{
      this,
      "track",
      "the satellite's samples (NEC, geocentric)",
      {SatelliteTrack::t_utc, SatelliteTrack::t_s, SatelliteTrack::lat_gc_deg,
       SatelliteTrack::lon_deg, SatelliteTrack::radius_m, SatelliteTrack::F_nT,
       SatelliteTrack::B_N_nT, SatelliteTrack::B_E_nT, SatelliteTrack::B_C_nT}};
  Input<FieldModel> model{this, "model", "the main-field model (e.g. fieldmodels.file)"};
  Output<SatelliteResidual> residuals{
      this, "residuals", "the track with the model and B - model in NEC, |B_NEC| - F, inclination"};
  Output<Table> bands{this, "bands", "residual ranges by latitude band", bands_schema()};

  Param<double> max_scalar_mismatch{
      this,
      {.name = "max_scalar_mismatch_nT",
       .unit = "nT",
       .doc = "flag a sample (scalar_mismatch) whose |B_NEC| - F exceeds this in magnitude",
       .default_value = 5.0,
       .min = 0.0}};
  Param<std::string> band_edges{this,
                                {.name = "band_edges_deg",
                                 .unit = "deg",
                                 .doc = "geocentric latitude edges of the summary's bands",
                                 .default_value = "-90,-75,-60,-45,0,45,60,75,90"}};

  void run(StageContext& context) override {
    const auto& input = track.get();
    const auto& field_model = model.get();
    const auto edges = parse_edges(band_edges());
    const geo::FlightClock clock = input.clock();

    const auto t = input[SatelliteTrack::t_s];
    const auto lat = input[SatelliteTrack::lat_gc_deg];
    const auto lon = input[SatelliteTrack::lon_deg];
    const auto radius = input[SatelliteTrack::radius_m];
    const auto F = input[SatelliteTrack::F_nT];
    const auto B_N = input[SatelliteTrack::B_N_nT];
    const auto B_E = input[SatelliteTrack::B_E_nT];
    const auto B_C = input[SatelliteTrack::B_C_nT];
    std::vector<std::uint32_t> flags(input.flags().begin(), input.flags().end());
    const std::size_t n = input.rows();
    if (n == 0) throw DataError("track: no sample");
    field_model.check_years(clock.decimal_year_utc(t.front()), clock.decimal_year_utc(t.back()),
                            context);

    std::vector<double> model_N(n, nan), model_E(n, nan), model_C(n, nan), dN(n, nan), dE(n, nan),
        dC(n, nan), dF(n, nan), B_minus_F(n, nan), inclination(n, nan);
    double largest_turn_nT = 0, largest_turn_lat = 0;
    std::size_t mismatches = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (flags[i] & satellite_flag::bad_value) continue;  // no position to evaluate at
      const double lat_rad = lat[i] * degree, lon_rad = lon[i] * degree;
      const Eigen::Vector3d position = geo::geocentric_to_ecef(lat_rad, lon_rad, radius[i]);
      const auto geodetic = geo::ecef_to_geodetic(position);
      const auto value = field_model.field(clock.decimal_year_utc(t[i]), geodetic);
      const Eigen::Vector3d nec = geo::nec_to_ecef(lat_rad, lon_rad).transpose() * value.ecef_nT;
      if (!nec.allFinite())
        throw DataError(fmt::format("field model '{}' gives a non-finite field at row {} ({})",
                                    field_model.info().name, i,
                                    input.value(SatelliteTrack::t_utc, i)));
      const Eigen::Vector3d measured(B_N[i], B_E[i], B_C[i]);
      model_N[i] = nec.x();
      model_E[i] = nec.y();
      model_C[i] = nec.z();
      dN[i] = B_N[i] - nec.x();
      dE[i] = B_E[i] - nec.y();
      dC[i] = B_C[i] - nec.z();
      dF[i] = F[i] - nec.norm();
      B_minus_F[i] = measured.norm() - F[i];
      inclination[i] = std::atan2(nec.z(), std::hypot(nec.x(), nec.y())) / degree;
      // What reading the geodetic components as NEC would have cost (logged, for the record).
      const double turn_nT = (value.ned_nT - nec).norm();
      if (turn_nT > largest_turn_nT) {
        largest_turn_nT = turn_nT;
        largest_turn_lat = lat[i];
      }
      if (std::abs(B_minus_F[i]) > max_scalar_mismatch()) {
        flags[i] |= satellite_flag::scalar_mismatch;
        ++mismatches;
      }
    }
    context.info(
        "{} along the track in NEC; taking its geodetic NED as NEC would err by up to {:.1f} nT "
        "(at {:.1f} deg geocentric latitude)",
        field_model.info().name, largest_turn_nT, largest_turn_lat);
    if (mismatches > 0)
      context.warn("{} samples flagged scalar_mismatch (| |B_NEC| - F | > {} nT)", mismatches,
                   max_scalar_mismatch());

    auto table = std::make_shared<SatelliteResidual>(input, SatelliteResidual::kind_schema());
    table->set(SatelliteResidual::model_N_nT, std::move(model_N));
    table->set(SatelliteResidual::model_E_nT, std::move(model_E));
    table->set(SatelliteResidual::model_C_nT, std::move(model_C));
    table->set(SatelliteResidual::dN_nT, dN);
    table->set(SatelliteResidual::dE_nT, dE);
    table->set(SatelliteResidual::dC_nT, dC);
    table->set(SatelliteResidual::dF_nT, std::move(dF));
    table->set(SatelliteResidual::B_minus_F_nT, B_minus_F);
    table->set(SatelliteResidual::inclination_deg, std::move(inclination));
    table->set_flags(flags);
    table->always_write_flags = true;
    table->metadata["model"] = field_model.info().name;
    table->metadata["frame"] = "geocentric North-East-Centre";

    auto summary = bands.make();
    std::vector<double> lows, highs;
    std::vector<std::int64_t> counts;
    std::vector<std::vector<double>> columns(11);
    for (std::size_t b = 0; b + 1 < edges.size(); ++b) {
      std::vector<double> band_N, band_E, band_C, band_BF;
      for (std::size_t i = 0; i < n; ++i) {
        const bool inside =
            lat[i] >= edges[b] &&
            (lat[i] < edges[b + 1] || (b + 2 == edges.size() && lat[i] <= edges[b + 1]));
        if (!inside || flags[i] != 0) continue;
        band_N.push_back(dN[i]);
        band_E.push_back(dE[i]);
        band_C.push_back(dC[i]);
        band_BF.push_back(B_minus_F[i]);
      }
      if (band_N.empty()) continue;
      lows.push_back(edges[b]);
      highs.push_back(edges[b + 1]);
      counts.push_back(static_cast<std::int64_t>(band_N.size()));
      std::size_t k = 0;
      for (const auto* values : {&band_N, &band_E, &band_C}) {
        columns[k++].push_back(*std::min_element(values->begin(), values->end()));
        columns[k++].push_back(stats::median(*values));
        columns[k++].push_back(*std::max_element(values->begin(), values->end()));
      }
      columns[9].push_back(*std::min_element(band_BF.begin(), band_BF.end()));
      columns[10].push_back(*std::max_element(band_BF.begin(), band_BF.end()));
      context.info(
          "latitude {:g} to {:g} deg, {} samples: dN {:.1f} to {:.1f} nT, dE {:.1f} to {:.1f} nT, "
          "dC {:.1f} to {:.1f} nT, |B_NEC| - F {:.2f} to {:.2f} nT",
          edges[b], edges[b + 1], band_N.size(), columns[0].back(), columns[2].back(),
          columns[3].back(), columns[5].back(), columns[6].back(), columns[8].back(),
          columns[9].back(), columns[10].back());
    }
    summary->set(lat_min_deg, std::move(lows));
    summary->set(lat_max_deg, std::move(highs));
    summary->set(samples, std::move(counts));
    const RealColumn* keys[] = {&dN_min, &dN_median, &dN_max, &dE_min, &dE_median, &dE_max,
                                &dC_min, &dC_median, &dC_max, &BF_min, &BF_max};
    for (std::size_t k = 0; k < 11; ++k) summary->set(*keys[k], std::move(columns[k]));
    summary->metadata["model"] = field_model.info().name;

    residuals.put(std::move(table));
    bands.put(std::move(summary));
  }
};

}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::SatelliteResidualStage,
             "fieldmodels.satellite_residual",
             "A field model along a satellite track in geocentric NEC, and B_NEC minus it");
