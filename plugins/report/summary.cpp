// report.summary: every quantity of a flight beside the others. It takes any number of
// Quantities tables (each family's `quantities` output, the simulator's truth, scores) and
// pairs their rows by canonical quantity and time t_s: two instruments' rows of the same
// quantity sit together, rows with source `truth` give the truth column (a row's own truth
// cell, where set, wins for that row), and a reference file (e.g.
// pipelines/references/thesis-1978.yaml) the reference column. Upper limits and undetermined rows
// keep their status and show no value; a truth value with nothing to compare it with is left out.
// A reference file may give one value per instrument (the thesis's magnetometer-only and star-
// sensor results): a row shows the value of its own instrument (its source's family, the part
// before the first '.'), else one given for every instrument; a quantity nobody measured shows
// the file's first value for it.
//
// The comparison (thesis ch. 3.3): every quantity at one time that both the magnetometer
// (sources `magnetometer.*`) and the star sensor (`starsensor.*`) report, one row per pair of
// their rows: both statuses, values and sigmas, magnetometer - star sensor (angles wrapped), the
// combined sigma of the two (or the one that is known, as `sigmas` says) and the difference in
// it, the reference file's value for each instrument, and the truth. The thesis took the star
// sensor as truth; in a simulation the truth column tells which instrument is off.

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

// The comparison's columns: the magnetometer's row and the star sensor's side by side.
namespace comparison_columns {
inline constexpr TextColumn magnetometer_source{"magnetometer_source", "",
                                                "the magnetometer's source (method)"};
inline constexpr TextColumn magnetometer_status{"magnetometer_status", "",
                                                "measured, upper_limit or undetermined"};
inline constexpr RealColumn magnetometer_value{"magnetometer_value", "",
                                               "the magnetometer's value, in unit"};
inline constexpr RealColumn magnetometer_sigma{"magnetometer_sigma", "", "its sigma, in unit"};
inline constexpr TextColumn starsensor_source{"starsensor_source", "",
                                              "the star sensor's source (method)"};
inline constexpr TextColumn starsensor_status{"starsensor_status", "",
                                              "measured, upper_limit or undetermined"};
inline constexpr RealColumn starsensor_value{"starsensor_value", "",
                                             "the star sensor's value, in unit"};
inline constexpr RealColumn starsensor_sigma{"starsensor_sigma", "", "its sigma, in unit"};
inline constexpr RealColumn magnetometer_minus_starsensor{
    "magnetometer_minus_starsensor", "", "magnetometer - star sensor, in unit (angles wrapped)"};
inline constexpr RealColumn sigma_difference{
    "sigma_difference", "", "sqrt of the sum of the known sigmas squared, in unit"};
inline constexpr RealColumn difference_in_sigmas{"difference_in_sigmas", "",
                                                 "the difference over sigma_difference"};
inline constexpr TextColumn sigmas{"sigmas", "",
                                   "the sigmas in sigma_difference: both, magnetometer, "
                                   "starsensor, or none (also when there is no difference)"};
inline constexpr RealColumn reference_magnetometer{
    "reference_magnetometer", "", "the reference file's magnetometer value, in unit"};
inline constexpr RealColumn reference_starsensor{"reference_starsensor", "",
                                                 "the reference file's star-sensor value, in unit"};
}  // namespace comparison_columns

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

const Schema& comparison_schema() {
  using namespace comparison_columns;
  static const Schema schema{
      .name = "Comparison",
      .doc =
          "magnetometer against star sensor, one row per pair of their rows of a quantity "
          "at a time (report.summary)",
      .columns = {columns::quantity, columns::t_s, columns::unit, magnetometer_source,
                  magnetometer_status, magnetometer_value, magnetometer_sigma, starsensor_source,
                  starsensor_status, starsensor_value, starsensor_sigma,
                  magnetometer_minus_starsensor, sigma_difference, difference_in_sigmas, sigmas,
                  reference_magnetometer, reference_starsensor, columns::truth},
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
  Output<Table> comparison{this, "comparison",
                           "magnetometer against star sensor per quantity and time: both values "
                           "and sigmas, the difference in sigmas, the reference values of each",
                           comparison_schema()};
  Param<Path> references{this,
                         {.name = "references",
                          .doc = "YAML file of reference values (e.g. a published reduction); "
                                 "none: no reference column values. Values may name their "
                                 "instrument (magnetometer, starsensor)",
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

// The two instruments the comparison pairs (source families).
constexpr std::string_view magnetometer_family = "magnetometer";
constexpr std::string_view starsensor_family = "starsensor";

// One reference value of a quantity at a time.
struct Reference {
  std::string instrument;  // empty: any
  double value = no_value;
};

// All rows of one quantity at one time.
struct Group {
  Key key;
  std::string unit;
  std::vector<QuantityRow> measurements;  // every source but truth, in input order
  double truth = no_value;
  std::vector<Reference> references;  // in file order

  // The reference value for a row of this instrument: its own, else one for any instrument;
  // with no instrument ("", a row nobody measured), the first given.
  [[nodiscard]] double reference_for(const std::string& instrument) const {
    if (instrument.empty()) return references.empty() ? no_value : references.front().value;
    for (const auto& r : references)
      if (r.instrument == instrument) return r.value;
    for (const auto& r : references)
      if (r.instrument.empty()) return r.value;
    return no_value;
  }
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

// One row per pair of a magnetometer row and a star-sensor row of one quantity at one time,
// in the summary's order; quantities only one instrument gives are left out.
std::shared_ptr<Table> compare_instruments(std::shared_ptr<Table> table,
                                           const std::vector<Group>& groups,
                                           StageContext& context) {
  using namespace comparison_columns;
  std::vector<std::string> quantity, unit, m_source, m_status, s_source, s_status, sigmas_used;
  std::vector<double> t_s, m_value, m_sigma, s_value, s_sigma, diff, sigma_diff, in_sigmas, ref_m,
      ref_s, truth;
  const auto value_of = [](const QuantityRow& r) {
    return r.status == quantity_status::measured ? r.value : no_value;
  };
  const auto sigma_of = [](const QuantityRow& r) {
    return r.status == quantity_status::measured ? r.sigma : no_value;
  };
  std::size_t both_measured = 0, beyond_three = 0;
  for (const auto& g : groups) {
    std::vector<const QuantityRow*> from_magnetometer, from_starsensor;
    for (const auto& m : g.measurements) {
      const auto family = instrument_of(m.source);
      if (family == magnetometer_family) from_magnetometer.push_back(&m);
      if (family == starsensor_family) from_starsensor.push_back(&m);
    }
    for (const auto* m : from_magnetometer)
      for (const auto* s : from_starsensor) {
        quantity.push_back(g.key.quantity);
        t_s.push_back(g.key.t_s);
        unit.push_back(g.unit);
        m_source.push_back(m->source);
        m_status.push_back(m->status);
        m_value.push_back(value_of(*m));
        m_sigma.push_back(sigma_of(*m));
        s_source.push_back(s->source);
        s_status.push_back(s->status);
        s_value.push_back(value_of(*s));
        s_sigma.push_back(sigma_of(*s));
        diff.push_back(difference(m_value.back(), s_value.back(), g.unit));
        // Only the sigmas that are known, and only beside a difference; `sigmas` says which.
        const bool has_difference = std::isfinite(diff.back());
        const bool has_m = has_difference && std::isfinite(m_sigma.back());
        const bool has_s = has_difference && std::isfinite(s_sigma.back());
        const double combined =
            has_m || has_s ? std::hypot(has_m ? m_sigma.back() : 0.0, has_s ? s_sigma.back() : 0.0)
                           : no_value;
        sigmas_used.push_back(has_m && has_s ? "both"
                              : has_m        ? std::string(magnetometer_family)
                              : has_s        ? std::string(starsensor_family)
                                             : "none");
        sigma_diff.push_back(combined);
        in_sigmas.push_back(combined > 0 ? diff.back() / combined : no_value);
        ref_m.push_back(g.reference_for(std::string(magnetometer_family)));
        ref_s.push_back(g.reference_for(std::string(starsensor_family)));
        const double true_value = !std::isnan(s->truth)   ? s->truth
                                  : !std::isnan(m->truth) ? m->truth
                                                          : g.truth;
        truth.push_back(true_value);
        if (std::isfinite(diff.back())) ++both_measured;
        if (std::abs(in_sigmas.back()) > 3) ++beyond_three;
      }
  }
  table->set(columns::quantity, std::move(quantity))
      .set(columns::t_s, std::move(t_s))
      .set(columns::unit, std::move(unit))
      .set(magnetometer_source, std::move(m_source))
      .set(magnetometer_status, std::move(m_status))
      .set(magnetometer_value, std::move(m_value))
      .set(magnetometer_sigma, std::move(m_sigma))
      .set(starsensor_source, std::move(s_source))
      .set(starsensor_status, std::move(s_status))
      .set(starsensor_value, std::move(s_value))
      .set(starsensor_sigma, std::move(s_sigma))
      .set(magnetometer_minus_starsensor, std::move(diff))
      .set(sigma_difference, std::move(sigma_diff))
      .set(difference_in_sigmas, std::move(in_sigmas))
      .set(sigmas, std::move(sigmas_used))
      .set(reference_magnetometer, std::move(ref_m))
      .set(reference_starsensor, std::move(ref_s))
      .set(columns::truth, std::move(truth));
  context.info(
      "comparison: {} pairs of magnetometer and star-sensor rows, {} with both measured, {} "
      "of them more than 3 sigma apart",
      table->rows(), both_measured, beyond_three);
  return table;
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
    groups.push_back({key, row.unit, {}, no_value, {}});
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
    for (const auto& [row, instrument] : refs.values)
      group_of(row, file.string()).references.push_back({instrument, row.value});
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
    const double reference_value = g.reference_for(m ? instrument_of(m->source) : std::string());
    reference.push_back(reference_value);
    reference_minus_truth.push_back(difference(reference_value, true_value, g.unit));
  };
  // Truth alone compares with nothing: such rows (e.g. truth at a time no instrument and no
  // reference refers to) are left out.
  std::size_t truth_only = 0;
  for (const auto& g : groups) {
    if (g.measurements.empty() && g.references.empty()) {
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
  auto paired = compare_instruments(comparison.make(), groups, context);
  paired->metadata["reference"] = reference_name;
  comparison.put(std::move(paired));
}

}  // namespace larmor::report

LARMOR_STAGE(larmor::report::Summary,
             "report.summary",
             "Every quantity of the flight by source, beside truth and a reference file's values");
