// `larmor field`: evaluates any field-model stage at points read from a CSV file or standard
// input, like GeographicLib's MagneticField. Rows are `year,lat_deg,lon_deg,height_m` (decimal
// year UTC; WGS84 geodetic latitude and east longitude in degrees; height above the ellipsoid
// in metres); output rows are `X_nT,Y_nT,Z_nT,H_nT,F_nT,I_deg,D_deg`, plus their rates per
// year with `--rates`. Exit code 2 for bad options or input (the message names file:line);
// nothing is written to standard output unless every row was read and evaluated.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <istream>
#include <memory>
#include <ostream>
#include <sstream>

#include "larmor/command.hpp"
#include "larmor/csv.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/plugin.hpp"
#include "larmor/units.hpp"

namespace larmor::fieldmodels {

namespace {

const std::vector<std::string> input_columns{"year", "lat_deg", "lon_deg", "height_m"};

struct Point {
  std::size_t line = 0;
  double year = 0;
  geo::Geodetic position;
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
        throw CommandError(fmt::format("{}:{}: header must be {}; got '{}'", name, number,
                                       fmt::join(input_columns, ","), text));
      continue;
    }
    first_row = false;
    if (fields.size() != input_columns.size())
      throw CommandError(fmt::format("{}:{}: expected {} values ({}), got {}", name, number,
                                     input_columns.size(), fmt::join(input_columns, ","),
                                     fields.size()));
    double values[4];
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const auto value = parse_csv_double(fields[i]);
      if (!value)
        throw CommandError(fmt::format("{}:{}: field {} ({}): expected a number, got '{}'", name,
                                       number, i + 1, input_columns[i], fields[i]));
      values[i] = *value;
    }
    if (std::abs(values[1]) > 90)
      throw CommandError(
          fmt::format("{}:{}: lat_deg must be within [-90, 90], got {}", name, number, values[1]));
    points.push_back(
        {number, values[0], {values[1] * units::degree, values[2] * units::degree, values[3]}});
  }
  return points;
}

std::shared_ptr<const FieldModel> model_of(Stage& stage, const std::string& type) {
  std::shared_ptr<const FieldModel> model;
  for (auto* output : stage.outputs()) {
    auto product = output->take();
    if (auto typed = std::dynamic_pointer_cast<const FieldModel>(product)) model = typed;
  }
  if (!model) throw CommandError(fmt::format("{} does not produce a FieldModel", type));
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
    throw CommandError(
        fmt::format("{}:{}: {} (strict=true)", name, first_outside->line,
                    model.validity_problem(first_outside->year, first_outside->year)));
  }
  errors << "warning: " << problem << " (extrapolated; --set strict=true makes this an error)\n";
}

std::string formatted(const std::vector<Point>& points, const FieldModel& model, bool rates) {
  std::string text = "X_nT,Y_nT,Z_nT,H_nT,F_nT,I_deg,D_deg";
  if (rates)
    text +=
        ",dX_nT_per_yr,dY_nT_per_yr,dZ_nT_per_yr,dH_nT_per_yr,dF_nT_per_yr,dI_deg_per_yr,"
        "dD_deg_per_yr";
  text += '\n';
  for (const auto& point : points) {
    const auto value = model.field_with_rate(point.year, point.position);
    const auto e = field_elements(value.field.ned_nT);
    text += fmt::format("{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.6f},{:.6f}", e.X_nT, e.Y_nT, e.Z_nT,
                        e.H_nT, e.F_nT, e.I_rad / units::degree, e.D_rad / units::degree);
    if (rates) {
      const auto r = field_element_rates(value.field.ned_nT, value.rate.ned_nT);
      text += fmt::format(",{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.6f},{:.6f}", r.X_nT, r.Y_nT,
                          r.Z_nT, r.H_nT, r.F_nT, r.I_rad / units::degree, r.D_rad / units::degree);
    }
    text += '\n';
  }
  return text;
}

}  // namespace

class FieldCommand final : public Command {
 public:
  [[nodiscard]] std::vector<CommandOption> options() const override {
    return {
        {.name = "input",
         .doc = "CSV file of points, or - for standard input",
         .default_value = "-"},
        {.name = "--model",
         .doc = "field-model stage type (see `larmor plugins`)",
         .default_value = "fieldmodels.igrf"},
        {.name = "--set",
         .doc = "set a parameter of the model stage, PARAM=VALUE (repeatable)",
         .kind = OptionKind::list},
        {.name = "--rates",
         .doc = "add the secular variation: nT/yr and deg/yr of each element",
         .kind = OptionKind::flag},
    };
  }

  int run(const CommandArguments& arguments, CommandHost& host) override {
    const auto& type = arguments.value("--model");
    auto stage = host.configured_stage(type, arguments.list("--set"));
    for (const auto* input : stage->inputs())
      if (!input->spec().optional)
        throw CommandError(fmt::format(
            "{} reads input '{}' ({}); `larmor field` evaluates stages without inputs: run it "
            "in a pipeline instead",
            type, input->spec().name, input->spec().kind_chain.front()));

    const auto& input = arguments.value("input");
    const std::string input_name = input == "-" ? "<stdin>" : input;
    std::vector<Point> points;
    if (input == "-") {
      points = read_points(host.in(), input_name);
    } else {
      std::ifstream file(input);
      if (!file) throw CommandError(fmt::format("{}: cannot open the input file", input));
      points = read_points(file, input_name);
    }

    try {
      host.run_stage(*stage);
    } catch (const DataError& e) {
      throw CommandError(fmt::format("{}: {}", type, e.what()));
    }
    const auto model = model_of(*stage, type);
    check_validity(*model, points, input_name, host.err());
    // Formatted in full before anything is printed, so a failure leaves no partial output.
    host.out() << formatted(points, *model, arguments.flag("--rates"));
    return 0;
  }
};

LARMOR_COMMAND(FieldCommand,
               "field",
               "evaluate a field model at points: reads year,lat_deg,lon_deg,height_m rows "
               "(decimal\nyear UTC; WGS84 geodetic degrees; metres above the ellipsoid), writes\n"
               "X_nT,Y_nT,Z_nT,H_nT,F_nT,I_deg,D_deg (north, east, down; dip; declination)")

}  // namespace larmor::fieldmodels
