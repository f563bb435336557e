// report.summary: every quantity of a flight beside the others. It takes any number of
// Quantities tables (each family's `quantities` output, the simulator's truth, scores) and
// pairs their rows by canonical quantity and time t_s: two instruments' rows of the same
// quantity sit together, rows with source `truth` give the truth column (a row's own truth
// cell, where set, wins for that row), and a reference file (e.g.
// pipelines/references/thesis-1978.yaml) the reference column. Upper limits and undetermined rows
// keep their status and show no value; a truth value with nothing to compare it with is left out.

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <tuple>

#include "larmor/flight/quantities.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/sdk.hpp"
#include "references.hpp"

namespace larmor::report {

namespace columns {
// Every number of a row is in the row's `unit` (t_s in seconds).
inline constexpr TextColumn quantity{"quantity", "", "canonical quantity (or a family's own)"};
inline constexpr RealColumn t_s{"t_s", "s", "flight time it refers to; empty for none"};
inline constexpr TextColumn unit{"unit", "", "unit of every number of the row except t_s"};
inline constexpr TextColumn source{"source", "", "instrument and method; empty: none measured"};
inline constexpr TextColumn status{"status", "", "measured, upper_limit or undetermined"};
inline constexpr RealColumn value{"value", "", "the value, in unit; empty unless measured"};
inline constexpr RealColumn sigma{"sigma", "", "its one-sigma uncertainty, in unit"};
inline constexpr RealColumn limit{"limit", "", "the upper limit, in unit, when upper_limit"};
inline constexpr RealColumn truth{"truth", "", "the true value, in unit, where known"};
inline constexpr RealColumn value_minus_truth{"value_minus_truth", "",
                                              "value - truth, in unit (angles wrapped)"};
inline constexpr RealColumn reference{"reference", "", "the reference file's value, in unit"};
inline constexpr RealColumn reference_minus_truth{"reference_minus_truth", "",
                                                  "reference - truth, in unit (angles wrapped)"};
}  // namespace columns

const Schema& summary_schema() {
  using namespace columns;
  static const Schema schema{
      .name = "Summary",
      .doc = "one row per quantity, time and source (report.summary)",
      .columns = {quantity, t_s, unit, source, status, value, sigma, limit, truth,
                  value_minus_truth, reference, reference_minus_truth},
      .flags = {},
      .pass_through = false};
  return schema;
}

class Summary final : public Stage {
 public:
  InputList<Quantities> quantities{this, "quantities",
                                   "quantities of the flight: every family's, truth, scores"};
  Output<Table> summary{this, "summary",
                        "quantity, t_s, unit, source, status, value, sigma, limit, truth, "
                        "value_minus_truth, reference, reference_minus_truth",
                        summary_schema()};
  Param<Path> references{this,
                         {.name = "references",
                          .doc = "YAML file of reference values (e.g. a published reduction); "
                                 "none: no reference column values",
                          .optional = true}};

  void run(StageContext& context) override;
};

namespace {

// Two rows refer to the same time when their t_s agree to this.
constexpr double same_time_s = 1e-6;

struct Key {
  std::string quantity;
  double t_s;  // NaN: no time
};

bool same_key(const Key& a, const Key& b) {
  if (a.quantity != b.quantity) return false;
  if (std::isnan(a.t_s) || std::isnan(b.t_s)) return std::isnan(a.t_s) && std::isnan(b.t_s);
  return std::abs(a.t_s - b.t_s) <= same_time_s;
}

// All rows of one quantity at one time.
struct Group {
  Key key;
  std::string unit;
  std::vector<QuantityRow> measurements;  // every source but truth, in input order
  double truth = no_value;
  double reference = no_value;
};

// Canonical quantities in the list's order, then others by name; untimed before timed.
std::tuple<std::size_t, std::string, double> order_of(const Key& key) {
  const auto list = canonical_quantities();
  const auto it = std::find_if(list.begin(), list.end(),
                               [&](const QuantityInfo& q) { return q.name == key.quantity; });
  const auto rank = static_cast<std::size_t>(it - list.begin());
  return {rank, rank < list.size() ? std::string() : key.quantity,
          std::isnan(key.t_s) ? -1e300 : key.t_s};
}

// a - b, wrapped to (-180, 180] for angles in degrees; NaN when either is missing.
double difference(double a, double b, const std::string& unit) {
  if (std::isnan(a) || std::isnan(b)) return no_value;
  return unit == "deg" ? geo::wrap_180(a - b) : a - b;
}

QuantityRow row_of(const Quantities& table, std::size_t i) {
  QuantityRow row;
  row.quantity = table[Quantities::quantity][i];
  row.t_s = table[Quantities::t_s][i];
  row.unit = table[Quantities::unit][i];
  row.value = table[Quantities::number][i];
  row.sigma = table[Quantities::sigma][i];
  row.status = table[Quantities::status][i];
  row.limit = table[Quantities::limit][i];
  row.source = table[Quantities::source][i];
  row.truth = table[Quantities::truth][i];
  return row;
}

}  // namespace

void Summary::run(StageContext& context) {
  std::vector<Group> groups;
  const auto group_of = [&groups](const QuantityRow& row, const std::string& from) -> Group& {
    const Key key{row.quantity, row.t_s};
    for (auto& g : groups)
      if (same_key(g.key, key)) {
        if (g.unit != row.unit)
          throw DataError(fmt::format(
              "{}: {}{} is in {}, but another row gives it in {}", from, row.quantity,
              std::isnan(row.t_s) ? "" : fmt::format("({:g} s)", row.t_s), row.unit, g.unit));
        return g;
      }
    groups.push_back({key, row.unit, {}, no_value, no_value});
    return groups.back();
  };
  const auto set_once = [](double& cell, double value, const std::string& what, const Key& key) {
    if (!std::isnan(cell) && std::abs(cell - value) > 1e-12 * std::max(1.0, std::abs(value)))
      throw DataError(
          fmt::format("two different {} values of {}: {} and {}", what, key.quantity, cell, value));
    cell = value;
  };

  std::size_t truth_rows = 0;
  for (std::size_t t = 0; t < quantities.size(); ++t) {
    const auto& table = quantities[t];
    for (std::size_t i = 0; i < table.rows(); ++i) {
      auto row = row_of(table, i);
      auto& group = group_of(row, quantities.source(t));
      if (row.source == "truth") {
        ++truth_rows;
        const double value = std::isnan(row.truth) ? row.value : row.truth;
        if (!std::isnan(value)) set_once(group.truth, value, "truth", group.key);
        continue;
      }
      group.measurements.push_back(std::move(row));
    }
  }

  std::string reference_name = "none";
  if (references.get()) {
    const auto& file = references().value;
    context.record_input_file(file);
    const auto refs = read_references(file);
    for (const auto& row : refs.values) {
      auto& group = group_of(row, file.string());
      set_once(group.reference, row.value, "reference", group.key);
    }
    reference_name = fmt::format("{} ({})", refs.name, file.string());
    context.info("reference values: {}, {} quantities", refs.name, refs.values.size());
  }

  std::stable_sort(groups.begin(), groups.end(), [](const Group& a, const Group& b) {
    return order_of(a.key) < order_of(b.key);
  });

  std::vector<std::string> quantity, unit, source, status;
  std::vector<double> t_s, value, sigma, limit, truth, value_minus_truth, reference,
      reference_minus_truth;
  const auto emit = [&](const Group& g, const QuantityRow* m) {
    quantity.push_back(g.key.quantity);
    t_s.push_back(g.key.t_s);
    unit.push_back(g.unit);
    source.push_back(m ? m->source : std::string());
    status.push_back(m ? m->status : std::string());
    const bool measured = m && m->status == quantity_status::measured;
    value.push_back(measured ? m->value : no_value);
    sigma.push_back(measured ? m->sigma : no_value);
    limit.push_back(m && m->status == quantity_status::upper_limit ? m->limit : no_value);
    // A row's own truth cell (e.g. a score, whose truth is 0) wins over the truth rows'.
    const double true_value = m && !std::isnan(m->truth) ? m->truth : g.truth;
    truth.push_back(true_value);
    value_minus_truth.push_back(measured ? difference(m->value, true_value, g.unit) : no_value);
    reference.push_back(g.reference);
    reference_minus_truth.push_back(difference(g.reference, true_value, g.unit));
  };
  // Truth alone compares with nothing: such rows (e.g. truth at a time no instrument and no
  // reference refers to) are left out.
  std::size_t truth_only = 0;
  for (const auto& g : groups) {
    if (g.measurements.empty() && std::isnan(g.reference)) {
      ++truth_only;
      continue;
    }
    if (g.measurements.empty()) emit(g, nullptr);
    for (const auto& m : g.measurements) emit(g, &m);
  }

  auto table = summary.make();
  table->set(columns::quantity, std::move(quantity))
      .set(columns::t_s, std::move(t_s))
      .set(columns::unit, std::move(unit))
      .set(columns::source, std::move(source))
      .set(columns::status, std::move(status))
      .set(columns::value, std::move(value))
      .set(columns::sigma, std::move(sigma))
      .set(columns::limit, std::move(limit))
      .set(columns::truth, std::move(truth))
      .set(columns::value_minus_truth, std::move(value_minus_truth))
      .set(columns::reference, std::move(reference))
      .set(columns::reference_minus_truth, std::move(reference_minus_truth));
  table->metadata["reference"] = reference_name;
  table->metadata["truth"] = truth_rows > 0 ? "yes" : "none";
  context.info(
      "{} rows from {} quantities tables ({} truth rows; {} truth values beside no "
      "other value left out)",
      table->rows(), quantities.size(), truth_rows, truth_only);
  summary.put(std::move(table));
}

}  // namespace larmor::report

LARMOR_STAGE(larmor::report::Summary,
             "report.summary",
             "Every quantity of the flight by source, beside truth and a reference file's values");
