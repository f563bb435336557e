#pragma once
// Readers for the flight folder files of docs/formats.md. Bad files throw DataError with
// file:line and the field; bad telemetry rows are flagged or excluded and counted.

#include <filesystem>
#include <memory>
#include <optional>

#include "larmor/flight/currents.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/sdk.hpp"

namespace larmor::telemetry {

std::shared_ptr<FlightMeta> read_flight_yaml(const std::filesystem::path& file);

// trajectory.csv: t_s, lat_deg, lon_deg, height_m required, the velocities optional, other
// columns passed on. A row that does not parse, with a t_s that does not increase or a
// latitude outside -90..90 is excluded and counted. A stretch between kept fixes longer than
// three median steps is declared in the product's `gaps` (Trajectory::Gap, with UTC from
// `clock`) and reported in the log with its times.
std::shared_ptr<Trajectory> read_trajectory(const std::filesystem::path& file,
                                            StageContext& context,
                                            const std::optional<geo::FlightClock>& clock = {});

struct OutlierRule {
  std::int64_t window_spins = 9;  // neighbours in the running median (half each side)
  double threshold_mad = 10;      // flag beyond this many median absolute deviations
  double minimum_mad_counts = 2;  // floor on the deviation scale (counts are +-1 each)
};

// truth_spins.csv beside a simulated flight (formats.md "Simulator truth files"): every column
// of the TruthSpins schema, numeric, `spin` an integer; other columns are passed on. Truth is
// the simulator's own output, so any bad row is an error.
std::shared_ptr<TruthSpins> read_truth_spins(const std::filesystem::path& file,
                                             StageContext& context);
// The truth of a flight that has none: the TruthSpins columns with no row, `truth: none`.
std::shared_ptr<TruthSpins> no_truth_spins();

// magnetometer_spins.csv: the SpinCounts columns (`quality` when present: a row whose
// quality is not an integer is unreadable), other columns passed on. `f_R_Hz` and
// `K_Hz_per_nT` turn counts into the period and field checks of formats.md; the flag bits
// are SpinCounts' (larmor/flight/flight.hpp).
std::shared_ptr<SpinCounts> read_spin_counts(const std::filesystem::path& file,
                                             double f_R_Hz,
                                             double K_Hz_per_nT,
                                             const OutlierRule& rule,
                                             StageContext& context);

// Flags rows whose `values` depart from the running median of their neighbours (along the
// neighbours' median trend in `position`, e.g. the spin number) by more than
// rule.threshold_mad robust deviations; only rows with flag 0 take part. Returns the number
// of rows flagged.
std::size_t flag_running_median_outliers(std::span<const double> position,
                                         std::span<const double> values,
                                         std::vector<std::uint32_t>& flags,
                                         std::uint32_t bit,
                                         const OutlierRule& rule);

// star_pulses.csv (formats.md): t_rx_s and amplitude required (a missing one is a DataError
// naming file:line and the column), sigma_t_s, sigma_amplitude, width_s, snr when present,
// other columns passed on. Rows out of order or duplicated (against the last good row), with a
// NaN/inf value or a non-positive amplitude are flagged (star_pulse_flag) and counted in the
// log; an unreadable row is excluded and counted.
std::shared_ptr<StarPulses> read_star_pulses(const std::filesystem::path& file,
                                             StageContext& context);
// A flight without a pulse list: the columns with no row.
std::shared_ptr<StarPulses> no_star_pulses();

// truth_stars.csv beside a simulated flight: every TruthStars column, other columns passed
// on; an empty number field is NaN (the simulator leaves t_rx_noisy_s and amplitude_noisy
// empty for transits not in the pulse list); any other bad field is an error (truth is the
// simulator's own output). A fast path: about 1.8 million rows for the 1978 flight.
std::shared_ptr<TruthStars> read_truth_stars(const std::filesystem::path& file,
                                             StageContext& context);
// No truth: the TruthStars columns with no row, metadata `truth: none`.
std::shared_ptr<TruthStars> no_truth_stars();

// The current sheets of a simulated flight: truth_params.yaml's `perturbations` of kind
// sheet_current (t_enter_s, t_exit_s, J_A_per_m2, orientation_deg, thickness_m, jump_nT, all
// required), one row each; no row (metadata `truth: none`) when the file is absent. Errors
// name the file, line and field.
std::shared_ptr<TruthSheets> read_truth_sheets(const std::filesystem::path& truth_params);
// The bias a simulation flew (truth_params.yaml's `bias`: B0_nT, gamma_deg, psi0_deg) as the
// truth table's metadata true_B0_nT, true_gamma_deg, true_psi0_deg; nothing when the file or
// the block is absent. Errors name file:line:column.
void add_truth_bias(const std::filesystem::path& truth_params, Table& truth);

// star_detector.f32, memory-mapped with flight.yaml's star_sensor sample_rate_Hz and t0_s
// (a DataError naming flight.yaml when the block or the rate is missing). Trailing bytes and
// NaN/inf samples are warned with their counts, not fatal.
std::shared_ptr<DetectorStream> map_detector_stream(const std::filesystem::path& file,
                                                    const FlightMeta& flight,
                                                    const std::filesystem::path& flight_yaml,
                                                    StageContext& context);

// star_camera.csv (plugins/starsensor/README.md, "Star camera: formats"): frame, t_rx_s, file,
// exposure_s required (a missing column is a DataError naming file:line and the column),
// fov_deg optional (empty = unknown), other columns passed on. `file` is relative to `folder`
// (metadata `folder`) unless absolute. A row with a field that does not parse, a t_rx_s not
// finite or an exposure not positive is flagged bad_row; a t_rx_s not after the last finite
// one in order out_of_order; a file that is not there missing. Flagged rows are kept (each frame
// gets its row in the attitude table) and counted in the log; a row with the wrong number of
// fields is excluded and counted.
std::shared_ptr<CameraFrames> read_camera_frames(const std::filesystem::path& file,
                                                 const std::filesystem::path& folder,
                                                 StageContext& context);
// A folder without a camera: the columns with no row, metadata `camera: none`.
std::shared_ptr<CameraFrames> no_camera_frames();

// truth_camera.csv of a simulated flight (camera_truth_reader.cpp); the columns with no row and
// metadata truth: none without the file.
std::shared_ptr<TruthCamera> read_truth_camera(const std::filesystem::path& file,
                                               StageContext& context);
std::shared_ptr<TruthCamera> no_truth_camera();

}  // namespace larmor::telemetry
