// fieldmodels.cof: a NOAA .COF coefficient file (the World Magnetic Model's format) as a field
// model: header "EPOCH NAME DATE", rows "n m g h gdot hdot" (nT, nT/yr), ended by a line of 9s.
// g(t) = g + (t - epoch) gdot, valid for the five years after the epoch.

#include <fmt/format.h>

#include <regex>

#include "coefficient_text.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "readers.hpp"
#include "spherical_harmonic_model.hpp"

namespace larmor::fieldmodels {
namespace {

constexpr std::size_t kColumns = 6;  // n m g h gdot hdot

std::shared_ptr<FieldModel> read_cof(const std::filesystem::path& file,
                                     const FieldModelReadOptions& options) {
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
  info.strict = options.strict;
  return std::make_shared<SphericalHarmonicModel>(
      std::move(info), igrf_reference_radius_m,
      std::vector<TimeSegment>{{*epoch, {main_field, secular_variation}}});
}

// Its first row is "EPOCH NAME DATE".
bool is_cof(const FieldModelFileHead& head) {
  static const std::regex header(R"(\s*\d{4}(\.\d*)?\s+\S+\s+\S+\s*)");
  return first_data_line_matches(head, header);
}

const ModelFormat kCof{
    .reader = {.name = "cof",
               .doc = "a NOAA .COF file (first row 'EPOCH NAME DATE')",
               .sniff = is_cof,
               .read = read_cof,
               .input_files = {}},
    .path_doc = "NOAA .COF file (default: the WMM2020 Debian's acm package ships)",
    .default_path = Path{"/usr/share/games/acm/objects/WMM.COF"},
    .validity_parameters = false};

}  // namespace
}  // namespace larmor::fieldmodels

LARMOR_FIELD_MODEL_FORMAT(larmor::fieldmodels::kCof,
                          "fieldmodels.cof",
                          "NOAA .COF coefficient file (World Magnetic Model) as a field model")
