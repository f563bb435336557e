// Swarm-A through the project's own stages (issue 12): telemetry.swarm_csv on the real VirES
// CSV, fieldmodels.satellite_residual (IGRF-14 in the geocentric NEC frame) and
// currents.single_satellite_fac. Independent checks: the NEC basis written out by hand against
// the stage's model components (and the ~150 nT that reading the geodetic components as NEC
// would cost at 60 deg); the SDK's infinite-sheet forward model (physics/sheet_current.hpp,
// Ampere's law in closed form) through the stages, its J recovered; the README's numbers for
// the real pass. Tests that need ../shared/data skip with the reason when it is missing.

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

#include "harness.hpp"
#include "larmor/flight/satellite.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/physics/sheet_current.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kData = fs::path(LARMOR_SHARED_DATA_DIR);
const fs::path kSwarm = kData / "real" / "swarm" / "swarmA_MAG_LR_1B_20160101T0028_0100_10s.csv";
const fs::path kIgrf14 = kData / "fieldmodels" / "igrf14coeffs.txt";
constexpr double deg = std::numbers::pi / 180.0;

#define SKIP_WITHOUT_DATA()                                                                   \
  do {                                                                                        \
    if (!fs::exists(kSwarm) || !fs::exists(kIgrf14))                                          \
      GTEST_SKIP() << "needs " << kSwarm << " and " << kIgrf14 << " (../shared/data absent)"; \
  } while (false)

std::shared_ptr<const FieldModel> igrf14(harness::RecordingContext& context) {
  return std::dynamic_pointer_cast<const FieldModel>(
      harness::run_stage("fieldmodels.file", {{"path", kIgrf14.string()}}, {}, context)
          .at("model"));
}

std::shared_ptr<const SatelliteTrack> real_track(harness::RecordingContext& context) {
  return std::dynamic_pointer_cast<const SatelliteTrack>(
      harness::run_stage("telemetry.swarm_csv", {{"path", kSwarm.string()}}, {}, context)
          .at("track"));
}

std::shared_ptr<const SatelliteResidual> residual_of(std::shared_ptr<const SatelliteTrack> track,
                                                     std::shared_ptr<const FieldModel> model,
                                                     harness::RecordingContext& context) {
  return std::dynamic_pointer_cast<const SatelliteResidual>(
      harness::run_stage("fieldmodels.satellite_residual", {},
                         {{"track", std::move(track)}, {"model", std::move(model)}}, context)
          .at("residuals"));
}

harness::Products fac_of(std::shared_ptr<const SatelliteResidual> residual,
                         const std::map<std::string, std::string>& params,
                         harness::RecordingContext& context) {
  return harness::run_stage("currents.single_satellite_fac", params,
                            {{"residuals", std::move(residual)}}, context);
}

// The geocentric NEC basis written out from its definition (columns N, E, C in ECEF), to check
// the SDK's against.
Eigen::Matrix3d nec_by_hand(double lat, double lon) {
  Eigen::Matrix3d basis;
  basis.col(0) << -std::sin(lat) * std::cos(lon), -std::sin(lat) * std::sin(lon), std::cos(lat);
  basis.col(1) << -std::sin(lon), std::cos(lon), 0.0;
  basis.col(2) << -std::cos(lat) * std::cos(lon), -std::cos(lat) * std::sin(lon), -std::sin(lat);
  return basis;
}

// A track with the given samples' times and positions and NEC vectors, as the reader makes it.
std::shared_ptr<SatelliteTrack> make_track(const SatelliteTrack& geometry,
                                           const std::vector<Eigen::Vector3d>& B_nec) {
  auto track = std::make_shared<SatelliteTrack>();
  const std::size_t n = B_nec.size();
  const auto t_utc = geometry[SatelliteTrack::t_utc];
  const auto t = geometry[SatelliteTrack::t_s];
  const auto lat = geometry[SatelliteTrack::lat_gc_deg];
  const auto lon = geometry[SatelliteTrack::lon_deg];
  const auto r = geometry[SatelliteTrack::radius_m];
  std::vector<double> F, N, E, C;
  for (const auto& b : B_nec) {
    F.push_back(b.norm());
    N.push_back(b.x());
    E.push_back(b.y());
    C.push_back(b.z());
  }
  track->set(SatelliteTrack::t_utc, std::vector<std::string>(t_utc.begin(), t_utc.begin() + n));
  track->set(SatelliteTrack::t_s, std::vector<double>(t.begin(), t.begin() + n));
  track->set(SatelliteTrack::lat_gc_deg, std::vector<double>(lat.begin(), lat.begin() + n));
  track->set(SatelliteTrack::lon_deg, std::vector<double>(lon.begin(), lon.begin() + n));
  track->set(SatelliteTrack::radius_m, std::vector<double>(r.begin(), r.begin() + n));
  track->set(SatelliteTrack::F_nT, F);
  track->set(SatelliteTrack::B_N_nT, N);
  track->set(SatelliteTrack::B_E_nT, E);
  track->set(SatelliteTrack::B_C_nT, C);
  track->set_flags(std::vector<std::uint32_t>(n, 0));
  track->metadata = geometry.metadata;
  return track;
}

Eigen::Vector3d ecef_of(const SatelliteTrack& track, std::size_t i) {
  return geo::geocentric_to_ecef(track[SatelliteTrack::lat_gc_deg][i] * deg,
                                 track[SatelliteTrack::lon_deg][i] * deg,
                                 track[SatelliteTrack::radius_m][i]);
}

double decimal_year(const SatelliteTrack& track, std::size_t i) {
  const geo::FlightClock clock(track.metadata.at("epoch_utc"));
  return clock.decimal_year_utc(track[SatelliteTrack::t_s][i]);
}

// The model field at a track sample, ECEF components.
Eigen::Vector3d model_ecef(const FieldModel& model, const SatelliteTrack& track, std::size_t i) {
  return model.field(decimal_year(track, i), geo::ecef_to_geodetic(ecef_of(track, i))).ecef_nT;
}

std::size_t index_of(const SatelliteTrack& track, const std::string& utc) {
  const auto times = track[SatelliteTrack::t_utc];
  for (std::size_t i = 0; i < times.size(); ++i)
    if (times[i] == utc) return i;
  ADD_FAILURE() << "no sample at " << utc;
  return 0;
}

double seconds_of_day(const std::string& utc) {  // "...Thh:mm:ss[.fff]Z"
  const auto t = utc.find('T');
  return std::stod(utc.substr(t + 1, 2)) * 3600 + std::stod(utc.substr(t + 4, 2)) * 60 +
         std::stod(utc.substr(t + 7));
}

}  // namespace

TEST(SwarmReader, ReadsTheRealPassWithItsPositionsAndNecVector) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  const auto track = real_track(context);
  ASSERT_EQ(track->rows(), 192u);
  EXPECT_EQ(track->metadata.at("epoch_utc"), "2016-01-01T00:28:00.000Z");
  EXPECT_EQ(track->metadata.at("spacecraft"), "A");
  // The file's first and last rows, as written there.
  EXPECT_DOUBLE_EQ(track->value(SatelliteTrack::lat_gc_deg), 0.1976098);
  EXPECT_DOUBLE_EQ(track->value(SatelliteTrack::lon_deg), -102.681841);
  EXPECT_DOUBLE_EQ(track->value(SatelliteTrack::radius_m), 6828390.61);
  EXPECT_DOUBLE_EQ(track->value(SatelliteTrack::F_nT), 24630.6298);
  EXPECT_DOUBLE_EQ(track->value(SatelliteTrack::B_N_nT), 23432.0698);
  EXPECT_DOUBLE_EQ(track->value(SatelliteTrack::B_E_nT), 2929.1195);
  EXPECT_DOUBLE_EQ(track->value(SatelliteTrack::B_C_nT), 7001.0706);
  EXPECT_EQ(track->value(SatelliteTrack::t_utc, 191), "2016-01-01T00:59:50.000Z");
  EXPECT_DOUBLE_EQ(track->value(SatelliteTrack::t_s, 191), 1910.0);
  for (const auto flag : track->flags()) EXPECT_EQ(flag, 0u);
}

TEST(SwarmReader, BadRowsAreFlaggedOrExcludedAndNamed) {
  const fs::path file =
      fs::temp_directory_path() / ("swarm-bad-" + std::to_string(::getpid()) + ".csv");
  {
    std::ofstream out(file);
    out << "Spacecraft,Timestamp,Latitude,Longitude,Radius,F,B_NEC\n"
        << "A,2016-01-01T00:28:00Z,0.1976098,-102.681841,6828390.61,24630.6298,{23432.0698;2929."
           "1195;7001.0706}\n"
        << "A,2016-01-01T00:28:10Z,0.8381574,-102.693946,6828288.87,24808.1068,{23450.9161;2900."
           "0733}\n"
        << "A,2016-01-01T00:28:20,1.4787237,-102.706041,6828186.32,24993.369,{23465.5579;2872.2875;"
           "8110.0848}\n"
        << "A,2016-01-01T00:28:20Z,1.4787237,-102.706041,6828186.32,24993.369,{23465.5579;2872."
           "2875;8110.0848}\n"
        << "A,2016-01-01T00:28:30Z,2.1193083,-102.718118,6828082.97,nan,{23476.0961;2844.6195;8666."
           "9527}\n"
        << "A,not-a-time,2.1193083,-102.718118,6828082.97,25186.2222,{23476.0961;2844.6195;8666."
           "9527}\n"
        << "A,2016-01-01T00:28:40Z,95.0,-102.73,6827980.0,25385.0,{23483.0;2817.0;9224.0}\n";
  }
  harness::RecordingContext context;
  const auto products =
      harness::run_stage("telemetry.swarm_csv", {{"path", file.string()}}, {}, context);
  const auto& track = harness::product<SatelliteTrack>(products, "track");
  // File lines 2, 4 (the trailing Z is optional), 5 (the same time again) and 8 (latitude 95)
  // are kept, the last two flagged; lines 3, 6 and 7 are excluded with their reasons.
  ASSERT_EQ(track.rows(), 4u);
  EXPECT_EQ(track.flags()[0], 0u);
  EXPECT_EQ(track.flags()[1], 0u);
  EXPECT_EQ(track.flags()[2], satellite_flag::out_of_order);
  EXPECT_EQ(track.flags()[3], satellite_flag::bad_value);
  const auto log = context.text();
  EXPECT_NE(log.find(file.string() + ":3: B_NEC"), std::string::npos) << log;
  EXPECT_NE(log.find(file.string() + ":6: F: 'nan'"), std::string::npos) << log;
  EXPECT_NE(log.find(file.string() + ":7: Timestamp"), std::string::npos) << log;
  EXPECT_NE(log.find("3 of 7 rows excluded"), std::string::npos) << log;
  EXPECT_NE(log.find("1 samples flagged out_of_order"), std::string::npos) << log;

  // pandas' forms of the same instants: a blank for the T, a +00:00 offset.
  {
    std::ofstream out(file);
    out << "Timestamp,Latitude,Longitude,Radius,F,B_NEC\n"
        << "2016-01-01 "
           "00:28:00,0.1976098,-102.681841,6828390.61,24630.6298,{23432.0698;2929.1195;7001.0706}\n"
        << "2016-01-01T00:28:10+00:00,0.8381574,-102.693946,6828288.87,24808.1068,{23450.9161;2900."
           "0733;7554.7711}\n";
  }
  const auto pandas =
      harness::run_stage("telemetry.swarm_csv", {{"path", file.string()}}, {}, context);
  const auto& two = harness::product<SatelliteTrack>(pandas, "track");
  ASSERT_EQ(two.rows(), 2u);
  EXPECT_EQ(two.value(SatelliteTrack::t_utc, 1), "2016-01-01T00:28:10.000Z");
  EXPECT_DOUBLE_EQ(two.value(SatelliteTrack::t_s, 1), 10.0);
  EXPECT_EQ(two.metadata.count("spacecraft"), 0u);  // no Spacecraft column: none stated

  {
    std::ofstream out(file);
    out << "Spacecraft,Timestamp,Latitude,Longitude,F,B_NEC\n";
  }
  try {
    harness::run_stage("telemetry.swarm_csv", {{"path", file.string()}}, {}, context);
    ADD_FAILURE() << "a file without Radius was read";
  } catch (const DataError& error) {
    EXPECT_NE(
        std::string(error.what()).find(file.string() + ":1: missing required column 'Radius'"),
        std::string::npos)
        << error.what();
  }
  fs::remove(file);

  // The CDF beside the CSV is recognised and refused with the reason.
  const fs::path cdf = kData / "real" / "swarm" / "swarmA_MAG_LR_1B_20160101T0028_0100_10s.cdf";
  if (!fs::exists(cdf)) GTEST_SKIP() << "needs " << cdf;
  try {
    harness::run_stage("telemetry.swarm_csv", {{"path", cdf.string()}}, {}, context);
    ADD_FAILURE() << "the CDF was read as CSV";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("a NASA CDF file"), std::string::npos) << error.what();
  }
}

// At 60 deg the geodetic and geocentric verticals differ by 0.17 deg; the stage's model in NEC
// is the ECEF vector on the NEC basis written out by hand, and reading the model's geodetic
// NED as NEC would be ~150 nT off.
TEST(SatelliteResidual, TheModelIsTurnedIntoGeocentricNec) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  const auto model = igrf14(context);
  const auto real = real_track(context);
  const std::size_t at = index_of(*real, "2016-01-01T00:43:30.000Z");
  ASSERT_NEAR(real->value(SatelliteTrack::lat_gc_deg, at), 59.8, 0.2);
  const double lat = real->value(SatelliteTrack::lat_gc_deg, at) * deg;
  const double lon = real->value(SatelliteTrack::lon_deg, at) * deg;

  const Eigen::Vector3d position = ecef_of(*real, at);
  const auto geodetic = geo::ecef_to_geodetic(position);
  const auto field = model->field(decimal_year(*real, at), geodetic);
  const Eigen::Vector3d nec = nec_by_hand(lat, lon).transpose() * field.ecef_nT;
  // A track whose vector is the model itself: the residual must vanish.
  const auto track = make_track(*real, std::vector<Eigen::Vector3d>(at + 1, nec));
  const auto residual = residual_of(track, model, context);
  EXPECT_NEAR(residual->value(SatelliteResidual::model_N_nT, at), nec.x(), 1e-6);
  EXPECT_NEAR(residual->value(SatelliteResidual::model_E_nT, at), nec.y(), 1e-6);
  EXPECT_NEAR(residual->value(SatelliteResidual::model_C_nT, at), nec.z(), 1e-6);
  EXPECT_NEAR(residual->value(SatelliteResidual::dN_nT, at), 0.0, 1e-6);
  EXPECT_NEAR(residual->value(SatelliteResidual::dC_nT, at), 0.0, 1e-6);

  // The turn between the bases is geodetic minus geocentric latitude: 0.156 deg at Swarm's
  // 450 km (0.17 deg on the ground, below) ...
  const double turn_deg = (geodetic.latitude - lat) / deg;
  EXPECT_NEAR(turn_deg, 0.156, 0.002);
  // ... and skipping it (geodetic X, Y, Z read as N, E, C) errs by about 130 nT here.
  const double skipped_nT = (field.ned_nT - nec).norm();
  std::cout << "at " << lat / deg << " deg: basis turn " << turn_deg << " deg, |B| " << nec.norm()
            << " nT, NED read as NEC errs by " << skipped_nT << " nT (N "
            << field.ned_nT.x() - nec.x() << ", C " << field.ned_nT.z() - nec.z() << ")\n";
  // A turn about East moves the field's North-Centre part by that angle.
  EXPECT_NEAR(skipped_nT, std::hypot(nec.x(), nec.z()) * turn_deg * deg, 0.5);
  EXPECT_GT(skipped_nT, 120.0);
  EXPECT_LT(skipped_nT, 140.0);
  EXPECT_NEAR(field.ned_nT.y(), nec.y(), 1e-6);  // the turn is about East
}

// The numbers, on the ground at 60 deg geocentric latitude: on the ellipsoid
// tan(geodetic) = tan(geocentric) / (1 - f)^2, a 0.166 deg turn, 150-170 nT of the field.
TEST(SatelliteResidual, OnTheGroundAt60DegTheTurnIsAbout150nT) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  const auto model = igrf14(context);
  const double lat = 60.0 * deg, lon = -100.0 * deg;
  const double a = geo::wgs84_equatorial_radius(), b = geo::wgs84_polar_radius();
  const double surface_m =
      a * b / std::hypot(b * std::cos(lat), a * std::sin(lat));  // the ellipsoid's radius there
  const double flattening = 1.0 - b / a;
  const double geodetic_lat = std::atan(std::tan(lat) / ((1 - flattening) * (1 - flattening)));
  const double turn_deg = (geodetic_lat - lat) / deg;
  EXPECT_NEAR(turn_deg, 0.166, 0.001);

  auto track = std::make_shared<SatelliteTrack>();
  track->set(SatelliteTrack::t_utc, {"2016-01-01T00:00:00.000Z"});
  track->set(SatelliteTrack::t_s, {0.0});
  track->set(SatelliteTrack::lat_gc_deg, {60.0});
  track->set(SatelliteTrack::lon_deg, {-100.0});
  track->set(SatelliteTrack::radius_m, {surface_m});
  const auto position = geo::geocentric_to_ecef(lat, lon, surface_m);
  const auto geodetic = geo::ecef_to_geodetic(position);
  EXPECT_NEAR(geodetic.height, 0.0, 1e-3);
  EXPECT_NEAR(geodetic.latitude, geodetic_lat, 1e-12);
  const auto field = model->field(2016.0, geodetic);
  // The vector a ground magnetometer would read, in NEC by the hand-written basis.
  const Eigen::Vector3d nec = nec_by_hand(lat, lon).transpose() * field.ecef_nT;
  track->set(SatelliteTrack::F_nT, {nec.norm()});
  track->set(SatelliteTrack::B_N_nT, {nec.x()});
  track->set(SatelliteTrack::B_E_nT, {nec.y()});
  track->set(SatelliteTrack::B_C_nT, {nec.z()});
  track->set_flags({0});
  track->metadata["epoch_utc"] = "2016-01-01T00:00:00Z";
  const auto residual = residual_of(track, model, context);
  EXPECT_NEAR(residual->value(SatelliteResidual::dN_nT), 0.0, 1e-6);
  EXPECT_NEAR(residual->value(SatelliteResidual::dC_nT), 0.0, 1e-6);
  const double skipped_nT = (field.ned_nT - nec).norm();
  std::cout << "ground, 60 deg: turn " << turn_deg << " deg, |B| " << nec.norm()
            << " nT, NED read as NEC errs by " << skipped_nT << " nT\n";
  EXPECT_NEAR(skipped_nT, std::hypot(nec.x(), nec.z()) * turn_deg * deg, 0.5);
  // 171 nT in the 58,900 nT field at 60 N, 100 W (the "about 150 nT" is this turn of a
  // 52,000 nT field); 129 nT at Swarm's height in the test above.
  EXPECT_GT(skipped_nT, 130.0);
  EXPECT_LT(skipped_nT, 180.0);
}

TEST(SatelliteResidual, ATrackWithoutItsEpochOrWithBadBandsIsANamedError) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  const auto model = igrf14(context);
  auto track =
      std::make_shared<SatelliteTrack>(*real_track(context), SatelliteTrack::kind_schema());
  try {
    residual_of(track, model, context);  // the real track, with its epoch: fine
    track->metadata.erase("epoch_utc");
    residual_of(track, model, context);
    ADD_FAILURE() << "a track without epoch_utc was accepted";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("no metadata epoch_utc"), std::string::npos)
        << error.what();
  }
  track->metadata["epoch_utc"] = "2016-01-01T00:28:00Z";
  EXPECT_THROW(harness::run_stage("fieldmodels.satellite_residual", {{"band_edges_deg", "0,60,45"}},
                                  {{"track", track}, {"model", model}}, context),
               DataError);
}

TEST(SatelliteResidual, TheRealPassAgreesWithTheReadme) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  const auto products =
      harness::run_stage("fieldmodels.satellite_residual", {},
                         {{"track", real_track(context)}, {"model", igrf14(context)}}, context);
  const auto& residual = harness::product<SatelliteResidual>(products, "residuals");
  const auto lat = residual[SatelliteTrack::lat_gc_deg];
  const auto dN = residual[SatelliteResidual::dN_nT];
  const auto dE = residual[SatelliteResidual::dE_nT];
  const auto dC = residual[SatelliteResidual::dC_nT];
  const auto B_minus_F = residual[SatelliteResidual::B_minus_F_nT];
  double dN_low = 1e9, dN_high = -1e9, dE_abs = 0, dC_low = 1e9, dC_high = -1e9;
  for (std::size_t i = 0; i < residual.rows(); ++i) {
    // README: |B_NEC| - F from -0.3 to +0.6 nT over the whole pass.
    EXPECT_GT(B_minus_F[i], -0.35) << i;
    EXPECT_LT(B_minus_F[i], 0.65) << i;
    EXPECT_EQ(residual.flags()[i], 0u) << i;
    if (lat[i] < 0 || lat[i] >= 45) continue;
    dN_low = std::min(dN_low, dN[i]);
    dN_high = std::max(dN_high, dN[i]);
    dE_abs = std::max(dE_abs, std::abs(dE[i]));
    dC_low = std::min(dC_low, dC[i]);
    dC_high = std::max(dC_high, dC[i]);
  }
  std::cout << "0-45 deg N: dN " << dN_low << " to " << dN_high << " nT, |dE| < " << dE_abs
            << " nT, dC " << dC_low << " to " << dC_high << " nT\n";
  // README (an independent synthesis): dN -130 to -168 nT, dE within +-10, dC +1 to +70.
  EXPECT_NEAR(dN_low, -168.0, 3.0);
  EXPECT_NEAR(dN_high, -130.0, 3.0);
  EXPECT_LT(dE_abs, 10.0);
  EXPECT_NEAR(dC_low, 1.0, 3.0);
  EXPECT_LT(dC_high, 70.0);
  EXPECT_GT(dC_high, 55.0);

  const auto& bands = harness::product<Table>(products, "bands");
  ASSERT_EQ(bands.rows(), 4u);  // 0-45, 45-60, 60-75, 75-90
  EXPECT_DOUBLE_EQ(bands.doubles("dN_min_nT")[0], dN_low);
  EXPECT_DOUBLE_EQ(bands.doubles("dN_max_nT")[0], dN_high);
  EXPECT_EQ(bands.integers("samples")[0] + bands.integers("samples")[1] +
                bands.integers("samples")[2] + bands.integers("samples")[3],
            192);
}

// Two infinite sheets from the SDK's forward model (dB = mu0 J w s (u x n), Ampere's law in
// closed form), crossed at right angles along the real track: the stage gives back J along B.
// An oblique sheet reads as cos^2 of its angle to the track's normal, the method's known limit.
class SyntheticSheets : public ::testing::Test {
 protected:
  struct Sheet {
    std::size_t entry, exit;  // sample indices of the faces
    double J_A_per_m2;        // positive upward (the SDK's convention)
    double tilt_deg = 0;      // the sheet's normal turned from the track's direction
  };

  // The real track, its reader's log kept out of the test's context.
  static auto real_track_read_quietly() {
    harness::RecordingContext quiet;
    return real_track(quiet);
  }

  // The residuals and the fac of the model plus the sheets along the real track.
  // `south`: the track mirrored to the southern hemisphere (latitudes negated), where the
  // field points up and fac > 0 is an upward current.
  harness::Products run(const std::vector<Sheet>& sheets,
                        std::vector<physics::SheetCurrent>& made,
                        harness::RecordingContext& context,
                        bool south = false) {
    model_ = igrf14(context);
    std::shared_ptr<const SatelliteTrack> real = real_track(context);
    if (south) {
      std::vector<double> lat(real->rows());
      for (std::size_t i = 0; i < lat.size(); ++i)
        lat[i] = -real->value(SatelliteTrack::lat_gc_deg, i);
      auto copy = std::make_shared<SatelliteTrack>();
      for (const auto& column : real->columns())
        if (column.name != SatelliteTrack::lat_gc_deg.name) copy->add_column(column);
      copy->set(SatelliteTrack::lat_gc_deg, lat);
      copy->set_flags(std::vector<std::uint32_t>(lat.size(), 0));
      copy->metadata = real->metadata;
      real = copy;
    }
    geometry_ = real;
    std::vector<Eigen::Vector3d> B;
    for (const auto& s : sheets) {
      const Eigen::Vector3d entry = ecef_of(*real, s.entry), exit = ecef_of(*real, s.exit);
      const auto middle = geo::ecef_to_geodetic(0.5 * (entry + exit));
      const double year = decimal_year(*real, (s.entry + s.exit) / 2);
      const Eigen::Vector3d ned = model_->field(year, middle).ned_nT;
      const Eigen::Vector3d step = geo::ned_to_ecef(middle).transpose() * (exit - entry);
      // The sheet's horizontal normal is at azimuth D + orientation (physics/sheet_current.hpp);
      // put it along the track, then tilt it.
      const double declination = std::atan2(ned.y(), ned.x());
      const double track_azimuth = std::atan2(step.y(), step.x());
      made.push_back(physics::sheet_current(
          *model_, {.entry_ecef_m = entry,
                    .exit_ecef_m = exit,
                    .year = year,
                    .current_density_A_per_m2 = s.J_A_per_m2,
                    .orientation_rad = track_azimuth - declination + s.tilt_deg * deg}));
    }
    for (std::size_t i = 0; i < real->rows(); ++i) {
      Eigen::Vector3d total = model_ecef(*model_, *real, i);
      for (const auto& sheet : made) total += sheet.change_ecef_nT(ecef_of(*real, i));
      B.push_back(nec_by_hand(real->value(SatelliteTrack::lat_gc_deg, i) * deg,
                              real->value(SatelliteTrack::lon_deg, i) * deg)
                      .transpose() *
                  total);
    }
    const auto residual = residual_of(make_track(*real, B), model_, context);
    return fac_of(residual, {{"velocity_frame", "earth_fixed"}}, context);
  }

  std::shared_ptr<const FieldModel> model_;
  std::shared_ptr<const SatelliteTrack> geometry_;
};

TEST_F(SyntheticSheets, APairCrossedAtRightAnglesIsRecovered) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  std::vector<physics::SheetCurrent> made;
  // 00:40:30-00:41:10 downward 2 uA/m^2, 00:41:10-00:42:00 upward 3 uA/m^2 (the dusk pair's
  // sense), and 00:54:10-00:55:00 downward 4 uA/m^2 near 78 deg.
  const auto real = real_track_read_quietly();
  const std::vector<Sheet> sheets{{index_of(*real, "2016-01-01T00:40:30.000Z"),
                                   index_of(*real, "2016-01-01T00:41:10.000Z"), -2e-6},
                                  {index_of(*real, "2016-01-01T00:41:10.000Z"),
                                   index_of(*real, "2016-01-01T00:42:00.000Z"), 3e-6},
                                  {index_of(*real, "2016-01-01T00:54:10.000Z"),
                                   index_of(*real, "2016-01-01T00:55:00.000Z"), -4e-6}};
  const auto products = run(sheets, made, context);
  const auto& fac = harness::product<FieldAlignedCurrents>(products, "fac");
  const auto j = fac[FieldAlignedCurrents::fac_uA_per_m2];
  const auto irc = fac[FieldAlignedCurrents::irc_uA_per_m2];
  const auto t = fac[FieldAlignedCurrents::t_s];
  const auto times = geometry_->operator[](SatelliteTrack::t_s);
  double worst_fac = 0, worst_irc = 0;
  for (std::size_t k = 0; k < fac.rows(); ++k) {
    // Midpoint k lies between samples k and k+1 (no sample is flagged).
    ASSERT_NEAR(t[k], 0.5 * (times[k] + times[k + 1]), 1e-9);
    double expected_uA = 0;  // along B: minus the upward current in the north
    const physics::SheetCurrent* inside = nullptr;
    for (std::size_t s = 0; s < sheets.size(); ++s)
      if (k >= sheets[s].entry && k < sheets[s].exit) {
        expected_uA = -sheets[s].J_A_per_m2 * 1e6;
        inside = &made[s];
      }
    if (inside == nullptr) {
      EXPECT_NEAR(irc[k], 0.0, 1e-3) << fac.value(FieldAlignedCurrents::t_utc, k);
      if (fac.flags()[k] == fac_flag::low_inclination)
        EXPECT_TRUE(std::isnan(j[k])) << fac.value(FieldAlignedCurrents::t_utc, k);
      else
        EXPECT_NEAR(j[k], 0.0, 1e-3) << fac.value(FieldAlignedCurrents::t_utc, k);
      continue;
    }
    EXPECT_EQ(fac.flags()[k], 0u);
    // Within 1 %: the forward model holds the current along the field direction at the sheet's
    // middle, which turns by up to 1 deg from the local field the stage divides by.
    EXPECT_NEAR(j[k], expected_uA, 0.01 * std::abs(expected_uA))
        << fac.value(FieldAlignedCurrents::t_utc, k);
    worst_fac = std::max(worst_fac, std::abs(j[k] / expected_uA - 1));
    // The radial current: the sheet's upward J times u . up at the midpoint.
    const Eigen::Vector3d up =
        geo::geocentric_to_ecef(fac[FieldAlignedCurrents::lat_gc_deg][k] * deg,
                                fac[FieldAlignedCurrents::lon_deg][k] * deg, 1.0);
    const double expected_irc = -expected_uA * inside->upward_ecef.dot(up);
    EXPECT_NEAR(irc[k], expected_irc, 0.001 * std::abs(expected_irc));
    worst_irc = std::max(worst_irc, std::abs(irc[k] / expected_irc - 1));
  }
  std::cout << "sheets crossed at right angles: fac within " << worst_fac * 100 << " %, irc within "
            << worst_irc * 100 << " % of the forward model's\n";
  const auto& crossings = harness::product<Table>(products, "crossings");
  ASSERT_EQ(crossings.rows(), 2u);
  EXPECT_NEAR(crossings.doubles("fac_max_uA_per_m2")[0], 2.0, 0.02);
  EXPECT_NEAR(crossings.doubles("fac_min_uA_per_m2")[0], -3.0, 0.03);
  EXPECT_EQ(crossings.strings("t_start_utc")[0], "2016-01-01T00:40:35.000Z");
  EXPECT_EQ(crossings.strings("t_end_utc")[0], "2016-01-01T00:41:55.000Z");
  EXPECT_NEAR(crossings.doubles("fac_max_uA_per_m2")[1], 4.0, 0.04);
  EXPECT_EQ(crossings.strings("positive_is")[1], "downward");
}

TEST_F(SyntheticSheets, AnObliqueSheetReadsAsCosineSquaredOfItsTilt) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  std::vector<physics::SheetCurrent> made;
  const auto real = real_track_read_quietly();
  const std::size_t entry = index_of(*real, "2016-01-01T00:40:30.000Z");
  const std::size_t exit = index_of(*real, "2016-01-01T00:41:30.000Z");
  const auto products = run({{entry, exit, -2e-6, 30.0}}, made, context);
  const auto j =
      harness::product<FieldAlignedCurrents>(products, "fac")[FieldAlignedCurrents::fac_uA_per_m2];
  double sum = 0;
  for (std::size_t k = entry; k < exit; ++k) sum += j[k];
  const double mean = sum / static_cast<double>(exit - entry);
  std::cout << "sheet tilted 30 deg from the track's normal: fac " << mean << " of 2 uA/m^2 (ratio "
            << mean / 2.0 << ", cos^2 30 deg = 0.75)\n";
  EXPECT_NEAR(mean / 2.0, 0.75, 0.02);
}

// The same on a southern pass (the real track mirrored): the field points up there, so an
// upward current (J > 0) is along B and fac = +J.
TEST_F(SyntheticSheets, InTheSouthAnUpwardCurrentIsPositive) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  std::vector<physics::SheetCurrent> made;
  const auto real = real_track_read_quietly();
  const std::size_t entry = index_of(*real, "2016-01-01T00:55:00.000Z");
  const std::size_t exit = index_of(*real, "2016-01-01T00:55:50.000Z");
  const auto products = run({{entry, exit, 2.5e-6}}, made, context, /*south=*/true);
  const auto& fac = harness::product<FieldAlignedCurrents>(products, "fac");
  for (std::size_t k = entry; k < exit; ++k) {
    EXPECT_LT(fac[FieldAlignedCurrents::inclination_deg][k], -30.0);
    EXPECT_NEAR(fac[FieldAlignedCurrents::fac_uA_per_m2][k], 2.5, 0.025) << k;
    EXPECT_GT(fac[FieldAlignedCurrents::irc_uA_per_m2][k], 0.0) << k;
  }
  const auto& crossings = harness::product<Table>(products, "crossings");
  ASSERT_EQ(crossings.rows(), 1u);
  EXPECT_EQ(crossings.strings("positive_is")[0], "upward");
  EXPECT_NEAR(crossings.doubles("fac_max_uA_per_m2")[0], 2.5, 0.025);
}

TEST(SingleSatelliteFac, TheInclinationGuardAndGapsLeaveTheFacUndetermined) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  const auto model = igrf14(context);
  const auto residual = residual_of(real_track(context), model, context);
  const auto products = fac_of(residual, {}, context);
  const auto& fac = harness::product<FieldAlignedCurrents>(products, "fac");
  const auto inclination = fac[FieldAlignedCurrents::inclination_deg];
  const auto j = fac[FieldAlignedCurrents::fac_uA_per_m2];
  const auto irc = fac[FieldAlignedCurrents::irc_uA_per_m2];
  std::size_t guarded = 0;
  for (std::size_t k = 0; k < fac.rows(); ++k) {
    EXPECT_TRUE(std::isfinite(irc[k])) << k;
    if (std::abs(inclination[k]) < 30.0) {
      ++guarded;
      EXPECT_EQ(fac.flags()[k], fac_flag::low_inclination) << k;
      EXPECT_TRUE(std::isnan(j[k])) << k;
    } else {
      EXPECT_EQ(fac.flags()[k], 0u) << k;
      EXPECT_NEAR(j[k], -irc[k] / std::sin(inclination[k] * deg), 1e-12) << k;
    }
  }
  EXPECT_EQ(guarded, 12u);  // 00:28:05-00:29:55, the first 12 midpoints (I 17 to 29.6 deg)
  // A lower limit lets them through.
  const auto open_products = fac_of(residual, {{"inclination_limit_deg", "10"}}, context);
  const auto& open = harness::product<FieldAlignedCurrents>(open_products, "fac");
  for (std::size_t k = 0; k < open.rows(); ++k) EXPECT_EQ(open.flags()[k], 0u) << k;

  // A sample flagged in the residual (here by a scalar mismatch) is left out; the pair across
  // it is 20 s apart, a gap, with irc and fac empty.
  auto flagged = std::make_shared<SatelliteResidual>(*residual, SatelliteResidual::kind_schema());
  flagged->mutable_flags()[100] = satellite_flag::scalar_mismatch;
  const auto gap_products = fac_of(flagged, {}, context);
  const auto& with_gap = harness::product<FieldAlignedCurrents>(gap_products, "fac");
  ASSERT_EQ(with_gap.rows(), fac.rows() - 1);
  EXPECT_EQ(with_gap.flags()[99], fac_flag::gap);
  EXPECT_DOUBLE_EQ(with_gap[FieldAlignedCurrents::dt_s][99], 20.0);
  EXPECT_TRUE(std::isnan(with_gap[FieldAlignedCurrents::irc_uA_per_m2][99]));
  EXPECT_TRUE(std::isnan(with_gap[FieldAlignedCurrents::fac_uA_per_m2][99]));
  EXPECT_NE(context.text().find("1 of 192 samples left out"), std::string::npos);
}

// The published formulation (SwarmPAL's fac_single_sat_algo, written out here from its equations,
// not its code): velocity from spherical position differences with the longitude advanced by
// 360 deg per day, the NEC residuals differenced as they are (no turn to a common basis) in a
// frame 45 deg from the track, the inclination from the mean of the two model vectors. The stage
// differs only in doing those steps exactly; on the real pass the two agree to 0.05 uA/m^2 below 80
// deg.
TEST(SingleSatelliteFac, AgreesWithThePublishedApproximationOnTheRealPass) {
  SKIP_WITHOUT_DATA();
  harness::RecordingContext context;
  const auto residual = residual_of(real_track(context), igrf14(context), context);
  const auto products = fac_of(residual, {}, context);
  const auto& fac = harness::product<FieldAlignedCurrents>(products, "fac");
  const auto& r = *residual;
  const auto t = r[SatelliteTrack::t_s];
  const auto lat = r[SatelliteTrack::lat_gc_deg];
  const auto lon = r[SatelliteTrack::lon_deg];
  const auto radius = r[SatelliteTrack::radius_m];
  const auto dN = r[SatelliteResidual::dN_nT];
  const auto dE = r[SatelliteResidual::dE_nT];
  const auto mN = r[SatelliteResidual::model_N_nT];
  const auto mE = r[SatelliteResidual::model_E_nT];
  const auto mC = r[SatelliteResidual::model_C_nT];
  const double mu0 = 4e-7 * std::numbers::pi;
  double worst = 0, peak = 0, worst_lat = 0, worst_below_80 = 0;
  for (std::size_t k = 0; k + 1 < r.rows(); ++k) {
    const double dt = t[k + 1] - t[k];
    const double lon_a = lon[k] + t[k] / 86400.0 * 360.0;
    const double lon_b = lon[k + 1] + t[k + 1] / 86400.0 * 360.0;
    const double r_mean = 0.5 * (radius[k] + radius[k + 1]);
    const double v_N = r_mean * std::sin((lat[k + 1] - lat[k]) * deg) / dt;
    const double v_E =
        r_mean * std::sin((lon_b - lon_a) * deg) * std::cos(0.5 * (lat[k] + lat[k + 1]) * deg) / dt;
    // Their frame: NEC turned about C so that both horizontal velocity components are equal
    // (45 deg from the track), where curl_C = dB_y / (v_x dt) - dB_x / (v_y dt) counts the
    // along-track gradient twice, hence the 1/2.
    const double turn = -std::atan2(v_N - v_E, v_N + v_E);
    const auto to_frame = [&](double north, double east) {
      return Eigen::Vector2d(std::cos(turn) * north + std::sin(turn) * east,
                             -std::sin(turn) * north + std::cos(turn) * east);
    };
    const Eigen::Vector2d v = to_frame(v_N, v_E);
    const Eigen::Vector2d change = to_frame(dN[k + 1] - dN[k], dE[k + 1] - dE[k]);
    const double irc = -1e-3 / (2 * mu0) * (change.y() / v.x() - change.x() / v.y()) / dt;
    const double B_N = 0.5 * (mN[k] + mN[k + 1]), B_E = 0.5 * (mE[k] + mE[k + 1]),
                 B_C = 0.5 * (mC[k] + mC[k + 1]);
    const double inclination = std::atan2(B_C, std::hypot(B_N, B_E));
    if (std::abs(inclination) < 30 * deg) continue;
    const double expected = -irc / std::sin(inclination);
    const double got = fac[FieldAlignedCurrents::fac_uA_per_m2][k];
    if (std::abs(got - expected) > worst) worst_lat = lat[k];
    worst = std::max(worst, std::abs(got - expected));
    peak = std::max(peak, std::abs(expected));
    if (std::abs(lat[k]) < 80) worst_below_80 = std::max(worst_below_80, std::abs(got - expected));
  }
  std::cout << "against the published approximation: largest difference " << worst << " uA/m^2 at "
            << worst_lat << " deg, " << worst_below_80 << " below 80 deg (peak |fac| " << peak
            << ")\n";
  // Near the pole the NEC bases of two samples differ by up to 10 deg about the vertical and
  // the raw difference of the approximation mixes the components: 0.13 uA/m^2 at 87.3 deg;
  // below 80 deg 0.05 (1.6 % of the peak).
  EXPECT_GT(peak, 3.0);
  EXPECT_LT(worst_below_80, 0.025 * peak);
  EXPECT_LT(worst, 0.05 * peak);
}

// The real pass: the two auroral crossings of the README (00:40:30-00:42:30 dusk, 00:54-00:58
// dawn), with the region 1 / region 2 senses (dusk: downward equatorward, upward poleward; dawn:
// downward poleward, upward equatorward).
TEST(SwarmFacPipeline, TheRealPassShowsBothAuroralCrossings) {
  SKIP_WITHOUT_DATA();
  const auto run = harness::run_pipeline_file(
      fs::path(LARMOR_SOURCE_DIR) / "pipelines" / "swarm-fac.yaml", {}, "swarm-fac");
  ASSERT_TRUE(run.result.ok) << run.result.failed_stage << ": " << run.result.message;
  const auto crossings = harness::csv_rows(run.folder / "fac.crossings.csv");
  ASSERT_EQ(crossings.size(), 2u);
  for (const auto& row : crossings)
    std::cout << row.at("t_start_utc") << " to " << row.at("t_end_utc") << ": fac max "
              << row.at("fac_max_uA_per_m2") << " at " << row.at("t_fac_max_utc") << ", min "
              << row.at("fac_min_uA_per_m2") << " at " << row.at("t_fac_min_utc") << " (positive "
              << row.at("positive_is") << ")\n";
  const auto& dusk = crossings[0];
  EXPECT_NEAR(seconds_of_day(dusk.at("t_start_utc")), seconds_of_day("2016-01-01T00:40:30"), 30.0);
  EXPECT_NEAR(seconds_of_day(dusk.at("t_end_utc")), seconds_of_day("2016-01-01T00:42:30"), 30.0);
  EXPECT_GT(std::stod(dusk.at("fac_max_uA_per_m2")), 1.0);
  EXPECT_LT(std::stod(dusk.at("fac_min_uA_per_m2")), -1.0);
  EXPECT_LT(seconds_of_day(dusk.at("t_fac_max_utc")), seconds_of_day(dusk.at("t_fac_min_utc")));
  const auto& dawn = crossings[1];
  EXPECT_GE(seconds_of_day(dawn.at("t_start_utc")), seconds_of_day("2016-01-01T00:54:00"));
  EXPECT_LE(seconds_of_day(dawn.at("t_end_utc")), seconds_of_day("2016-01-01T00:58:00"));
  EXPECT_GT(std::stod(dawn.at("fac_max_uA_per_m2")), 2.0);
  EXPECT_LT(std::stod(dawn.at("fac_min_uA_per_m2")), -1.0);
  EXPECT_LT(seconds_of_day(dawn.at("t_fac_max_utc")), seconds_of_day(dawn.at("t_fac_min_utc")));
  for (const auto& row : crossings) EXPECT_EQ(row.at("positive_is"), "downward");

  const auto bands = harness::csv_rows(run.folder / "residual.bands.csv");
  ASSERT_FALSE(bands.empty());
  EXPECT_EQ(bands[0].at("lat_min_deg"), "0");
  EXPECT_NEAR(std::stod(bands[0].at("dN_median_nT")), -152.0, 5.0);
}
