// starsensor.identification_scores: how many pulses starsensor.identify got right, against the
// simulator's truth_stars.csv, by the rule (physics.md sec. 5.1, "Blends"):
// - a pulse matches a truth transit when its centre is within half the transit's width; in a
//   blend (two truth transits closer than their half-widths summed) it belongs to the brighter;
// - the expected matched-filter SNR of a boxcar of area A and width w in white noise sigma per
//   sample at rate fs is (A / w) sqrt(w fs) / sigma; the targets count the unblended transits
//   of expected SNR >= snr_min apart (the detection scores use the same rule);
// - correct: a detected transit whose pulse carries its star's BSC number; wrong: a detected
//   transit whose pulse carries another star's number; unidentified: a
//   detected transit whose pulse has bsn 0. An identified pulse with no truth transit within
//   half a width (a false pulse) is counted apart from the wrong ones.

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/sdk.hpp"

namespace larmor::starsensor {

class IdentificationScores final : public Stage {
 public:
  Input<StarIdentification> identification{this, "identification", "starsensor.identify"};
  Input<TruthStars> truth{this,
                          "truth_stars",
                          "the simulator's transits (no rows: no truth)",
                          {TruthStars::bsn, TruthStars::mag, TruthStars::t_s,
                           TruthStars::amplitude_true, TruthStars::width_s}};
  Output<Quantities> quantities{
      this, "quantities",
      "correct, wrong and unidentified fractions (all; unblended with expected SNR >= snr_min; "
      "blends apart) and their counts"};

  Param<double> noise{this,
                      {.name = "noise_sigma",
                       .doc = "white noise per sample of the detector (expected SNR)",
                       .default_value = 0.05,
                       .min = 0.0}};
  Param<double> rate{this,
                     {.name = "sample_rate_Hz",
                      .unit = "Hz",
                      .doc = "detector sample rate (expected SNR)",
                      .default_value = 50000.0,
                      .min = 0.0}};
  Param<double> snr_min{this,
                        {.name = "snr_min",
                         .doc = "transits of at least this expected SNR are scored apart",
                         .default_value = 8.0,
                         .min = 0.0}};

  void run(StageContext& context) override {
    const auto& id = identification.get();
    const auto& stars = truth.get();
    QuantitiesBuilder q("starsensor.identification_scores");
    const auto status = id.metadata.count("status") ? id.metadata.at("status") : std::string();
    if (stars.rows() == 0 || status == star_status::no_star_data) {
      context.info("{}", stars.rows() == 0 ? "no truth_stars: nothing to score" : "no star data");
      for (const auto* name : names) q.undetermined(name, "");
      quantities.put(q.build());
      return;
    }

    // Truth transits in time order, with their blend status.
    const auto truth_t = stars[TruthStars::t_s];
    const auto truth_bsn = stars[TruthStars::bsn];
    const auto truth_mag = stars[TruthStars::mag];
    const auto truth_area = stars[TruthStars::amplitude_true];
    const auto truth_width = stars[TruthStars::width_s];
    std::vector<std::size_t> order(stars.rows());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return truth_t[a] < truth_t[b]; });
    std::vector<double> tt(order.size()), tw(order.size()), tm(order.size()), snr(order.size());
    std::vector<std::int64_t> tb(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) {
      const std::size_t i = order[k];
      tt[k] = truth_t[i];
      tw[k] = truth_width[i];
      tm[k] = truth_bsn[i] == 0 ? 99.0 : truth_mag[i];  // a false pulse is never the brighter
      tb[k] = truth_bsn[i];
      snr[k] = expected_snr(truth_area[i], truth_width[i]);
    }
    std::vector<char> blended(tt.size(), 0);
    {
      double widest = 0;
      for (double w : tw) widest = std::max(widest, w);
      for (std::size_t k = 0; k < tt.size(); ++k)
        for (std::size_t j = k + 1; j < tt.size() && tt[j] - tt[k] < widest; ++j)
          if (tb[j] != 0 && tb[k] != 0 && tt[j] - tt[k] < 0.5 * (tw[j] + tw[k]))
            blended[j] = blended[k] = 1;
    }

    // Each pulse's truth transit: the brightest whose half-width holds its centre.
    const auto t = id[StarIdentification::t_s];
    const auto bsn = id[StarIdentification::bsn];
    const auto flags = id.flags();
    const double widest = tw.empty() ? 0.0 : *std::max_element(tw.begin(), tw.end());
    std::vector<long> truth_of(id.rows(), -1);
    std::vector<long> pulse_of(tt.size(), -1);
    for (std::size_t i = 0; i < id.rows(); ++i) {
      if (!std::isfinite(t[i]) || (flags.size() > i && (flags[i] & star_id_flag::excluded)))
        continue;
      auto k = static_cast<std::size_t>(std::lower_bound(tt.begin(), tt.end(), t[i] - widest) -
                                        tt.begin());
      long chosen = -1;
      for (; k < tt.size() && tt[k] <= t[i] + widest; ++k)
        if (std::abs(t[i] - tt[k]) <= 0.5 * tw[k] &&
            (chosen < 0 || tm[k] < tm[static_cast<std::size_t>(chosen)]))
          chosen = static_cast<long>(k);
      truth_of[i] = chosen;
      if (chosen >= 0 && pulse_of[static_cast<std::size_t>(chosen)] < 0)
        pulse_of[static_cast<std::size_t>(chosen)] = static_cast<long>(i);
    }

    // Per class of truth transits: detected, correct, unidentified; and wrong among pulses.
    struct Tally {
      std::size_t detected = 0, correct = 0, unidentified = 0, identified = 0, wrong = 0;
    };
    Tally bright, all, blends;
    for (std::size_t k = 0; k < tt.size(); ++k) {
      if (tb[k] == 0 || pulse_of[k] < 0) continue;
      const auto i = static_cast<std::size_t>(pulse_of[k]);
      Tally* classes[] = {&all, blended[k] ? &blends : nullptr,
                          !blended[k] && snr[k] >= snr_min() ? &bright : nullptr};
      for (Tally* c : classes) {
        if (!c) continue;
        ++c->detected;
        if (bsn[i] == tb[k]) ++c->correct;
        if (bsn[i] == 0) ++c->unidentified;
      }
    }
    std::size_t identified_unblended = 0, wrong_unblended = 0, wrong_blended = 0,
                identified_blended = 0, identified_false = 0, identified_pulses = 0;
    for (std::size_t i = 0; i < id.rows(); ++i) {
      if (bsn[i] == 0) continue;
      ++identified_pulses;
      const long k = truth_of[i];
      // A pulse with no truth transit within half a width is a false pulse (a simulated one,
      // or a faint star's pulse that noise moved that far): counted apart.
      if (k < 0 || tb[static_cast<std::size_t>(k)] == 0) {
        ++identified_false;
        continue;
      }
      const bool in_blend = blended[static_cast<std::size_t>(k)];
      const bool right = tb[static_cast<std::size_t>(k)] == bsn[i];
      if (in_blend) {
        ++identified_blended;
        wrong_blended += right ? 0 : 1;
      } else {
        ++identified_unblended;
        wrong_unblended += right ? 0 : 1;
      }
    }
    const auto fraction = [](std::size_t a, std::size_t b) {
      return b > 0 ? static_cast<double>(a) / static_cast<double>(b) : no_value;
    };
    const auto put = [&](const char* name, double value) {
      if (std::isfinite(value))
        q.measured(name, value, no_value, "");
      else
        q.undetermined(name, "");
    };
    put(names[0], fraction(bright.correct, bright.detected));
    put(names[1], fraction(bright.unidentified, bright.detected));
    put(names[2],
        fraction(bright.detected - bright.correct - bright.unidentified, bright.detected));
    put(names[3], fraction(wrong_unblended, identified_unblended));
    put(names[4], fraction(all.correct, all.detected));
    put(names[5], fraction(blends.correct, blends.detected));
    put(names[6], fraction(wrong_blended, identified_blended));
    put(names[7], static_cast<double>(bright.detected));
    put(names[8], static_cast<double>(identified_unblended));
    put(names[9], static_cast<double>(blends.detected));
    put(names[10], fraction(identified_false, identified_pulses));
    context.info(
        "unblended, SNR >= {}: {} detected, {:.4f} correct, {:.4f} unidentified; identified "
        "unblended pulses: {} with {:.4f} wrong; blends: {} detected, {:.4f} correct; {} "
        "identified pulses with no truth transit within half a width",
        snr_min(), bright.detected, fraction(bright.correct, bright.detected),
        fraction(bright.unidentified, bright.detected), identified_unblended,
        fraction(wrong_unblended, identified_unblended), blends.detected,
        fraction(blends.correct, blends.detected), identified_false);
    quantities.put(q.build());
  }

  static constexpr const char* names[] = {
      "star_id_correct_fraction_snr_min",        // unblended, SNR >= snr_min, of those detected
      "star_id_unidentified_fraction_snr_min",   // the same, bsn 0
      "star_id_misidentified_fraction_snr_min",  // the same, another star
      "star_id_wrong_fraction_unblended",        // of identified unblended transits
      "star_id_correct_fraction_all",            // every detected transit
      "star_id_correct_fraction_blends",         // detected blends, the brighter star
      "star_id_wrong_fraction_blends",           // of identified blended pulses
      "star_id_scored_transits_snr_min",         // counts
      "star_id_identified_unblended_pulses",
      "star_id_detected_blends",
      "star_id_false_pulses_identified_fraction"};  // of identified pulses: no truth there

 private:
  [[nodiscard]] double expected_snr(double area, double width) const {
    if (!(width > 0) || !(noise() > 0)) return 0;
    return (area / width) * std::sqrt(width * rate()) / noise();
  }
};

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::IdentificationScores,
             "starsensor.identification_scores",
             "Correct, wrong and unidentified fractions of the star identification (truth)");
