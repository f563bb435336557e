#pragma once
// BRIDGE until the readers' `truth_spins` outputs are `Output<TruthSpins>` (helper C): the
// report stages take a plain table and view it as TruthSpins. Afterwards the inputs become
// `Input<TruthSpins>` and this header goes.

#include <memory>

#include "larmor/flight/flight.hpp"

namespace larmor::report {

inline std::shared_ptr<const TruthSpins> as_truth_spins(const Table& table) {
  if (const auto* typed = dynamic_cast<const TruthSpins*>(&table))
    return {std::shared_ptr<const TruthSpins>{}, typed};
  return std::make_shared<TruthSpins>(table, TruthSpins::kind_schema());
}

}  // namespace larmor::report
