// starsensor.detection_scores: detected pulses against the simulator's truth per transit
// (issue 9's detection targets; physics.md sec. 5.1 "Blends"). Rules:
//
// - A detection matches a truth transit when its centre is within half the transit's pulse
//   width; of several such transits it belongs to the brightest (a blend's pulse is the
//   brighter star's). A detection that matches none is a false pulse ("no simulated transit
//   within half a width").
// - Two transits closer than their pulse widths, |t_i - t_j| < (w_i + w_j)/2, overlap. A
//   transit is blended when it overlaps one that the detector could notice, of expected SNR at
//   least `blend_min_snr` (2 by default: the faint sea of V 6-6.5 stars, SNR ~1, overlaps
//   almost every transit and moves nothing measurable). Blended transits are counted apart.
// - The expected matched-filter SNR of a transit of area A and width w in white noise sigma
//   per sample at fs is SNR = (A/w) sqrt(w fs) / sigma (a boxcar of w fs samples of height
//   A/w). sigma: the parameter `noise_per_sample` when set, else the noise the detection
//   measured (the pulses' metadata noise_per_sample), else 0.05 (the 1978 simulated sensor);
//   fs: `sample_rate_Hz` when set, else the pulses' metadata, else 50 kHz.
// - Per 0.5 mag bin down to `faintest_V_mag` (6.5): transits, blended ones, the completeness
//   of the unblended ones, and the RMS of the timing error (detected minus true payload time)
//   of the unblended ones found, with the RMS of their pulls (error / reported sigma_t_s).
// - The target: the fraction of unblended transits with expected SNR >= `target_snr`
//   (8) that were found.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "larmor/flight/quantities.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/sdk.hpp"

namespace larmor::starsensor {

namespace {

constexpr RealColumn V_min{"V_min_mag", "mag", "bin's brightest magnitude (inclusive)"};
constexpr RealColumn V_max{"V_max_mag", "mag", "bin's faintest magnitude (exclusive)"};
constexpr IntegerColumn transits_column{"transits", "", "simulated transits in the bin"};
constexpr IntegerColumn blended_column{"blended", "", "of them blended"};
constexpr IntegerColumn unblended_column{"unblended", "", "of them unblended"};
constexpr IntegerColumn found_column{"found_unblended", "", "unblended transits detected"};
constexpr IntegerColumn found_blended_column{"found_blended", "",
                                             "blended transits given a detection"};
constexpr RealColumn completeness_column{"completeness", "",
                                         "found_unblended / unblended (empty when none)"};
constexpr RealColumn timing_rms_column{"timing_rms_s", "s",
                                       "RMS of detected minus true t_s, unblended found"};
constexpr RealColumn sigma_rms_column{"sigma_t_rms_s", "s",
                                      "RMS of the reported sigma_t_s of the same pulses"};
constexpr RealColumn pull_rms_column{"pull_rms", "",
                                     "RMS of (detected - true t_s) / sigma_t_s, unblended found"};
constexpr RealColumn snr_column{"expected_snr_median", "",
                                "median expected matched-filter SNR of the bin's transits"};

const Schema& bins_schema() {
  static const Schema schema{
      .name = "DetectionScoreBins",
      .doc = "detection against truth per 0.5 mag bin (starsensor.detection_scores)",
      .columns = {V_min, V_max, transits_column, blended_column, unblended_column, found_column,
                  found_blended_column, completeness_column, timing_rms_column, sigma_rms_column,
                  pull_rms_column, snr_column},
      .flags = {},
      .pass_through = false};
  return schema;
}

double metadata_number(const Product& product, const std::string& key) {
  const auto it = product.metadata.find(key);
  if (it == product.metadata.end()) return NAN;
  try {
    return std::stod(it->second);
  } catch (const std::exception&) {
    return NAN;
  }
}

double median_of(std::vector<double> values) {
  if (values.empty()) return NAN;
  auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace

class DetectionScores final : public Stage {
 public:
  Input<TimedStarPulses> pulses{this, "pulses", "detected pulses (payload time)"};
  Input<TruthStars> truth_stars{this, "truth_stars", "the simulator's truth per transit"};
  Output<Table> bins{this, "bins",
                     "per 0.5 mag: transits, blended, completeness of the unblended, timing "
                     "error RMS and pull RMS",
                     bins_schema()};
  Output<Quantities> quantities{this, "quantities",
                                "completeness at expected SNR >= 8 (unblended), false pulses "
                                "per second, blends, timing pull"};

  Param<double> noise{this,
                      {.name = "noise_per_sample",
                       .unit = "detector",
                       .doc = "white-noise sigma per sample for the expected SNR (0: the noise "
                              "the detection measured, else 0.05)",
                       .default_value = 0.0,
                       .min = 0.0}};
  Param<double> rate{this,
                     {.name = "sample_rate_Hz",
                      .unit = "Hz",
                      .doc = "sample rate for the expected SNR (0: the detection's, else 50 kHz)",
                      .default_value = 0.0,
                      .min = 0.0}};
  Param<double> target_snr{this,
                           {.name = "target_snr",
                            .doc = "expected SNR from which every unblended transit should be "
                                   "found",
                            .default_value = 8.0,
                            .min = 0.0}};
  Param<double> blend_min_snr{this,
                              {.name = "blend_min_snr",
                               .doc = "an overlapping transit of at least this expected SNR "
                                      "makes a blend",
                               .default_value = 2.0,
                               .min = 0.0}};
  Param<double> faintest{
      this,
      {.name = "faintest_V_mag", .unit = "mag", .doc = "faintest bin edge", .default_value = 6.5}};

  void run(StageContext& context) override {
    const auto& detected = pulses.get();
    const auto& truth = truth_stars.get();
    QuantitiesBuilder report("starsensor.detection_scores");
    auto table = bins.make();
    if (truth.rows() == 0) {
      if (detected.rows() == 0)
        context.info("no star data: no truth transits and no pulses");
      else
        context.info("no truth transits (not a simulated flight): nothing to score against");
      set_bins(*table, {});
      bins.put(std::move(table));
      quantities.put(report.undetermined("detection_completeness_snr8", "")
                         .undetermined("false_pulses_per_s", "1/s")
                         .build());
      return;
    }

    const double sigma = noise() > 0 ? noise()
                         : std::isfinite(metadata_number(detected, "noise_per_sample"))
                             ? metadata_number(detected, "noise_per_sample")
                             : 0.05;
    const double fs = rate() > 0 ? rate()
                      : std::isfinite(metadata_number(detected, "sample_rate_Hz"))
                          ? metadata_number(detected, "sample_rate_Hz")
                          : 50000.0;

    // Truth in time order, with each transit's expected SNR and blend status.
    const auto t_true = truth[TruthStars::t_s];
    const auto w_true = truth[TruthStars::width_s];
    const auto area_true = truth[TruthStars::amplitude_true];
    const auto mag = truth[TruthStars::mag];
    const auto bsn = truth[TruthStars::bsn];
    const std::size_t m = truth.rows();
    std::vector<std::size_t> order(m);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return t_true[a] < t_true[b]; });
    std::vector<double> t(m), w(m), snr(m), V(m);
    std::vector<bool> real(m);
    double widest = 0;
    for (std::size_t k = 0; k < m; ++k) {
      const auto i = order[k];
      t[k] = t_true[i];
      w[k] = w_true[i];
      V[k] = mag[i];
      real[k] = bsn[i] != 0;  // bsn 0: a false pulse the simulator put in
      snr[k] = w[k] > 0 ? (area_true[i] / w[k]) * std::sqrt(w[k] * fs) / sigma : 0.0;
      widest = std::max(widest, w[k]);
    }
    std::vector<bool> blended(m, false);
    for (std::size_t k = 0; k < m; ++k)
      for (std::size_t j = k + 1; j < m && t[j] - t[k] < widest; ++j)
        if (std::abs(t[j] - t[k]) < 0.5 * (w[j] + w[k])) {
          if (snr[j] >= blend_min_snr()) blended[k] = true;
          if (snr[k] >= blend_min_snr()) blended[j] = true;
        }

    // Each usable detection to the brightest transit within half its width.
    const auto t_detected = detected[TimedStarPulses::t_s];
    const auto sigma_detected = detected[TimedStarPulses::sigma_t_s];
    const auto flags = detected.flags();
    std::vector<std::ptrdiff_t> match_of(m, -1);  // closest detection of each transit
    std::size_t usable = 0, false_pulses = 0, duplicates = 0;
    double t_first = INFINITY, t_last = -INFINITY;
    for (std::size_t d = 0; d < detected.rows(); ++d) {
      if (!flags.empty() && flags[d] != 0) continue;
      ++usable;
      const double td = t_detected[d];
      t_first = std::min(t_first, td);
      t_last = std::max(t_last, td);
      auto k =
          static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), td - widest) - t.begin());
      std::ptrdiff_t best = -1;
      for (; k < m && t[k] <= td + widest; ++k)
        if (real[k] && std::abs(td - t[k]) < 0.5 * w[k] &&
            (best < 0 || V[k] < V[static_cast<std::size_t>(best)]))
          best = static_cast<std::ptrdiff_t>(k);
      if (best < 0) {
        ++false_pulses;
        continue;
      }
      auto& previous = match_of[static_cast<std::size_t>(best)];
      if (previous >= 0) {
        ++duplicates;
        if (std::abs(t_detected[static_cast<std::size_t>(previous)] -
                     t[static_cast<std::size_t>(best)]) <=
            std::abs(td - t[static_cast<std::size_t>(best)]))
          continue;
      }
      previous = static_cast<std::ptrdiff_t>(d);
    }

    // The scored span: the truth's (a simulated window), else the detections'.
    const double span_s = m > 1 ? (t.back() - t.front()) : std::max(0.0, t_last - t_first);

    // Bins.
    const double brightest =
        m > 0 ? std::floor(*std::min_element(V.begin(), V.end()) * 2) / 2 : faintest() - 0.5;
    const auto bin_count =
        static_cast<std::size_t>(std::max(1.0, std::ceil((faintest() - brightest) / 0.5)));
    struct Bin {
      std::int64_t transits = 0, blended = 0, unblended = 0, found = 0, found_blended = 0;
      double error2 = 0, sigma2 = 0, pull2 = 0;
      std::vector<double> snr;
    };
    std::vector<Bin> per_bin(bin_count);
    std::size_t target_transits = 0, target_found = 0;
    double target_pull2 = 0;
    std::vector<double> target_pulls;
    std::size_t blended_detectable = 0, detectable = 0;
    for (std::size_t k = 0; k < m; ++k) {
      if (!real[k]) continue;
      if (snr[k] >= target_snr()) {
        ++detectable;
        blended_detectable += blended[k] ? 1 : 0;
      }
      const auto found = match_of[k] >= 0;
      if (!blended[k] && snr[k] >= target_snr()) {
        ++target_transits;
        if (found) {
          ++target_found;
          const auto d = static_cast<std::size_t>(match_of[k]);
          const double pull = (t_detected[d] - t[k]) / sigma_detected[d];
          target_pull2 += pull * pull;
          target_pulls.push_back(pull);
        }
      }
      if (V[k] > faintest()) continue;
      const auto b = std::min(bin_count - 1, static_cast<std::size_t>((V[k] - brightest) / 0.5));
      auto& bin = per_bin[b];
      ++bin.transits;
      bin.snr.push_back(snr[k]);
      if (blended[k]) {
        ++bin.blended;
        bin.found_blended += found ? 1 : 0;
        continue;
      }
      ++bin.unblended;
      if (!found) continue;
      ++bin.found;
      const auto d = static_cast<std::size_t>(match_of[k]);
      const double error = t_detected[d] - t[k];
      bin.error2 += error * error;
      bin.sigma2 += sigma_detected[d] * sigma_detected[d];
      bin.pull2 += (error / sigma_detected[d]) * (error / sigma_detected[d]);
    }

    Columns columns;
    for (std::size_t b = 0; b < bin_count; ++b) {
      const auto& bin = per_bin[b];
      columns.V_min.push_back(brightest + 0.5 * static_cast<double>(b));
      columns.V_max.push_back(brightest + 0.5 * static_cast<double>(b + 1));
      columns.transits.push_back(bin.transits);
      columns.blended.push_back(bin.blended);
      columns.unblended.push_back(bin.unblended);
      columns.found.push_back(bin.found);
      columns.found_blended.push_back(bin.found_blended);
      const auto found = static_cast<double>(bin.found);
      columns.completeness.push_back(bin.unblended > 0 ? found / static_cast<double>(bin.unblended)
                                                       : NAN);
      columns.timing_rms.push_back(bin.found > 0 ? std::sqrt(bin.error2 / found) : NAN);
      columns.sigma_rms.push_back(bin.found > 0 ? std::sqrt(bin.sigma2 / found) : NAN);
      columns.pull_rms.push_back(bin.found > 0 ? std::sqrt(bin.pull2 / found) : NAN);
      columns.snr.push_back(median_of(bin.snr));
      if (bin.transits > 0)
        context.info(
            "V {:4.1f}-{:4.1f}: {:7} transits, {:6} blended, completeness {:6.4f} of {:7} "
            "unblended, timing RMS {:.3g} s (pull RMS {:.3f}), median expected SNR {:.1f}",
            columns.V_min.back(), columns.V_max.back(), bin.transits, bin.blended,
            columns.completeness.back(), bin.unblended, columns.timing_rms.back(),
            columns.pull_rms.back(), columns.snr.back());
    }
    set_bins(*table, std::move(columns));
    bins.put(std::move(table));

    const double completeness = target_transits > 0 ? static_cast<double>(target_found) /
                                                          static_cast<double>(target_transits)
                                                    : NAN;
    const double false_rate = span_s > 0 ? static_cast<double>(false_pulses) / span_s : NAN;
    context.info(
        "expected SNR >= {}: {} of {} unblended transits found ({:.5f}); {} of {} such transits "
        "blended; {} false pulses of {} ({:.3f}/s over {:.1f} s); {} duplicate detections "
        "(sigma {} per sample, fs {} Hz)",
        target_snr(), target_found, target_transits, completeness, blended_detectable, detectable,
        false_pulses, usable, false_rate, span_s, duplicates, sigma, fs);
    if (target_transits > 0)
      report.measured("detection_completeness_snr8", completeness,
                      std::sqrt(std::max(completeness * (1 - completeness), 1e-12) /
                                static_cast<double>(target_transits)),
                      "");
    else
      report.undetermined("detection_completeness_snr8", "");
    report.measured("transits_snr8_unblended", static_cast<double>(target_transits), no_value, "")
        .measured("transits_snr8_blended", static_cast<double>(blended_detectable), no_value, "")
        .measured("false_pulses", static_cast<double>(false_pulses), no_value, "")
        .measured("duplicate_detections", static_cast<double>(duplicates), no_value, "");
    if (span_s > 0)
      report.measured(
          "false_pulses_per_s", false_rate,
          std::sqrt(static_cast<double>(std::max<std::size_t>(false_pulses, 1))) / span_s, "1/s");
    else
      report.undetermined("false_pulses_per_s", "1/s");
    if (target_found > 0) {
      // The pulls' RMS, and their width from the median absolute deviation (1.4826 MAD: the
      // core of the distribution, not the few pulses a faint neighbour pulled off).
      std::vector<double> absolute;
      std::size_t beyond = 0;
      for (const double pull : target_pulls) {
        absolute.push_back(std::abs(pull));
        beyond += std::abs(pull) > 4 ? 1 : 0;
      }
      const double robust_width = 1.4826 * median_of(absolute);
      report
          .measured("timing_pull_rms_snr8",
                    std::sqrt(target_pull2 / static_cast<double>(target_found)), no_value, "")
          .measured("timing_pull_mad_width_snr8", robust_width, no_value, "")
          .measured("timing_pull_beyond_4_fraction_snr8",
                    static_cast<double>(beyond) / static_cast<double>(target_found), no_value, "");
      context.info("timing pulls of those found: RMS {:.3f}, 1.4826 MAD {:.3f}, {} of {} beyond 4",
                   std::sqrt(target_pull2 / static_cast<double>(target_found)), robust_width,
                   beyond, target_found);
    }
    quantities.put(report.build());
  }

 private:
  struct Columns {
    std::vector<double> V_min, V_max;
    std::vector<std::int64_t> transits, blended, unblended, found, found_blended;
    std::vector<double> completeness, timing_rms, sigma_rms, pull_rms, snr;
  };
  static void set_bins(Table& table, Columns c) {
    table.set(V_min, std::move(c.V_min));
    table.set(V_max, std::move(c.V_max));
    table.set(transits_column, std::move(c.transits));
    table.set(blended_column, std::move(c.blended));
    table.set(unblended_column, std::move(c.unblended));
    table.set(found_column, std::move(c.found));
    table.set(found_blended_column, std::move(c.found_blended));
    table.set(completeness_column, std::move(c.completeness));
    table.set(timing_rms_column, std::move(c.timing_rms));
    table.set(sigma_rms_column, std::move(c.sigma_rms));
    table.set(pull_rms_column, std::move(c.pull_rms));
    table.set(snr_column, std::move(c.snr));
  }
};

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::DetectionScores,
             "starsensor.detection_scores",
             "Detected star pulses against the simulator's truth: completeness and timing per "
             "0.5 mag, false pulses per second, blends apart");
