// telemetry.flight_folder: reads a flight folder (docs/formats.md) into flight metadata,
// the trajectory, the per-spin magnetometer counts and, beside a simulated flight, its truth.

#include "larmor/flight/flight.hpp"
#include "larmor/sdk.hpp"
#include "readers.hpp"

namespace larmor::telemetry {

namespace fs = std::filesystem;

class FlightFolder final : public Stage {
 public:
  Output<FlightMeta> meta{this, "meta", "flight.yaml: launch, station, magnetometer calibration"};
  Output<Trajectory> trajectory{this, "trajectory",
                                "trajectory.csv: t_s, lat_deg, lon_deg, height_m"};
  Output<SpinCounts> spins{this, "spins",
                           "magnetometer_spins.csv on receiver time: spin, t1_rx_s, R1, R2, C1, "
                           "C2 (+ quality and the file's other columns), flag"};
  Output<TruthSpins> truth_spins{this, "truth_spins",
                                 "truth_spins.csv of a simulated flight (formats.md); the columns "
                                 "with no row and metadata truth: none when the folder has none"};

  Param<Path> path{this,
                   {.name = "path",
                    .doc = "flight folder (flight.yaml, trajectory.csv, "
                           "magnetometer_spins.csv)"}};
  Param<std::int64_t> outlier_window{
      this,
      {.name = "outlier_window_spins",
       .unit = "spins",
       .doc = "neighbouring spins in the running median of C1+C2 and R1+R2",
       .default_value = 9,
       .min = 3,
       .max = 201}};
  Param<double> outlier_threshold{
      this,
      {.name = "outlier_threshold_mad",
       .unit = "MAD",
       .doc = "flag a spin whose C1+C2 or R1+R2 departs from the running median by more "
              "than this many median absolute deviations",
       .default_value = 10.0,
       .min = 1.0}};

  void run(StageContext& context) override {
    const auto& folder = path().value;
    auto flight = read_flight_yaml(folder / "flight.yaml");
    context.record_input_file(folder / "flight.yaml");
    const auto& magnetometer = flight->require_magnetometer();
    auto track = read_trajectory(folder / "trajectory.csv", context);
    const OutlierRule rule{.window_spins = outlier_window(), .threshold_mad = outlier_threshold()};
    auto counts = read_spin_counts(folder / "magnetometer_spins.csv", magnetometer.f_R_Hz,
                                   magnetometer.K_Hz_per_nT, rule, context);
    auto truth = no_truth_spins();
    if (fs::exists(folder / "truth_spins.csv")) {
      truth = read_truth_spins(folder / "truth_spins.csv", context);
      context.info("{}: simulator truth for {} spins", (folder / "truth_spins.csv").string(),
                   truth->rows());
    }
    meta.put(std::move(flight));
    truth_spins.put(std::move(truth));
    trajectory.put(std::move(track));
    spins.put(std::move(counts));
  }
};

}  // namespace larmor::telemetry

LARMOR_STAGE(larmor::telemetry::FlightFolder,
             "telemetry.flight_folder",
             "Reads a flight folder: flight.yaml, trajectory.csv, magnetometer_spins.csv");
