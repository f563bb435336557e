// fieldmodels.cof: a NOAA .COF coefficient file (the World Magnetic Model's format) as a field
// model: header "EPOCH NAME DATE", rows "n m g h gdot hdot" (nT, nT/yr), ended by a line of 9s.
// g(t) = g + (t - epoch) gdot, valid for the five years after the epoch.

#include <fmt/format.h>

#include "coefficient_text.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "readers.hpp"
#include "spherical_harmonic_model.hpp"

namespace larmor::fieldmodels {
namespace {

class Cof final : public Stage {
 public:
  Param<Path> path{this,
                   {.name = "path",
                    .doc = "NOAA .COF file (default: the WMM2020 Debian's acm package ships)",
                    .default_value = Path{"/usr/share/games/acm/objects/WMM.COF"}}};
  Param<bool> strict{this,
                     {.name = "strict",
                      .doc = "use outside epoch .. epoch + 5 is an error instead of a warning",
                      .default_value = false}};
  Output<FieldModel> model{this, "model", "the model with linear secular variation"};

  void run(StageContext& context) override {
    context.record_input_file(path().value);
    auto result = read_cof(path().value, strict());
    const auto& info = result->info();
    context.info("{}: degree {}, {:.1f} to {:.1f}", info.name, info.degree, info.first_year,
                 info.last_year);
    model.put(std::move(result));
  }
};

constexpr std::size_t kColumns = 6;  // n m g h gdot hdot

}  // namespace

std::shared_ptr<FieldModel> read_cof(const std::filesystem::path& file, bool strict) {
  const auto lines = read_lines(file);
  std::optional<double> epoch;
  std::string name;
  struct Row {
    int n, m;
    double g, h, gdot, hdot;
  };
  std::vector<Row> rows;
  DegreeOrderRows seen(file);
  std::size_t end_line = lines.empty() ? 1 : lines.back().number;
  for (const auto& line : lines) {
    const auto words = split_words(line.text);
    if (words.empty()) continue;
    if (!epoch) {
      if (words.size() < 2) fail(file, line.number, "expected the header line 'EPOCH NAME [DATE]'");
      epoch = parse_number(words[0], file, line.number, "the epoch (decimal year)");
      name = std::string(words[1]);
      continue;
    }
    if (words[0].starts_with("9999")) {
      end_line = line.number;
      break;
    }
    if (words.size() != kColumns)
      fail(
          file, line.number,
          fmt::format("expected {} columns (n m g h gdot hdot), found {}", kColumns, words.size()));
    Row row{};
    row.n = parse_integer(words[0], file, line.number, "the degree n", 1, 999);
    row.m = parse_integer(words[1], file, line.number, "the order m", 0, 999);
    seen.add(row.n, row.m, line.number);
    const auto label = [&](const char* column) {
      return fmt::format("{} of n={} m={}", column, row.n, row.m);
    };
    row.g = parse_number(words[2], file, line.number, label("g"));
    row.h = parse_number(words[3], file, line.number, label("h"));
    row.gdot = parse_number(words[4], file, line.number, label("gdot"));
    row.hdot = parse_number(words[5], file, line.number, label("hdot"));
    rows.push_back(row);
  }
  if (!epoch) fail(file, end_line, "expected the header line 'EPOCH NAME [DATE]', found none");
  seen.check_complete(end_line);

  GaussCoefficients main_field(seen.degree()), secular_variation(seen.degree());
  for (const auto& row : rows) {
    main_field.set(row.n, row.m, row.g, row.h);
    secular_variation.set(row.n, row.m, row.gdot, row.hdot);
  }
  FieldModelInfo info;
  info.name = name;
  info.source = file.string();
  info.first_year = *epoch;
  info.last_year = *epoch + 5;
  info.degree = main_field.nonzero_degree();
  info.has_secular_variation = true;
  info.strict = strict;
  return std::make_shared<SphericalHarmonicModel>(
      std::move(info), igrf_reference_radius_m,
      std::vector<TimeSegment>{{*epoch, {main_field, secular_variation}}});
}

}  // namespace larmor::fieldmodels

LARMOR_STAGE(larmor::fieldmodels::Cof,
             "fieldmodels.cof",
             "NOAA .COF coefficient file (World Magnetic Model) as a field model");
