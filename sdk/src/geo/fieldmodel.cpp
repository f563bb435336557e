#include "larmor/geo/fieldmodel.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <mutex>
#include <ostream>
#include <stdexcept>

#include "larmor/text_file.hpp"

namespace larmor {

FieldElements field_elements(const Eigen::Vector3d& ned_nT) {
  FieldElements e;
  e.X_nT = ned_nT.x();
  e.Y_nT = ned_nT.y();
  e.Z_nT = ned_nT.z();
  e.H_nT = std::hypot(e.X_nT, e.Y_nT);
  e.F_nT = std::hypot(e.H_nT, e.Z_nT);
  e.I_rad = std::atan2(e.Z_nT, e.H_nT);
  e.D_rad = std::atan2(e.Y_nT, e.X_nT);
  return e;
}

FieldElements field_element_rates(const Eigen::Vector3d& ned_nT,
                                  const Eigen::Vector3d& ned_rate_nT) {
  const auto e = field_elements(ned_nT);
  FieldElements rate;
  rate.X_nT = ned_rate_nT.x();
  rate.Y_nT = ned_rate_nT.y();
  rate.Z_nT = ned_rate_nT.z();
  if (e.H_nT > 0) {
    rate.H_nT = (e.X_nT * rate.X_nT + e.Y_nT * rate.Y_nT) / e.H_nT;
    rate.D_rad = (e.X_nT * rate.Y_nT - e.Y_nT * rate.X_nT) / (e.H_nT * e.H_nT);
  }
  if (e.F_nT > 0) {
    rate.F_nT = (e.X_nT * rate.X_nT + e.Y_nT * rate.Y_nT + e.Z_nT * rate.Z_nT) / e.F_nT;
    rate.I_rad = (e.H_nT * rate.Z_nT - e.Z_nT * rate.H_nT) / (e.F_nT * e.F_nT);
  }
  return rate;
}

FieldModel::FieldModel(FieldModelInfo info) : info_(std::move(info)) {}

void FieldModel::write(std::ostream& out) const {
  out << "model: " << info_.name << "\n"
      << "source: " << info_.source << "\n"
      << fmt::format("valid_years: [{:.4f}, {:.4f}]\n", info_.first_year, info_.last_year)
      << "degree: " << info_.degree << "\n"
      << "secular_variation: " << (info_.has_secular_variation ? "true" : "false") << "\n"
      << "strict: " << (info_.strict ? "true" : "false") << "\n";
  for (const auto& [key, value] : metadata) out << key << ": " << value << "\n";
}

std::string FieldModel::validity_problem(double first_year, double last_year) const {
  if (first_year >= info_.first_year && last_year <= info_.last_year) return {};
  const auto asked = first_year == last_year
                         ? fmt::format("{:.4f}", first_year)
                         : fmt::format("{:.4f} to {:.4f}", first_year, last_year);
  return fmt::format("field model '{}' ({}) is valid from {:.4f} to {:.4f}; asked for {}",
                     info_.name, info_.source, info_.first_year, info_.last_year, asked);
}

void FieldModel::check_years(double first_year, double last_year, StageContext& context) const {
  const auto problem = validity_problem(first_year, last_year);
  if (problem.empty()) return;
  if (info_.strict) throw DataError(problem + " (strict: true)");
  context.warn("{} (results are extrapolated; set strict: true to make this an error)", problem);
}

EarthFixedPoint::EarthFixedPoint(const geo::Geodetic& position)
    : geodetic(position),
      ecef_m(geo::geodetic_to_ecef(position)),
      ned_to_ecef(geo::ned_to_ecef(position)) {}

EarthFixedPoint EarthFixedPoint::from_ecef(const Eigen::Vector3d& position_ecef_m) {
  EarthFixedPoint point(geo::ecef_to_geodetic(position_ecef_m));
  point.ecef_m = position_ecef_m;  // exactly the position asked for, not its round trip
  return point;
}

namespace {

// The registered readers. Plugins register from static initialisers while the host loads
// them, and unregister when unloaded; a mutex keeps that safe whatever the order.
struct ReaderRegistry {
  std::mutex mutex;
  std::vector<FieldModelReader> readers;
};
ReaderRegistry& registry() {
  static ReaderRegistry instance;
  return instance;
}

std::string reader_names(const std::vector<FieldModelReader>& readers) {
  std::string names;
  for (const auto& reader : readers) names += (names.empty() ? "" : ", ") + reader.name;
  return names.empty() ? "none" : names;
}

}  // namespace

FieldModelReaderRegistration::FieldModelReaderRegistration(FieldModelReader reader)
    : name_(reader.name) {
  if (reader.name.empty() || !reader.sniff || !reader.read)
    throw std::logic_error(fmt::format(
        "field-model reader '{}': expected a name, a sniff and a read function", reader.name));
  auto& r = registry();
  const std::lock_guard lock(r.mutex);
  for (const auto& known : r.readers)
    if (known.name == reader.name)
      throw std::logic_error(
          fmt::format("field-model reader '{}' is registered twice", reader.name));
  r.readers.push_back(std::move(reader));
}

FieldModelReaderRegistration::~FieldModelReaderRegistration() {
  auto& r = registry();
  const std::lock_guard lock(r.mutex);
  std::erase_if(r.readers, [&](const FieldModelReader& reader) { return reader.name == name_; });
}

std::vector<FieldModelReader> field_model_readers() {
  auto& r = registry();
  const std::lock_guard lock(r.mutex);
  return r.readers;
}

FieldModelReader field_model_reader(std::string_view name) {
  const auto readers = field_model_readers();
  for (const auto& reader : readers)
    if (reader.name == name) return reader;
  throw std::out_of_range(fmt::format("no field-model reader '{}' is registered (known: {})", name,
                                      reader_names(readers)));
}

FieldModelReader field_model_reader_for(const std::filesystem::path& path) {
  FieldModelFileHead head{path, std::filesystem::is_directory(path), {}};
  // A head that is not text (a binary file, UTF-16) ends where it stops being text; when no
  // reader recognises what came before, that is the error.
  std::optional<TextFileError> not_text;
  if (!head.is_directory) {
    if (!std::ifstream(path))
      throw DataError(fmt::format("{}: cannot open the field-model file", path.string()));
    try {
      TextFileLines in(path, "a field-model file (UTF-8 text) or folder");
      std::string line;
      while (head.lines.size() < field_model_sniff_lines && in.next(line))
        head.lines.push_back(line);
    } catch (const TextFileError& error) {
      not_text = error;
    }
  }
  const auto readers = field_model_readers();
  std::vector<const FieldModelReader*> matches;
  for (const auto& reader : readers)
    if (reader.sniff(head)) matches.push_back(&reader);
  if (matches.size() == 1) return *matches.front();
  if (matches.empty() && not_text) throw *not_text;
  if (matches.empty()) {
    std::string expected;
    for (const auto& reader : readers)
      expected += fmt::format("{}{} ({})", expected.empty() ? "" : "; ", reader.doc, reader.name);
    throw DataError(fmt::format(
        "{}: not a field-model file this stage knows: no registered reader recognises this {}; "
        "expected {}",
        path.string(), head.is_directory ? "folder" : "file",
        expected.empty() ? "a registered reader (none is)" : expected));
  }
  std::string names;
  for (const auto* reader : matches) names += (names.empty() ? "" : " and ") + reader->name;
  throw DataError(fmt::format(
      "{}: recognised by more than one field-model reader ({}): use the format's own stage",
      path.string(), names));
}

void FieldPerturbation::write(std::ostream& out) const {
  out << "perturbation: " << description_ << "\n";
  for (const auto& [key, value] : metadata) out << key << ": " << value << "\n";
}

FlightField::FlightField(const FieldModel& model,
                         const geo::FlightClock& clock,
                         double t_begin_s,
                         double t_end_s,
                         StageContext& context)
    : model_(model), rotation_(clock, t_begin_s, t_end_s) {
  year_begin_ = clock.decimal_year_utc(t_begin_s);
  const double year_end = clock.decimal_year_utc(t_end_s);
  // A zero-length span still needs a rate: one Julian year of SI seconds.
  years_per_second_ = t_end_s > t_begin_s ? (year_end - year_begin_) / (t_end_s - t_begin_s)
                                          : 1.0 / (365.25 * 86400.0);
  model_.check_years(year_begin_, year_end, context);
}

double FlightField::decimal_year(double t_s) const {
  return year_begin_ + (t_s - rotation_.t_begin()) * years_per_second_;
}

FlightField::Sample FlightField::at(double t_s, const geo::Geodetic& position) const {
  Sample sample;
  // ecef_to_inertial validates t against the span.
  const Eigen::Matrix3d to_inertial = rotation_.ecef_to_inertial(t_s);
  sample.field = model_.field(decimal_year(t_s), position);
  sample.inertial_nT = to_inertial * sample.field.ecef_nT;
  return sample;
}

}  // namespace larmor
