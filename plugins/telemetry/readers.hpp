#pragma once
// Readers for the flight folder files of docs/formats.md. Bad files throw DataError with
// file:line and the field; bad telemetry rows are flagged or excluded and counted.

#include <filesystem>
#include <memory>

#include "larmor/flight/flight.hpp"
#include "larmor/sdk.hpp"

namespace larmor::telemetry {

std::shared_ptr<FlightMeta> read_flight_yaml(const std::filesystem::path& file);

std::shared_ptr<Trajectory> read_trajectory(const std::filesystem::path& file,
                                            StageContext& context);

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

}  // namespace larmor::telemetry
