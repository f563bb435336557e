// simulation.trajectory and simulation.flight: a simulated flight from a scenario file.
//
// The split keeps current sheets in the pipeline: simulation.trajectory makes the scenario's
// flight metadata and trajectory, fieldmodels.sheet_current places sheets on that trajectory,
// fieldmodels.composite adds them to the main field, and simulation.flight runs the forward
// model in that field (pipelines/simulate-1978.yaml). simulation.flight checks that a connected
// trajectory and flight came from the same scenario, so the sheets sit where the payload flies.
// It also reports the true quantities of its flight (larmor/flight/truth.hpp, the same rows the
// report family computes from a flight folder's truth_spins.csv), for a summary to pair with
// the reduction's.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/flight/truth.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "number_list.hpp"
#include "scenario.hpp"
#include "simulator.hpp"

namespace larmor::simulation {

namespace {

// The parameters that override a scenario, shared by simulation.trajectory and
// simulation.flight: a pipeline that sets one sets it on both (simulation.flight checks that
// the flight it is given has the same launch and seed).
struct OverrideParams : ParamGroup {
  using ParamGroup::ParamGroup;
  Param<std::int64_t> seed{owner(),
                           {.name = "seed",
                            .doc = "replaces the scenario's seed and star_sensor.seed (a Monte "
                                   "Carlo run of one scenario)",
                            .optional = true,
                            .min = 0}};
  Param<std::string> launch_utc{
      owner(),
      {.name = "launch_utc",
       .doc = "replaces the scenario's launch (ISO 8601 UTC); the attitude keeps its "
              "orientation relative to the Earth (RA of C turns with it), so the magnetometer "
              "sees the same geometry and the star sensor another sky",
       .optional = true}};
  // The pre-flight calibration flight.yaml states, off from the bias the payload flies (a
  // reduction's in-flight calibration is scored against the truth; a Monte Carlo draws them).
  Param<double> preflight_offset_B0{
      owner(),
      {.name = "preflight_offset_B0_nT",
       .unit = "nT",
       .doc = "replaces the scenario's magnetometer.preflight_offset.B0_nT",
       .optional = true,
       .min = -1e4,
       .max = 1e4}};
  Param<double> preflight_offset_gamma{
      owner(),
      {.name = "preflight_offset_gamma_deg",
       .unit = "deg",
       .doc = "replaces the scenario's magnetometer.preflight_offset.gamma_deg",
       .optional = true,
       .min = -90.0,
       .max = 90.0}};
  Param<double> preflight_offset_psi0{
      owner(),
      {.name = "preflight_offset_psi0_deg",
       .unit = "deg",
       .doc = "replaces the scenario's magnetometer.preflight_offset.psi0_deg",
       .optional = true,
       .min = -180.0,
       .max = 180.0}};
};

Scenario load(const Param<Path>& scenario, const OverrideParams& overrides, StageContext& context) {
  auto s = read_scenario(scenario().value);
  context.record_input_file(scenario().value);
  apply_overrides(s, {.seed = overrides.seed.get(),
                      .launch_utc = overrides.launch_utc.get(),
                      .preflight_offset_B0_nT = overrides.preflight_offset_B0.get(),
                      .preflight_offset_gamma_deg = overrides.preflight_offset_gamma.get(),
                      .preflight_offset_psi0_deg = overrides.preflight_offset_psi0.get()});
  return s;
}

}  // namespace

class SimulatedTrajectory final : public Stage {
 public:
  Output<FlightMeta> meta{
      this, "meta", "flight metadata of the scenario (f_ref_Hz only if the scenario fixes it)"};
  Output<Trajectory> trajectory{this, "trajectory",
                                "t_s, lat_deg, lon_deg, height_m at the scenario's row interval"};
  Param<Path> scenario{this, {.name = "scenario", .doc = "scenario YAML file"}};
  OverrideParams overrides{this};

  void run(StageContext& context) override {
    const auto s = load(scenario, overrides, context);
    auto track = make_trajectory(s);
    context.info("scenario '{}': trajectory {}-{} s, {} rows", s.name, track->first_time_s(),
                 track->last_time_s(), track->rows());
    meta.put(make_meta(s, s.magnetometer.f_ref_Hz));
    trajectory.put(std::move(track));
  }
};

class SimulatedFlightStage final : public Stage {
 public:
  Input<FieldModel> field{this, "field",
                          "the field the payload flies through (main field, "
                          "possibly a composite with sheets)"};
  OptionalInput<Trajectory> trajectory_in{
      this, "trajectory", "simulation.trajectory's trajectory of the same scenario (checked)"};
  OptionalInput<FlightMeta> flight_in{
      this, "flight", "simulation.trajectory's flight metadata of the same scenario (checked)"};
  OptionalInput<StarCatalogue> catalogue{
      this, "catalogue",
      "the stars to simulate (starsensor.catalogue; needed when the scenario has a "
      "star_sensor or star_camera block)"};
  Output<FlightMeta> meta{this, "meta", "flight.yaml of the simulated flight (with f_ref_Hz)"};
  Output<Trajectory> trajectory{this, "trajectory", "trajectory.csv of the simulated flight"};
  Output<SpinCounts> spins{this, "spins",
                           "magnetometer_spins.csv as telemetry.flight_folder reads it: spin, "
                           "t1_rx_s, R1, R2, C1, C2"};
  Output<TruthSpins> truth_spins{this, "truth_spins", "truth per spin (formats.md)"};
  Output<StarPulses> star_pulses{
      this, "star_pulses",
      "star_pulses.csv: t_rx_s, amplitude of every transit to the limiting magnitude, with the "
      "ground station's noise (no rows without a star sensor)"};
  Output<DetectorStream> detector{
      this, "detector", "the raw star-sensor stream (star_detector.f32), empty without one"};
  Output<TruthStars> truth_stars{this, "truth_stars",
                                 "truth per simulated transit (truth_stars.csv of formats.md)"};
  Output<TruthSheets> truth_sheets{
      this, "truth_sheets",
      "the current sheets of the field model (its sheet_current perturbations), as "
      "truth_params.yaml's perturbations record them; no row without sheets"};
  Output<CameraFrames> camera_frames{
      this, "camera_frames",
      "star_camera.csv of the despun phase: frame, t_rx_s, file (frames/NNNNNN.png in the "
      "flight folder), exposure_s; no rows without a star_camera block"};
  Output<CameraImages> camera_images{
      this, "camera_images",
      "the camera's frames in memory, one per camera_frames row (a run folder gets a short "
      "YAML, never the pixels)"};
  Output<TruthCamera> truth_camera{
      this, "truth_camera",
      "truth per camera frame: camera-to-J2000 quaternion, RA/Dec/roll, the body-to-J2000 "
      "quaternion and the body rates"};
  Output<Quantities> quantities{this, "quantities",
                                "the scenario's true quantities (source truth): omega_c, "
                                "omega_theta, rho_0, rho_rate, theta_c_0, theta_c_rate, and RA_C, "
                                "DE_C, CRA, SRA, CRA_plus_SRA, phi_c, omega_s, "
                                "omega_s_plus_omega_c at each of truth_times_s"};
  Param<Path> scenario{this, {.name = "scenario", .doc = "scenario YAML file"}};
  Param<Path> output_folder{
      this,
      {.name = "output_folder",
       .doc = "also write the flight folder (formats.md) with truth_spins.csv and "
              "truth_params.yaml here; complete or absent, never half-written",
       .optional = true}};
  OverrideParams overrides{this};
  Param<bool> star_sensor{
      this,
      {.name = "star_sensor",
       .doc = "simulate the scenario's star sensor; false leaves it out (empty star products, "
              "no catalogue needed), for magnetometer-only runs and benchmarks",
       .default_value = true}};
  Param<std::int64_t> threads{
      this,
      {.name = "threads",
       .doc = "threads of the star simulation and of the camera frames (the results do not depend "
              "on it)",
       .default_value = 2,
       .min = 1,
       .max = 64}};
  Param<std::string> truth_times{
      this,
      {.name = "truth_times_s",
       .unit = "s",
       .doc = "flight times of the timed truth quantities (CRA, SRA, RA_C, ...): numbers "
              "separated by commas or spaces",
       .default_value = std::string("200")}};

  void run(StageContext& context) override {
    const auto start = std::chrono::steady_clock::now();
    auto s = load(scenario, overrides, context);
    if (!star_sensor()) s.star_sensor.reset();
    const auto times = plugins::number_list(truth_times);
    const TrajectoryModel track(s);
    auto expected = make_trajectory(s, track);
    if (trajectory_in) check_same_trajectory(*trajectory_in.get(), *expected, s);
    const FlightMeta* given_flight = flight_in.get();
    if (given_flight != nullptr &&
        (given_flight->launch_utc != s.launch_utc || given_flight->name != s.name))
      throw DataError(fmt::format(
          "input 'flight' is flight '{}' launched {}, but scenario {} is '{}' launched {}: "
          "expected simulation.trajectory's meta of the same scenario (with the same "
          "launch_utc parameter)",
          given_flight->name, given_flight->launch_utc, s.file.string(), s.name, s.launch_utc));
    if (given_flight != nullptr) {
      const auto seed = given_flight->metadata.find("seed");
      if (seed != given_flight->metadata.end() && seed->second != std::to_string(s.seed))
        throw DataError(fmt::format(
            "input 'flight' was made with seed {}, but this stage simulates seed {}: set the "
            "same seed parameter on simulation.trajectory and simulation.flight",
            seed->second, s.seed));
    }

    auto result = simulate(s, track, std::move(expected), field.get(), context, catalogue.get(),
                           static_cast<unsigned>(threads()));
    if (output_folder.get()) {
      const auto folder = output_folder().value;
      result.spins->metadata["source"] = (folder / "magnetometer_spins.csv").string();
      result.trajectory->metadata["source"] = (folder / "trajectory.csv").string();
      if (result.camera.simulated) result.camera.frames->metadata["folder"] = folder.string();
      write_flight_folder(result, folder);
      context.info("wrote flight folder {}", folder.string());
    }
    context.info("simulation.flight of scenario '{}' took {:.3f} s", s.name,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    meta.put(result.meta);
    trajectory.put(result.trajectory);
    spins.put(result.spins);
    quantities.put(truth_quantities(*result.truth, times));
    truth_spins.put(result.truth);
    star_pulses.put(result.stars.pulses);
    detector.put(result.stars.detector);
    truth_stars.put(result.stars.truth);
    truth_sheets.put(result.truth_sheets);
    camera_frames.put(result.camera.frames);
    camera_images.put(result.camera.images);
    truth_camera.put(result.camera.truth);
  }

 private:
  static void check_same_trajectory(const Trajectory& given,
                                    const Trajectory& expected,
                                    const Scenario& s) {
    bool same = given.rows() == expected.rows();
    for (const auto& key :
         {Trajectory::t_s, Trajectory::lat_deg, Trajectory::lon_deg, Trajectory::height_m}) {
      if (!same) break;
      const auto a = given[key], b = expected[key];
      for (std::size_t i = 0; i < a.size() && same; ++i)
        same = std::abs(a[i] - b[i]) <= 1e-9 * std::max(1.0, std::abs(b[i]));
    }
    if (!same)
      throw DataError(fmt::format(
          "input 'trajectory' ({} rows, {}-{} s) is not scenario {}'s trajectory ({} rows, "
          "{}-{} s): expected simulation.trajectory's output for the same scenario, so that "
          "sheets placed on it sit where the simulated payload flies",
          given.rows(), given.rows() ? given.first_time_s() : 0.0,
          given.rows() ? given.last_time_s() : 0.0, s.file.string(), expected.rows(),
          expected.first_time_s(), expected.last_time_s()));
  }
};

}  // namespace larmor::simulation

LARMOR_STAGE(larmor::simulation::SimulatedTrajectory,
             "simulation.trajectory",
             "Flight metadata and trajectory of a simulation scenario (physics.md sec. 7)");
LARMOR_STAGE(larmor::simulation::SimulatedFlightStage,
             "simulation.flight",
             "Simulated flight from a scenario: exact RLCD counts, light time, dropouts, truth");
