// template.scale_column: multiplies one real column of a table by a constant factor.
//
// A stage declares its ports and parameters as members, so `larmor describe` and `larmor
// validate` know them without running anything; run() then reads the inputs and parameters and
// puts every output. How to declare schemas, optional inputs, parameter groups and rows for
// the summary: sdk/README.md of the Larmor checkout.

#include <fmt/format.h>

#include <algorithm>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "larmor/sdk.hpp"

namespace larmor_template {

// What `scaled` writes: whatever columns the input has (a pass-through schema declares none
// and keeps them all, with their units and flag bits). A stage that writes columns of its own
// lists them here (`.columns = {key, ...}`) and fills them with table->set(key, values).
inline const larmor::Schema scaled_schema{
    .name = "scaled table",
    .doc = "the input's columns, one of them multiplied by factor",
    .columns = {},
    .flags = {},
    .pass_through = true};

class ScaleColumn final : public larmor::Stage {
 public:
  // A Table input also accepts every product derived from Table (Trajectory, SpinCounts, ...).
  larmor::Input<larmor::Table> table{this, "table", "the table to scale a column of"};
  larmor::Output<larmor::Table> scaled{
      this, "scaled", "the same table with the column multiplied by factor", scaled_schema};

  larmor::Param<std::string> column{
      this, {.name = "column", .doc = "name of the real column to scale, e.g. height_m"}};
  larmor::Param<double> factor{
      this,
      {.name = "factor", .doc = "multiplies every value of the column", .default_value = 1.0}};

  void run(larmor::StageContext& context) override {
    const larmor::Table& input = table.get();
    require_real_column(input, column());

    // Tables are immutable once handed over, so the output is a new table of the output's
    // schema: every column is copied, the chosen one multiplied. It keeps its name and unit;
    // rename it in a real stage when the factor changes the unit.
    auto output = scaled.make();
    for (const larmor::Column& source : input.columns()) {
      larmor::Column copy = source;
      if (copy.name == column()) {
        auto& values = std::get<std::vector<double>>(copy.data);
        std::transform(values.begin(), values.end(), values.begin(),
                       [&](double value) { return value * factor(); });
      }
      output->add_column(std::move(copy));
    }
    output->set_flags({input.flags().begin(), input.flags().end()});
    output->metadata = input.metadata;
    output->always_write_flags = input.always_write_flags;

    context.info("scaled column '{}' of {} rows by {}", column(), input.rows(), factor());
    scaled.put(std::move(output));
  }

 private:
  // Missing or non-real columns are errors in the data the stage was given, not bugs, so they
  // are DataErrors: the host names the stage and stops before writing anything.
  static void require_real_column(const larmor::Table& input, const std::string& name) {
    if (!input.has_column(name)) {
      std::string available;
      for (const auto& existing : input.columns())
        available += (available.empty() ? "" : ", ") + existing.name;
      throw larmor::DataError(fmt::format("the {} has no column '{}' (it has: {})",
                                          input.product_kind(), name, available));
    }
    if (!std::holds_alternative<std::vector<double>>(input.column(name).data))
      throw larmor::DataError(fmt::format(
          "column '{}' of the {} holds integers or text; only real columns can be scaled", name,
          input.product_kind()));
  }
};

}  // namespace larmor_template

LARMOR_STAGE(larmor_template::ScaleColumn,
             "template.scale_column",
             "Multiplies one real column of a table by a constant factor");
