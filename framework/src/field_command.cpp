#include "field_command.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "diagnostics.hpp"
#include "larmor/csv.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/units.hpp"

namespace larmor::host {

namespace {

const std::vector<std::string> input_columns{"year", "lat_deg", "lon_deg", "height_m"};

struct Point {
  std::size_t line = 0;
  double year = 0;
  geo::Geodetic position;
};

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Messages of the model stage go to standard error, as the evaluator's output is the data.
class CommandContext final : public StageContext {
 public:
  explicit CommandContext(std::ostream& errors) : errors_(errors) {}
  [[nodiscard]] std::string_view stage_id() const override { return "model"; }
  void log(LogLevel level, std::string message) override {
    if (level == LogLevel::debug) return;
    errors_ << (level == LogLevel::info ? "" : "warning: ") << message << '\n';
  }
  void progress(double) override {}
  void record_input_file(const std::filesystem::path&) override {}

 private:
  std::ostream& errors_;
};

std::string trim(const std::string& text) {
  const auto begin = text.find_first_not_of(" \t\r");
  if (begin == std::string::npos) return {};
  return text.substr(begin, text.find_last_not_of(" \t\r") - begin + 1);
}

// Fields separated by commas, or by white space when a line has no comma.
std::vector<std::string> split_fields(const std::string& line) {
  if (line.find(',') != std::string::npos) return split_csv_fields(line);
  std::vector<std::string> fields;
  std::stringstream stream(line);
  for (std::string field; stream >> field;) fields.push_back(field);
  return fields;
}

std::vector<Point> read_points(std::istream& in, const std::string& name) {
  std::vector<Point> points;
  std::string line;
  std::size_t number = 0;
  bool first_row = true;
  while (std::getline(in, line)) {
    ++number;
    const auto text = trim(line.substr(0, line.find('#')));
    if (text.empty()) continue;
    const auto fields = split_fields(text);
    if (first_row && !fields.empty() && !parse_csv_double(fields.front())) {
      first_row = false;
      if (fields != input_columns)
        throw UsageError(fmt::format("{}:{}: header must be {}; got '{}'", name, number,
                                     fmt::join(input_columns, ","), text));
      continue;
    }
    first_row = false;
    if (fields.size() != input_columns.size())
      throw UsageError(fmt::format("{}:{}: expected {} values ({}), got {}", name, number,
                                   input_columns.size(), fmt::join(input_columns, ","),
                                   fields.size()));
    double values[4];
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const auto value = parse_csv_double(fields[i]);
      if (!value)
        throw UsageError(fmt::format("{}:{}: field {} ({}): expected a number, got '{}'", name,
                                     number, i + 1, input_columns[i], fields[i]));
      values[i] = *value;
    }
    if (std::abs(values[1]) > 90)
      throw UsageError(
          fmt::format("{}:{}: lat_deg must be within [-90, 90], got {}", name, number, values[1]));
    points.push_back(
        {number, values[0], {values[1] * units::degree, values[2] * units::degree, values[3]}});
  }
  return points;
}

std::unique_ptr<Stage> configured_stage(const LoadedStage& loaded,
                                        const std::vector<std::string>& settings) {
  auto stage = loaded.info.create();
  for (const auto& setting : settings) {
    const auto equals = setting.find('=');
    if (equals == std::string::npos || equals == 0)
      throw UsageError(fmt::format("--set '{}': expected PARAM=VALUE", setting));
    const auto name = setting.substr(0, equals);
    auto* param = stage->find_param(name);
    if (param == nullptr) {
      std::vector<std::string> names;
      for (const auto* p : stage->params()) names.push_back(p->spec().name);
      throw UsageError(fmt::format("--set {}: {} has no parameter '{}'{}", setting,
                                   loaded.info.type, name, closest_hint(name, names)));
    }
    if (auto problem = param->assign(setting.substr(equals + 1)); !problem.empty())
      throw UsageError(fmt::format("--set {}: {}", setting, problem));
  }
  for (const auto* param : stage->params())
    if (param->spec().required() && !param->has_value())
      throw UsageError(fmt::format("{} needs parameter '{}' ({}): add --set {}=VALUE",
                                   loaded.info.type, param->spec().name, param->spec().doc,
                                   param->spec().name));
  for (const auto* input : stage->inputs())
    if (!input->spec().optional)
      throw UsageError(fmt::format(
          "{} reads input '{}' ({}); `larmor field` evaluates stages without inputs: run it "
          "in a pipeline instead",
          loaded.info.type, input->spec().name, input->spec().kind_chain.front()));
  return stage;
}

std::shared_ptr<const FieldModel> model_of(Stage& stage, const std::string& type) {
  std::shared_ptr<const FieldModel> model;
  for (auto* output : stage.outputs()) {
    auto product = output->take();
    if (auto typed = std::dynamic_pointer_cast<const FieldModel>(product)) model = typed;
  }
  if (!model) throw UsageError(fmt::format("{} does not produce a FieldModel", type));
  return model;
}

void check_validity(const FieldModel& model,
                    const std::vector<Point>& points,
                    const std::string& name,
                    std::ostream& errors) {
  if (points.empty()) return;
  const auto [lowest, highest] = std::minmax_element(
      points.begin(), points.end(), [](const auto& a, const auto& b) { return a.year < b.year; });
  const auto problem = model.validity_problem(lowest->year, highest->year);
  if (problem.empty()) return;
  if (model.info().strict) {
    const auto first_outside = std::find_if(points.begin(), points.end(), [&](const auto& p) {
      return !model.validity_problem(p.year, p.year).empty();
    });
    throw UsageError(fmt::format("{}:{}: {} (strict=true)", name, first_outside->line,
                                 model.validity_problem(first_outside->year, first_outside->year)));
  }
  errors << "warning: " << problem << " (extrapolated; --set strict=true makes this an error)\n";
}

}  // namespace

int run_field_command(const FieldCommandOptions& options,
                      const StageRegistry& registry,
                      std::ostream& out,
                      std::ostream& errors) {
  try {
    const auto* loaded = registry.find(options.model_type);
    if (loaded == nullptr)
      throw UsageError(fmt::format("unknown stage type '{}'{}", options.model_type,
                                   closest_hint(options.model_type, registry.type_names())));
    auto stage = configured_stage(*loaded, options.settings);

    std::vector<Point> points;
    const std::string input_name = options.input == "-" ? "<stdin>" : options.input;
    if (options.input == "-") {
      points = read_points(std::cin, input_name);
    } else {
      std::ifstream file(options.input);
      if (!file) throw UsageError(fmt::format("{}: cannot open the input file", options.input));
      points = read_points(file, input_name);
    }

    CommandContext context(errors);
    try {
      stage->run(context);
    } catch (const DataError& e) {
      throw UsageError(fmt::format("{}: {}", options.model_type, e.what()));
    }
    const auto model = model_of(*stage, options.model_type);
    check_validity(*model, points, input_name, errors);

    // Formatted in full before anything is printed, so a failure leaves no partial output.
    std::string text = "X_nT,Y_nT,Z_nT,H_nT,F_nT,I_deg,D_deg";
    if (options.rates)
      text +=
          ",dX_nT_per_yr,dY_nT_per_yr,dZ_nT_per_yr,dH_nT_per_yr,dF_nT_per_yr,dI_deg_per_yr,"
          "dD_deg_per_yr";
    text += '\n';
    for (const auto& point : points) {
      const auto value = model->field_with_rate(point.year, point.position);
      const auto e = field_elements(value.field.ned_nT);
      text += fmt::format("{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.6f},{:.6f}", e.X_nT, e.Y_nT,
                          e.Z_nT, e.H_nT, e.F_nT, e.I_rad / units::degree, e.D_rad / units::degree);
      if (options.rates) {
        const auto r = field_element_rates(value.field.ned_nT, value.rate.ned_nT);
        text +=
            fmt::format(",{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.6f},{:.6f}", r.X_nT, r.Y_nT, r.Z_nT,
                        r.H_nT, r.F_nT, r.I_rad / units::degree, r.D_rad / units::degree);
      }
      text += '\n';
    }
    out << text;
    return 0;
  } catch (const UsageError& e) {
    errors << "error: " << e.what() << '\n';
    return 2;
  }
}

}  // namespace larmor::host
