// report.truth_quantities: the canonical quantities of a simulated flight from its per-spin
// truth table (formats.md truth_spins.csv), as rows with source `truth`, so that the summary
// puts them beside every instrument's values. A real flight has no truth: no rows.

#include <algorithm>
#include <cmath>
#include <sstream>

#include "larmor/flight/quantities.hpp"
#include "larmor/flight/truth.hpp"
#include "larmor/sdk.hpp"
#include "number_list.hpp"

namespace larmor::report {

class TruthQuantities final : public Stage {
 public:
  Input<TruthSpins> truth_spins{this, "truth_spins",
                                "simulator truth per spin; no rows for a real flight"};
  // Truth is also given at every time these tables report a timed quantity, so the rows pair
  // whatever reference time a stage chose (e.g. C at the first spin of any flight).
  InputList<Quantities> times_from{this,
                                   "times_from",
                                   "quantities whose timed rows' t_s are truth times too",
                                   true,
                                   {Quantities::t_s}};
  Output<Quantities> quantities{this, "quantities",
                                "canonical truth quantities, source truth, value = truth"};
  Param<std::string> times{this,
                           {.name = "times_s",
                            .unit = "s",
                            .doc = "flight times of the timed quantities (CRA, SRA, RA_C, ...), "
                                   "separated by commas or spaces",
                            .default_value = std::string("200")}};

  void run(StageContext& context) override;
};

namespace {}  // namespace

void TruthQuantities::run(StageContext& context) {
  auto at = plugins::number_list(times);
  for (std::size_t i = 0; i < times_from.size(); ++i)
    for (const double t : times_from[i][Quantities::t_s])
      if (std::isfinite(t) && std::find(at.begin(), at.end(), t) == at.end()) at.push_back(t);
  std::sort(at.begin(), at.end());
  const auto& truth = truth_spins.get();
  auto rows = truth_quantities(truth, at);
  if (rows->rows() == 0)
    context.info("no simulator truth ({} spins): no truth quantities", truth.rows());
  else
    context.info("{} truth quantities from {} spins", rows->rows(), truth.rows());
  quantities.put(std::move(rows));
}

}  // namespace larmor::report

LARMOR_STAGE(larmor::report::TruthQuantities,
             "report.truth_quantities",
             "The canonical truth quantities of a simulated flight from its per-spin truth");
