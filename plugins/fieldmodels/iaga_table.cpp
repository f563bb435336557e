// fieldmodels.iaga_table: a multi-epoch IAGA coefficient table (igrfNNcoeffs.txt) as a field
// model. Between epochs the coefficients are interpolated linearly and after the last epoch
// its secular-variation column is used, as the official igrfNNsyn programs do; an epoch's
// degree is its highest non-zero row, and an interval is evaluated to the higher degree of its
// two ends (so 1995-2000 interpolates towards the zero-padded degree 11-13 terms of 1995).

#include <fmt/format.h>

#include <optional>
#include <regex>

#include "coefficient_text.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/sdk.hpp"
#include "readers.hpp"
#include "spherical_harmonic_model.hpp"

namespace larmor::fieldmodels {
namespace {

// "2025-30" -> 2030: the SV column's header names the interval it covers.
std::optional<double> secular_variation_end(std::string_view header) {
  static const std::regex interval(R"((\d{4})-(\d{2,4}))");
  std::cmatch match;
  if (!std::regex_match(header.begin(), header.end(), match, interval)) return std::nullopt;
  const int start = std::stoi(match[1].str());
  int end = std::stoi(match[2].str());
  if (match[2].length() == 2) {
    end += start - start % 100;
    if (end <= start) end += 100;
  }
  return end;
}

// "IGRF-14" from igrf14coeffs.txt; else the file's stem.
std::string model_name(const std::filesystem::path& file) {
  static const std::regex generation(R"(igrf(\d+)coeffs.*)", std::regex::icase);
  const auto name = file.filename().string();
  std::smatch match;
  if (std::regex_match(name, match, generation)) return "IGRF-" + match[1].str();
  return file.stem().string();
}

std::shared_ptr<FieldModel> read_iaga_table(const std::filesystem::path& file, bool strict) {
  const auto lines = read_lines(file);
  // The first comment line says e.g. "degree n=1,13": rows beyond it are an error.
  static const std::regex degree_comment(R"(degree\s+n\s*=\s*1\s*,\s*(\d+))");
  std::optional<int> header_degree;
  std::size_t header_degree_line = 0;

  std::vector<double> epochs;
  std::vector<std::string> epoch_labels;
  std::optional<double> sv_end_year;
  std::size_t epoch_header_line = 0;
  std::size_t columns = 0;

  struct Row {
    char kind;
    int n, m;
    std::vector<double> values;  // per epoch, then the SV
  };
  std::vector<Row> rows;
  DegreeOrderRows g_rows(file, 0), h_rows(file, 1);
  std::size_t last_line = lines.empty() ? 1 : lines.back().number;

  for (const auto& line : lines) {
    const auto words = split_words(line.text);
    if (words.empty()) continue;
    if (words[0].starts_with('#')) {
      std::smatch match;
      if (!header_degree && std::regex_search(line.text, match, degree_comment)) {
        const std::string degree_text = match[1].str();
        header_degree = parse_integer(degree_text, file, line.number,
                                      "the degree N of the comment 'degree n=1,N'", 1, 999);
        header_degree_line = line.number;
      }
      continue;
    }
    if (words[0] == "c/s") continue;
    if (words[0] == "g/h") {
      if (words.size() < 4 || words[1] != "n" || words[2] != "m")
        fail(file, line.number, "expected 'g/h n m' and at least one epoch in the header line");
      for (std::size_t i = 3; i < words.size(); ++i) {
        if (i + 1 == words.size()) {
          if (auto end = secular_variation_end(words[i])) {
            sv_end_year = *end;
            break;
          }
        }
        const double epoch =
            parse_number(words[i], file, line.number, fmt::format("the epoch of column {}", i + 1));
        if (!epochs.empty() && !(epoch > epochs.back()))
          fail(file, line.number,
               fmt::format("expected epochs in increasing order, found {} after {}", words[i],
                           epoch_labels.back()));
        epochs.push_back(epoch);
        epoch_labels.emplace_back(words[i]);
      }
      if (epochs.empty())
        fail(file, line.number, "expected at least one epoch in the header line before the SV");
      if (sv_end_year && !(*sv_end_year > epochs.back()))
        fail(file, line.number,
             fmt::format("expected the SV interval to end after the last epoch {}, found {}",
                         epoch_labels.back(), words.back()));
      epoch_header_line = line.number;
      columns = 3 + epochs.size() + (sv_end_year ? 1 : 0);
      continue;
    }
    if (epoch_header_line == 0)
      fail(file, line.number,
           "expected the header line 'g/h n m EPOCH... SV' before the first coefficient row");
    if (words.size() != columns)
      fail(file, line.number,
           fmt::format("expected {} columns (g/h, n, m, {} epochs{}), found {}", columns,
                       epochs.size(), sv_end_year ? " and the SV" : "", words.size()));
    if (words[0] != "g" && words[0] != "h")
      fail(file, line.number, fmt::format("expected 'g' or 'h' in column 1, found '{}'", words[0]));
    const char kind = words[0][0];
    const int n = parse_integer(words[1], file, line.number, "the degree n", 1, 999);
    const int m = parse_integer(words[2], file, line.number, "the order m", 0, 999);
    if (header_degree && n > *header_degree)
      fail(file, line.number,
           fmt::format("expected degree n <= {} (line {} says n=1,{}), found n={}", *header_degree,
                       header_degree_line, *header_degree, n));
    (kind == 'g' ? g_rows : h_rows).add(n, m, line.number, kind == 'g' ? "g " : "h ");
    Row row{kind, n, m, {}};
    for (std::size_t i = 3; i < words.size(); ++i) {
      const auto column = i - 3;
      const auto what = column < epochs.size()
                            ? fmt::format("{} {} {} at {}", kind, n, m, epoch_labels[column])
                            : fmt::format("{} {} {} secular variation", kind, n, m);
      row.values.push_back(parse_number(words[i], file, line.number, what));
    }
    rows.push_back(std::move(row));
  }
  if (epoch_header_line == 0)
    fail(file, last_line, "expected the header line 'g/h n m EPOCH... SV', found none");
  g_rows.check_complete(last_line, "g ");
  h_rows.check_complete(last_line, "h ", g_rows.degree());
  if (h_rows.degree() > g_rows.degree()) g_rows.check_complete(last_line, "g ", h_rows.degree());

  const int degree = g_rows.degree();
  std::vector<GaussCoefficients> fields(epochs.size(), GaussCoefficients(degree));
  std::optional<GaussCoefficients> secular_variation;
  if (sv_end_year) secular_variation = GaussCoefficients(degree);
  for (const auto& row : rows)
    for (std::size_t column = 0; column < row.values.size(); ++column) {
      auto& target = column < epochs.size() ? fields[column] : *secular_variation;
      const double g = row.kind == 'g' ? row.values[column] : target.g(row.n, row.m);
      const double h = row.kind == 'h' ? row.values[column] : target.h(row.n, row.m);
      target.set(row.n, row.m, g, h);
    }

  FieldModelInfo info;
  info.name = model_name(file);
  info.source = file.string();
  info.first_year = epochs.front();
  // Without an SV column the table says nothing beyond its last epoch.
  info.last_year = sv_end_year ? *sv_end_year : epochs.back();
  for (const auto& field : fields) info.degree = std::max(info.degree, field.nonzero_degree());
  info.has_secular_variation = sv_end_year || epochs.size() > 1;
  info.strict = strict;
  return std::make_shared<SphericalHarmonicModel>(
      std::move(info), igrf_reference_radius_m,
      piecewise_linear_segments(epochs, fields, secular_variation));
}

// Its header rows ("c/s deg ord ..." or "g/h n m ...") come before any other data row.
bool is_iaga_table(const FieldModelFileHead& head) {
  static const std::regex header(R"(\s*(c/s|g/h)\s.*)");
  return first_data_line_matches(head, header);
}

const ModelFormat kIagaTable{
    .reader = {.name = "iaga_table",
               .doc = "an IAGA table ('c/s ...' and 'g/h ...' header rows, igrfNNcoeffs.txt)",
               .sniff = is_iaga_table,
               .read =
                   [](const std::filesystem::path& file, const FieldModelReadOptions& options) {
                     return read_iaga_table(file, options.strict);
                   },
               .input_files = {}},
    .path_doc =
        "IAGA table: comment lines, 'c/s deg ord ...' and 'g/h n m EPOCH... YYYY-YY' "
        "header lines, then rows 'g|h n m value... sv' (nT, nT/yr)",
    .default_path = std::nullopt,
    .validity_parameters = false};

}  // namespace
}  // namespace larmor::fieldmodels

LARMOR_FIELD_MODEL_FORMAT(
    larmor::fieldmodels::kIagaTable,
    "fieldmodels.iaga_table",
    "IAGA multi-epoch coefficient table (e.g. igrf14coeffs.txt) as a field model")
