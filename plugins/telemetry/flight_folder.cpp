// telemetry.flight_folder: reads a flight folder (docs/formats.md) into flight metadata,
// the trajectory, the per-spin magnetometer counts, the star sensor's pulse list and raw
// stream and the star camera's frame list when the folder has them and, beside a simulated
// flight, its truth.

#include <fmt/format.h>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"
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
  Output<StarPulses> star_pulses{this, "star_pulses",
                                 "star_pulses.csv on receiver time: t_rx_s, amplitude (+ the "
                                 "file's optional columns), flag; no row without the file"};
  Output<DetectorStream> detector{
      this, "detector",
      "star_detector.f32 memory-mapped (star_sensor sample_rate_Hz and t0_s); empty without "
      "the file"};
  Output<TruthStars> truth_stars{this, "truth_stars",
                                 "truth_stars.csv of a simulated flight (one row per transit); "
                                 "the columns with no row and truth: none without it"};

  Output<TruthSheets> truth_sheets{
      this, "truth_sheets",
      "the current sheets of a simulated flight (truth_params.yaml's perturbations of kind "
      "sheet_current); no row and metadata truth: none without truth_params.yaml"};

  Output<CameraFrames> camera_frames{
      this, "camera_frames",
      "star_camera.csv: frame, t_rx_s, file, exposure_s (+ fov_deg and the file's other "
      "columns), flag; metadata folder; no row and metadata camera: none without the file"};
  Output<TruthCamera> truth_camera{
      this, "truth_camera",
      "truth_camera.csv of a simulated flight with a star camera (one row per frame); the "
      "columns with no row and truth: none without it"};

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
    require_flight_folder(folder);
    auto flight = read_flight_yaml(folder / "flight.yaml");
    context.record_input_file(folder / "flight.yaml");
    const auto& magnetometer = flight->require_magnetometer();
    auto track = read_trajectory(folder / "trajectory.csv", context, flight->clock());
    const OutlierRule rule{.window_spins = outlier_window(), .threshold_mad = outlier_threshold()};
    auto counts = read_spin_counts(folder / "magnetometer_spins.csv", magnetometer.f_R_Hz,
                                   magnetometer.K_Hz_per_nT, rule, context);
    auto truth = no_truth_spins();
    if (fs::exists(folder / "truth_spins.csv")) {
      truth = read_truth_spins(folder / "truth_spins.csv", context);
      context.info("{}: simulator truth for {} spins", (folder / "truth_spins.csv").string(),
                   truth->rows());
    }

    const auto pulse_file = folder / "star_pulses.csv";
    const auto stream_file = folder / "star_detector.f32";
    const auto truth_file = folder / "truth_stars.csv";
    if ((fs::exists(pulse_file) || fs::exists(stream_file)) && !flight->star_sensor)
      throw DataError(
          fmt::format("{}: the folder has star data ({}) but flight.yaml has no star_sensor: block",
                      (folder / "flight.yaml").string(),
                      fs::exists(stream_file) ? stream_file.filename().string()
                                              : pulse_file.filename().string()));
    auto pulses = fs::exists(pulse_file) ? read_star_pulses(pulse_file, context) : no_star_pulses();
    auto stream = fs::exists(stream_file)
                      ? map_detector_stream(stream_file, *flight, folder / "flight.yaml", context)
                      : std::make_shared<DetectorStream>();
    auto transits = no_truth_stars();
    if (fs::exists(truth_file)) {
      transits = read_truth_stars(truth_file, context);
      context.info("{}: simulator truth for {} star transits", truth_file.string(),
                   transits->rows());
    }
    if (!fs::exists(pulse_file) && !fs::exists(stream_file))
      context.info("{}: no star data (no star_pulses.csv, no star_detector.f32)", folder.string());
    const auto camera_file = folder / "star_camera.csv";
    if (fs::exists(camera_file) && !flight->star_camera)
      throw DataError(fmt::format(
          "{}: the folder has {} but flight.yaml has no star_camera: block (identification "
          "needs the camera's q_body_from_camera and its field of view or range)",
          (folder / "flight.yaml").string(), camera_file.filename().string()));
    camera_frames.put(fs::exists(camera_file) ? read_camera_frames(camera_file, folder, context)
                                              : no_camera_frames());
    const auto camera_truth_file = folder / "truth_camera.csv";
    truth_camera.put(fs::exists(camera_truth_file) ? read_truth_camera(camera_truth_file, context)
                                                   : no_truth_camera());
    star_pulses.put(std::move(pulses));
    detector.put(std::move(stream));
    truth_stars.put(std::move(transits));
    if (fs::exists(folder / "truth_params.yaml"))
      context.record_input_file(folder / "truth_params.yaml");
    truth_sheets.put(read_truth_sheets(folder / "truth_params.yaml"));
    add_truth_bias(folder / "truth_params.yaml", *truth);
    meta.put(std::move(flight));
    truth_spins.put(std::move(truth));
    trajectory.put(std::move(track));
    spins.put(std::move(counts));
  }

  // A path that is no folder, or a folder without flight.yaml, says what a flight folder holds
  // instead of naming the first file that is not there.
  static void require_flight_folder(const fs::path& folder) {
    const std::string expected =
        "expected a flight folder with flight.yaml, trajectory.csv and magnetometer_spins.csv "
        "(docs/formats.md)";
    std::error_code error;
    if (!fs::is_directory(folder, error))
      throw DataError(fmt::format("{}: not a folder ({}); {}", folder.string(),
                                  error ? error.message() : "no such folder", expected));
    if (fs::is_empty(folder, error))
      throw DataError(fmt::format("{}: the flight folder is empty; {}", folder.string(), expected));
    if (!fs::exists(folder / "flight.yaml", error))
      throw DataError(fmt::format("{}: no flight.yaml in the folder{}; {}", folder.string(),
                                  error ? fmt::format(" ({})", error.message()) : "", expected));
  }
};

}  // namespace larmor::telemetry

LARMOR_STAGE(
    larmor::telemetry::FlightFolder,
    "telemetry.flight_folder",
    "Reads a flight folder: flight.yaml, trajectory.csv, magnetometer_spins.csv, and the star "
    "sensor's star_pulses.csv and star_detector.f32 and the star camera's star_camera.csv when "
    "present");
