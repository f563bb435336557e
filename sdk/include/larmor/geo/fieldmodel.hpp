#pragma once
// Geomagnetic field models as products, so a pipeline swaps its model by changing one stage's
// `use:` and several models can sit side by side (architecture.md, lesson 9).
//
// Frames and units (physics.md sec. 2):
// - position: WGS84 geodetic (geo::Geodetic: radians, metres above the ellipsoid);
// - time: decimal year in UTC (geo::FlightClock::decimal_year_utc), the IGRF convention;
// - field: nT; `ned_nT` is X north, Y east, Z down in the local geodetic basis; `ecef_nT` is the
//   same vector in WGS84 ECEF components; FlightField adds the inertial frame I (J2000).
// - secular variation: nT per year, in the same bases.
//
// Models are immutable and their evaluation is const and safe to call from several threads.

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "larmor/context.hpp"
#include "larmor/geo/earth_rotation.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/product.hpp"

namespace larmor {

/// One field vector in the two Earth-fixed bases, nT (or nT/yr for a rate).
struct FieldVector {
  Eigen::Vector3d ned_nT = Eigen::Vector3d::Zero();   ///< X north, Y east, Z down
  Eigen::Vector3d ecef_nT = Eigen::Vector3d::Zero();  ///< the same vector, ECEF components
};

/// A field and its time derivative.
struct FieldWithRate {
  FieldVector field;  ///< nT
  FieldVector rate;   ///< nT per year; zero for a model without secular variation
};

/// The seven field elements of the IGRF convention. Angles in radians: I (inclination, dip)
/// positive down, D (declination) positive east of geodetic north, in (-pi, pi].
struct FieldElements {
  double X_nT = 0, Y_nT = 0, Z_nT = 0;  ///< north, east, down
  double H_nT = 0;                      ///< horizontal intensity
  double F_nT = 0;                      ///< total intensity
  double I_rad = 0, D_rad = 0;
};
FieldElements field_elements(const Eigen::Vector3d& ned_nT);

/// Time derivatives of the elements, given the NED field and its derivative in any time unit;
/// results are per that unit (nT/unit, rad/unit). At H = 0 (a magnetic pole) D's rate is
/// undefined and returned as 0.
FieldElements field_element_rates(const Eigen::Vector3d& ned_nT,
                                  const Eigen::Vector3d& ned_rate_nT);

/// What a model is, for messages, provenance and `larmor field`.
struct FieldModelInfo {
  std::string name;       ///< e.g. "IGRF-14", "WMM-2015", "IGRF 1975 (IGRF-2)"
  std::string source;     ///< the file, folder or package it came from
  double first_year = 0;  ///< validity, decimal years UTC (inclusive)
  double last_year = 0;
  int degree = 0;  ///< highest spherical-harmonic degree of the main field (0: not harmonic)
  bool has_secular_variation = false;
  bool strict = false;  ///< use outside [first_year, last_year] is an error, not a warning
};

class FieldPerturbation;

class FieldModel : public Product {
 public:
  using Base = Product;
  static constexpr std::string_view kind = "FieldModel";

  explicit FieldModel(FieldModelInfo info);

  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  /// Writes the model's description (name, source, validity, degree) as YAML.
  void write(std::ostream& out) const override;
  [[nodiscard]] std::string_view file_extension() const override { return "yaml"; }

  [[nodiscard]] const FieldModelInfo& info() const { return info_; }

  /// Main field at `year` (decimal year, UTC) and `position`. No validity check here, as
  /// this is the hot path: callers check their span once with check_years (FlightField does).
  [[nodiscard]] virtual FieldVector field(double year, const geo::Geodetic& position) const = 0;
  /// The field and its secular variation at `year` and `position`.
  [[nodiscard]] virtual FieldWithRate field_with_rate(double year,
                                                      const geo::Geodetic& position) const = 0;

  /// "" when [first_year, last_year] lies inside the validity, else a message that names the
  /// model, its range and the years asked for.
  [[nodiscard]] std::string validity_problem(double first_year, double last_year) const;
  /// Warns through `context` when the span leaves the validity; throws DataError instead
  /// when the model is strict.
  void check_years(double first_year, double last_year, StageContext& context) const;

  /// The perturbations this model adds to a main field (a composite's), so that a simulation
  /// can record them as truth; none by default.
  [[nodiscard]] virtual std::vector<std::shared_ptr<const FieldPerturbation>> perturbations()
      const {
    return {};
  }

 private:
  FieldModelInfo info_;
};

/// What a field-model reader's sniff sees of a file: its path, whether it is a folder, and
/// its first lines (at most field_model_sniff_lines; none for a folder).
inline constexpr std::size_t field_model_sniff_lines = 50;
struct FieldModelFileHead {
  std::filesystem::path path;
  bool is_directory = false;
  std::vector<std::string> lines;  ///< without line ends ('\r' removed)
};

/// How a reader is asked to read a file.
struct FieldModelReadOptions {
  bool strict = false;  ///< use outside the validity is an error, not a warning
  /// Validity in decimal years, for formats whose files state none (single-epoch tables
  /// default to epoch .. epoch + 5); readers of files that state their own ignore these.
  std::optional<double> valid_from_year, valid_to_year;
};

/// One field-model file format, as data: `fieldmodels.file` tries every registered reader's
/// sniff on a file and reads it with the one that recognises it, so a new format is one file
/// that registers its reader (FieldModelReaderRegistration). Any plugin may register one.
struct FieldModelReader {
  std::string name;  ///< e.g. "cof"; unique among the registered readers
  std::string doc;   ///< what the files look like, for messages ("a NOAA .COF file (...)")
  /// True when the file is in this format. Must not throw and must not claim another
  /// format's files: two readers recognising one file is an error.
  std::function<bool(const FieldModelFileHead&)> sniff;
  /// The model; throws DataError naming file:line and what was expected for a malformed file.
  std::function<std::shared_ptr<FieldModel>(const std::filesystem::path&,
                                            const FieldModelReadOptions&)>
      read;
  /// The files a read depends on, for provenance; unset: the path itself.
  std::function<std::vector<std::filesystem::path>(const std::filesystem::path&)> input_files;
};

/// Registers a reader for as long as this object lives (a static in the reader's file; it
/// unregisters when its plugin is unloaded). Throws std::logic_error for a reader without a
/// name, sniff or read, or with the name of one already registered.
class FieldModelReaderRegistration {
 public:
  explicit FieldModelReaderRegistration(FieldModelReader reader);
  ~FieldModelReaderRegistration();
  FieldModelReaderRegistration(const FieldModelReaderRegistration&) = delete;
  FieldModelReaderRegistration& operator=(const FieldModelReaderRegistration&) = delete;

 private:
  std::string name_;
};

/// The registered readers, in registration order (copies: safe while plugins load).
std::vector<FieldModelReader> field_model_readers();
/// The registered reader of that name; std::out_of_range naming the known ones when absent.
FieldModelReader field_model_reader(std::string_view name);
/// The one registered reader whose sniff recognises `path`. DataError naming the file when
/// it cannot be opened, when no reader recognises it (listing what each expects), or when
/// more than one does.
FieldModelReader field_model_reader_for(const std::filesystem::path& path);

/// A position in its geodetic and ECEF forms with its local basis, computed once and shared
/// by every perturbation a composite model adds there (no conversion done twice).
struct EarthFixedPoint {
  explicit EarthFixedPoint(const geo::Geodetic& position);
  /// From an ECEF position (converted to geodetic once).
  static EarthFixedPoint from_ecef(const Eigen::Vector3d& position_ecef_m);

  geo::Geodetic geodetic;
  Eigen::Vector3d ecef_m;
  Eigen::Matrix3d ned_to_ecef;  ///< columns: north, east, down in ECEF components
};

/// An additive, static perturbation of the main field (e.g. a field-aligned sheet current):
/// a vector field fixed in the Earth-fixed frame.
class FieldPerturbation : public Product {
 public:
  using Base = Product;
  static constexpr std::string_view kind = "FieldPerturbation";

  explicit FieldPerturbation(std::string description) : description_(std::move(description)) {}

  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  /// Writes the description and metadata as YAML.
  void write(std::ostream& out) const override;
  [[nodiscard]] std::string_view file_extension() const override { return "yaml"; }
  [[nodiscard]] const std::string& description() const { return description_; }

  /// What a simulation records of this perturbation as truth (truth_params.yaml's
  /// `perturbations`): its kind (`sheet_current`) and defining parameters, each name with its
  /// unit (`t_enter_s`, `J_A_per_m2`). An empty kind records only the description.
  std::string truth_kind;
  std::vector<std::pair<std::string, double>> truth_parameters;

  /// The perturbation at a point, as ECEF components in nT.
  [[nodiscard]] virtual Eigen::Vector3d ecef_nT(const EarthFixedPoint& point) const = 0;
  /// The same at an ECEF position (m).
  [[nodiscard]] Eigen::Vector3d ecef_nT(const Eigen::Vector3d& position_ecef_m) const {
    return ecef_nT(EarthFixedPoint::from_ecef(position_ecef_m));
  }

 private:
  std::string description_;
};

/// A field model bound to a flight: evaluates at flight time t (SI seconds since launch) and
/// also gives the vector in the inertial frame I. The ECEF -> I rotation comes from a
/// geo::EarthRotation built once on a time grid over [t_begin, t_end], so evaluating the
/// field never calls ERFA's precession-nutation (only the cheap Earth rotation angle). The decimal
/// year is interpolated linearly between the span's ends (exact to a leap second's worth of the
/// span, 3e-8 yr).
class FlightField {
 public:
  struct Sample {
    FieldVector field;                                      ///< nT, Earth-fixed bases
    Eigen::Vector3d inertial_nT = Eigen::Vector3d::Zero();  ///< the same vector in I, nT
  };

  /// Checks the span against the model's validity (FieldModel::check_years). `model` must
  /// outlive this object. Throws std::invalid_argument for a reversed or non-finite span.
  FlightField(const FieldModel& model,
              const geo::FlightClock& clock,
              double t_begin_s,
              double t_end_s,
              StageContext& context);

  /// Throws std::invalid_argument for t outside [t_begin, t_end].
  [[nodiscard]] Sample at(double t_s, const geo::Geodetic& position) const;
  [[nodiscard]] double decimal_year(double t_s) const;
  [[nodiscard]] const FieldModel& model() const { return model_; }
  [[nodiscard]] const geo::EarthRotation& rotation() const { return rotation_; }

 private:
  const FieldModel& model_;
  geo::EarthRotation rotation_;
  double year_begin_ = 0;
  double years_per_second_ = 0;
};

}  // namespace larmor
