#pragma once
// Test and benchmark helper: an IAGA coefficient table (igrfNNcoeffs.txt) read by a small
// parser of its own (it trusts the file; the plugin's reader is what the tests check) and
// written as a GeographicLib magnetic model, NAME.wmm (metadata) + NAME.wmm.cof (binary:
// an 8-byte ID, then per epoch and once more for the secular variation: int32 N, int32 M and
// the cosine then sine coefficients in column-major order, little-endian doubles).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace larmor::model_files {

struct IagaCoefficients {
  int degree = 0;
  std::vector<double> epochs;
  double sv_end_year = 0;
  // [set][n][m]: one set per epoch, then the secular variation.
  std::vector<std::vector<std::vector<double>>> g, h;
};

inline IagaCoefficients read_iaga_coefficients(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  IagaCoefficients table;
  struct Row {
    char kind;
    int n, m;
    std::vector<double> values;
  };
  std::vector<Row> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string first;
    if (!(words >> first) || first[0] == '#' || first == "c/s") continue;
    if (first == "g/h") {
      std::string token;
      words >> token >> token;  // "n m"
      while (words >> token) {
        if (const auto dash = token.find('-'); dash != std::string::npos) {
          const int start = std::stoi(token.substr(0, dash));
          table.sv_end_year = start - start % 100 + std::stoi(token.substr(dash + 1));
        } else {
          table.epochs.push_back(std::stod(token));
        }
      }
      continue;
    }
    Row row{first[0], 0, 0, {}};
    words >> row.n >> row.m;
    double value = 0;
    while (words >> value) row.values.push_back(value);
    table.degree = std::max(table.degree, row.n);
    rows.push_back(std::move(row));
  }
  const std::size_t sets = table.epochs.size() + 1;
  const auto triangle = [&] {
    std::vector<std::vector<double>> t(table.degree + 1);
    for (int n = 0; n <= table.degree; ++n) t[n].assign(n + 1, 0.0);
    return t;
  };
  table.g.assign(sets, triangle());
  table.h.assign(sets, triangle());
  for (const auto& row : rows) {
    if (row.values.size() != sets) throw std::runtime_error("short row in " + file.string());
    for (std::size_t s = 0; s < sets; ++s)
      (row.kind == 'g' ? table.g : table.h)[s][row.n][row.m] = row.values[s];
  }
  return table;
}

/// Writes DIRECTORY/NAME.wmm and NAME.wmm.cof. The epochs must be evenly spaced (GeographicLib's
/// DeltaEpoch); each set is stored to its own highest non-zero degree.
inline void write_geographiclib_model(const IagaCoefficients& table,
                                      const std::filesystem::path& directory,
                                      const std::string& name,
                                      const std::string& id8) {
  if (id8.size() != 8) throw std::invalid_argument("GeographicLib model IDs have 8 characters");
  const double step = table.epochs.size() > 1 ? table.epochs[1] - table.epochs[0] : 1;
  for (std::size_t i = 1; i < table.epochs.size(); ++i)
    if (std::abs(table.epochs[i] - table.epochs[i - 1] - step) > 1e-9)
      throw std::invalid_argument("GeographicLib needs evenly spaced epochs");
  std::filesystem::create_directories(directory);
  {
    std::ofstream meta(directory / (name + ".wmm"));
    meta << "WMMF-1\n"
         << "Name " << name << "\n"
         << "Description converted from an IAGA table for the Larmor tests\n"
         << "Radius 6371200\n"
         << "NumModels " << table.epochs.size() << "\n"
         << "Epoch " << table.epochs.front() << "\n"
         << "DeltaEpoch " << step << "\n"
         << "MinTime " << table.epochs.front() << "\n"
         << "MaxTime " << table.sv_end_year << "\n"
         << "MinHeight -1000\n"
         << "MaxHeight 600000\n"
         << "Normalization Schmidt\n"
         << "ByteOrder little\n"
         << "ID " << id8 << "\n";
  }
  std::ofstream cof(directory / (name + ".wmm.cof"), std::ios::binary);
  cof.write(id8.data(), 8);
  for (std::size_t s = 0; s < table.g.size(); ++s) {
    int N = 0;
    for (int n = 1; n <= table.degree; ++n)
      for (int m = 0; m <= n; ++m)
        if (table.g[s][n][m] != 0 || table.h[s][n][m] != 0) N = n;
    const std::int32_t header[2] = {N, N};
    cof.write(reinterpret_cast<const char*>(header), sizeof header);
    for (int m = 0; m <= N; ++m)
      for (int n = m; n <= N; ++n) {
        const double g = n == 0 ? 0.0 : table.g[s][n][m];
        cof.write(reinterpret_cast<const char*>(&g), sizeof g);
      }
    for (int m = 1; m <= N; ++m)
      for (int n = m; n <= N; ++n)
        cof.write(reinterpret_cast<const char*>(&table.h[s][n][m]), sizeof(double));
  }
  if (!cof)
    throw std::runtime_error("cannot write the GeographicLib model in " + directory.string());
}

}  // namespace larmor::model_files
