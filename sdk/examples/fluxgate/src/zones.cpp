// fluxgate.zones: the science zones and the apparent spin of each from zero crossings.
//
// Zones: the good samples split where two neighbours are more than `max_gap_s` apart (default
// 60 s; the 2.6 s gaps inside the early zones are not zone ends). Apparent spin: the upward
// zero crossings of one axis (`axis`, default 3, ELFIN's bz_raw), its zone mean removed, timed
// by linear interpolation between the two samples around each (none across an in-zone gap),
// then a straight line of crossing time against crossing number, counting the spins missed in
// the gaps (spin.hpp). The slope is the period relative to the field (the field's direction
// turns in the spin plane along the orbit, so the inertial period differs); its sigma is the
// line's standard error.
#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <vector>

#include "larmor/geo/time.hpp"
#include "larmor/sdk.hpp"
#include "larmor/stats.hpp"
#include "products.hpp"
#include "spin.hpp"

namespace larmor_fluxgate {
namespace {

using larmor::Param;

class Zones final : public larmor::Stage {
 public:
  larmor::Input<larmor::Table> counts{
      this, "counts", "raw counts (fluxgate.raw_counts)", {t_s, bx_raw, by_raw, bz_raw}};
  larmor::Output<larmor::Table> zones{this, "zones", "the zones and their apparent spin",
                                      zone_spins_schema};
  Param<double> max_gap{this,
                        {.name = "max_gap_s",
                         .unit = "s",
                         .doc = "a gap longer than this between samples ends a zone",
                         .default_value = 60.0,
                         .min = 0.0}};
  Param<std::int64_t> axis{this,
                           {.name = "axis",
                            .doc = "sensor axis (1..3) whose upward zero crossings are timed",
                            .default_value = 3,
                            .min = 1,
                            .max = 3}};

  void run(larmor::StageContext& context) override {
    const auto& table = counts.get();
    const std::string epoch = epoch_of(table, "counts");
    const larmor::geo::FlightClock clock(epoch);
    const auto all_t = table[t_s];
    const std::span<const double> all_axis[3] = {table[bx_raw], table[by_raw], table[bz_raw]};
    const auto flags = table.flags();
    std::vector<double> t, y;
    for (std::size_t i = 0; i < table.rows(); ++i) {
      if (flags[i] != 0) continue;
      t.push_back(all_t[i]);
      y.push_back(all_axis[axis() - 1][i]);
    }
    if (t.size() < 2) throw larmor::DataError("counts: fewer than 2 good samples");
    std::vector<double> steps;
    for (std::size_t i = 1; i < t.size(); ++i) steps.push_back(t[i] - t[i - 1]);
    const double sample_step = larmor::stats::median(steps);
    const double max_in_zone_step = 1.5 * sample_step;

    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    std::vector<std::int64_t> numbers, n_samples, n_gaps, n_crossings, n_spins;
    std::vector<std::string> start_utc, end_utc;
    std::vector<double> start, end, middle, period, sigma, crossing, rms;
    std::vector<std::uint32_t> zone_flags;
    const auto ranges = split_at_gaps(t, max_gap());
    for (const auto& range : ranges) {
      const std::span<const double> zt(t.data() + range.begin, range.end - range.begin);
      const std::span<const double> zy(y.data() + range.begin, range.end - range.begin);
      numbers.push_back(static_cast<std::int64_t>(numbers.size()) + 1);
      start.push_back(zt.front());
      end.push_back(zt.back());
      start_utc.push_back(larmor::geo::format_utc_iso8601(clock.utc(zt.front()), 3));
      end_utc.push_back(larmor::geo::format_utc_iso8601(clock.utc(zt.back()), 3));
      middle.push_back(0.5 * (zt.front() + zt.back()));
      n_samples.push_back(static_cast<std::int64_t>(zt.size()));
      std::int64_t gaps_here = 0;
      for (std::size_t i = 1; i < zt.size(); ++i) gaps_here += zt[i] - zt[i - 1] > max_in_zone_step;
      n_gaps.push_back(gaps_here);
      const auto line = fit_crossing_line(upward_zero_crossings(zt, zy, max_in_zone_step));
      n_crossings.push_back(line.crossings);
      n_spins.push_back(line.spins_spanned);
      zone_flags.push_back(line.solved ? 0u : too_few_crossings_flag.mask);
      period.push_back(line.solved ? line.period_s : nan);
      sigma.push_back(line.solved ? line.sigma_period_s : nan);
      crossing.push_back(line.solved ? line.crossing_near(middle.back()) : nan);
      rms.push_back(line.solved ? line.rms_s : nan);
      if (line.solved)
        context.info(
            "zone {} {} .. {}: {} samples, {} gaps, {} crossings over {} spins, apparent "
            "period {:.5f} +- {:.5f} s (crossing RMS {:.4f} s)",
            numbers.back(), start_utc.back(), end_utc.back(), zt.size(), gaps_here, line.crossings,
            line.spins_spanned, line.period_s, line.sigma_period_s, line.rms_s);
      else
        context.warn("zone {} {} .. {}: fewer than 3 upward crossings, no apparent spin",
                     numbers.back(), start_utc.back(), end_utc.back());
    }

    auto out = zones.make();
    out->set(zone, std::move(numbers));
    out->set(t_start_utc, std::move(start_utc));
    out->set(t_end_utc, std::move(end_utc));
    out->set(t_start_s, std::move(start));
    out->set(t_end_s, std::move(end));
    out->set(samples, std::move(n_samples));
    out->set(gaps, std::move(n_gaps));
    out->set(crossings, std::move(n_crossings));
    out->set(spins_spanned, std::move(n_spins));
    out->set(t_ref_s, std::move(middle));
    out->set(apparent_period_s, std::move(period));
    out->set(sigma_apparent_period_s, std::move(sigma));
    out->set(upward_crossing_s, std::move(crossing));
    out->set(crossing_rms_s, std::move(rms));
    out->set_flags(std::move(zone_flags));
    out->metadata["epoch_utc"] = epoch;
    out->metadata["axis"] = std::to_string(axis());
    zones.put(std::move(out));
  }
};

}  // namespace

LARMOR_STAGE(Zones,
             "fluxgate.zones",
             "science zones (split at long gaps) and the apparent spin period and phase of each "
             "from the upward zero crossings of one axis");

}  // namespace larmor_fluxgate
