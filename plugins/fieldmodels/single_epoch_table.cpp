// fieldmodels.single_epoch_table: a model given at one epoch with time derivatives (IGRF 1965,
// IGRF 1975, IGS/75, AWC/75, ...), formats.md "Single-epoch coefficient tables":
// g(t) = g + (t - epoch) gdot + (t - epoch)^2 gddot / 2, each term to its own degree.

#include <fmt/format.h>

#include <map>
#include <regex>

#include "coefficient_text.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "readers.hpp"
#include "spherical_harmonic_model.hpp"

namespace larmor::fieldmodels {
namespace {

// Column sets the format allows, by number of time derivatives.
const std::vector<std::vector<std::string_view>> kColumnSets = {
    {"n", "m", "g", "h"},
    {"n", "m", "g", "h", "gdot", "hdot"},
    {"n", "m", "g", "h", "gdot", "hdot", "gddot", "hddot"}};

std::shared_ptr<FieldModel> read_single_epoch_table(const std::filesystem::path& file,
                                                    const FieldModelReadOptions& options) {
  const auto lines = read_lines(file);
  // Only the leading run of "# key: value" lines is the header; later '#' lines are comments
  // (which often contain colons of their own).
  static const std::regex key_line(R"(#\s*([a-z_]+)\s*:\s*(.*?)\s*)");
  struct Key {
    std::string value;
    std::size_t line;
  };
  std::map<std::string, Key> keys;
  bool in_header = true;
  std::size_t first_row_line = 0;
  std::vector<std::pair<std::size_t, std::vector<std::string_view>>> rows;
  for (const auto& line : lines) {
    const auto words = split_words(line.text);
    if (words.empty()) continue;
    if (words[0].starts_with('#')) {
      std::smatch match;
      if (in_header && std::regex_match(line.text, match, key_line))
        keys.emplace(match[1].str(), Key{match[2].str(), line.number});
      else
        in_header = false;
      continue;
    }
    in_header = false;
    if (first_row_line == 0) first_row_line = line.number;
    rows.emplace_back(line.number, words);
  }
  const std::size_t end_line = lines.empty() ? 1 : lines.back().number;
  const std::size_t key_error_line = first_row_line != 0 ? first_row_line : end_line;
  auto require = [&](const char* key) -> const Key& {
    const auto it = keys.find(key);
    if (it == keys.end())
      fail(file, key_error_line,
           fmt::format("expected a header line '# {}: ...' before the first coefficient row", key));
    return it->second;
  };
  const auto& model_key = require("model");
  const auto& epoch_key = require("epoch");
  const auto& radius_key = require("reference_radius_km");
  const auto& columns_key = require("columns");
  const auto& units_key = require("units");
  (void)model_key;
  const double epoch = parse_number(epoch_key.value, file, epoch_key.line, "the epoch");
  const double radius_km =
      parse_number(radius_key.value, file, radius_key.line, "the reference radius (km)");
  if (!(radius_km > 0))
    fail(file, radius_key.line,
         fmt::format("expected a positive reference radius in km, found {}", radius_km));
  if (!units_key.value.starts_with("nT"))
    fail(file, units_key.line,
         fmt::format("expected units 'nT, nT/yr[, nT/yr^2]', found '{}'", units_key.value));
  // "(optionally ...)" and similar remarks may follow the column names.
  auto column_names = split_words(std::string_view(columns_key.value));
  for (std::size_t i = 0; i < column_names.size(); ++i)
    if (column_names[i].starts_with('(')) {
      column_names.resize(i);
      break;
    }
  std::size_t derivatives = kColumnSets.size();
  for (std::size_t d = 0; d < kColumnSets.size(); ++d)
    if (column_names == kColumnSets[d]) derivatives = d;
  if (derivatives == kColumnSets.size())
    fail(file, columns_key.line,
         fmt::format("expected columns 'n m g h', 'n m g h gdot hdot' or "
                     "'n m g h gdot hdot gddot hddot', found '{}'",
                     columns_key.value));
  const std::size_t column_count = kColumnSets[derivatives].size();

  struct Row {
    int n, m;
    std::vector<double> values;  // g h [gdot hdot [gddot hddot]]
  };
  std::vector<Row> parsed;
  DegreeOrderRows seen(file);
  for (const auto& [number, words] : rows) {
    if (words.size() != column_count)
      fail(file, number,
           fmt::format("expected {} columns ({}), found {}", column_count, columns_key.value,
                       words.size()));
    Row row{parse_integer(words[0], file, number, "the degree n", 1, 999),
            parse_integer(words[1], file, number, "the order m", 0, 999),
            {}};
    seen.add(row.n, row.m, number);
    for (std::size_t c = 2; c < column_count; ++c)
      row.values.push_back(
          parse_number(words[c], file, number,
                       fmt::format("{} of n={} m={}", kColumnSets[derivatives][c], row.n, row.m)));
    if (row.m == 0)
      for (std::size_t c = 1; c < row.values.size(); c += 2)
        if (row.values[c] != 0)
          fail(file, number,
               fmt::format("expected {} = 0 for m = 0, found {}", kColumnSets[derivatives][c + 2],
                           row.values[c]));
    parsed.push_back(std::move(row));
  }
  seen.check_complete(end_line);

  // Term k: g, h in value columns 2k, 2k+1. Rows beyond a term's own degree carry zeros,
  // so each term's degree is its highest non-zero row.
  TimeSegment segment{epoch, {}};
  for (std::size_t k = 0; k <= derivatives; ++k) {
    GaussCoefficients term(seen.degree());
    for (const auto& row : parsed) term.set(row.n, row.m, row.values[2 * k], row.values[2 * k + 1]);
    segment.terms.push_back(term.resized(std::max(1, term.nonzero_degree())));
  }

  FieldModelInfo info;
  info.name = model_key.value;
  info.source = file.string();
  info.first_year = options.valid_from_year.value_or(epoch);
  info.last_year = options.valid_to_year.value_or(epoch + 5);
  if (!(info.last_year > info.first_year))
    throw DataError(fmt::format("{}: valid_to_year {} must come after valid_from_year {}",
                                file.string(), info.last_year, info.first_year));
  info.degree = segment.terms[0].nonzero_degree();
  info.has_secular_variation = derivatives > 0;
  info.strict = options.strict;
  return std::make_shared<SphericalHarmonicModel>(std::move(info), radius_km * 1e3,
                                                  std::vector<TimeSegment>{std::move(segment)});
}

// Its leading comment lines hold the "# epoch: ..." key.
bool is_single_epoch_table(const FieldModelFileHead& head) {
  static const std::regex epoch_key(R"(#\s*epoch\s*:.*)");
  for (const auto line : leading_comments(head))
    if (std::regex_match(line.begin(), line.end(), epoch_key)) return true;
  return false;
}

const ModelFormat kSingleEpochTable{
    .reader = {.name = "single_epoch_table",
               .doc = "a single-epoch table ('# epoch: ...' header, formats.md)",
               .sniff = is_single_epoch_table,
               .read = read_single_epoch_table,
               .input_files = {}},
    .path_doc =
        "table with '# model:', '# epoch:', '# reference_radius_km:', "
        "'# columns: n m g h gdot hdot [gddot hddot]' and '# units:' lines",
    .default_path = std::nullopt,
    .validity_parameters = true};

}  // namespace
}  // namespace larmor::fieldmodels

LARMOR_FIELD_MODEL_FORMAT(larmor::fieldmodels::kSingleEpochTable,
                          "fieldmodels.single_epoch_table",
                          "Single-epoch coefficient table with first and second time derivatives")
