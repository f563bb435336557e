#pragma once
// Internal-field spherical-harmonic models (IGRF, WMM, single-epoch tables): one class for
// every reader, evaluated through GeographicLib (SphericalHarmonic + Geocentric), so the
// readers only turn their files into Gauss coefficients and a piecewise-polynomial time law.
//
// Time law: the years are cut into segments; inside a segment starting at t0 each Gauss
// coefficient is  c(t) = c0 + dt c1 + dt^2/2 c2 + ...  with dt = t - t0 (decimal years).
// A linearly interpolated IAGA table has one segment per pair of epochs (c1 = the slope) and
// a last one for the secular variation; a single-epoch model has one segment. Before the first
// segment the first one is extrapolated backwards, after the last the last one forwards.

#include <memory>
#include <optional>
#include <vector>

#include "larmor/geo/fieldmodel.hpp"

namespace larmor::fieldmodels {

/// Schmidt semi-normalised Gauss coefficients g(n, m), h(n, m) for 0 <= m <= n <= degree,
/// in nT (or nT/yr, nT/yr^2 for time derivatives). g(0, 0) is always 0 (no monopole).
class GaussCoefficients {
 public:
  explicit GaussCoefficients(int degree = 0);

  [[nodiscard]] int degree() const { return degree_; }
  [[nodiscard]] double g(int n, int m) const { return g_[index(n, m)]; }
  [[nodiscard]] double h(int n, int m) const { return h_[index(n, m)]; }
  void set(int n, int m, double g, double h);
  /// Highest n with a non-zero coefficient (0 when all are zero).
  [[nodiscard]] int nonzero_degree() const;
  /// The same coefficients stored to `degree` (zero-padded or truncated).
  [[nodiscard]] GaussCoefficients resized(int degree) const;

 private:
  static int index(int n, int m) { return n * (n + 1) / 2 + m; }
  int degree_;
  std::vector<double> g_, h_;
};

/// One piece of the time law: from `start_year` (the origin of dt) until the next segment's
/// start. `terms[k]` multiplies dt^k / k!, k = 0, 1, 2.
struct TimeSegment {
  double start_year = 0;
  std::vector<GaussCoefficients> terms;
};

/// The time law of a table of epochs: linear between consecutive epochs (c1 = the slope, as
/// the IAGA programs interpolate), then `secular_variation` (nT/yr) after the last epoch, or
/// the last epoch's field held constant without one. `epochs` strictly increasing, one field
/// per epoch (any degrees: the shorter ones count as zero-padded).
std::vector<TimeSegment> piecewise_linear_segments(
    const std::vector<double>& epochs,
    const std::vector<GaussCoefficients>& fields,
    const std::optional<GaussCoefficients>& secular_variation);

// The reference radius of IGRF and WMM expansions, metres.
inline constexpr double igrf_reference_radius_m = 6371.2e3;

class SphericalHarmonicModel final : public FieldModel {
 public:
  /// `segments` sorted by start_year, each with 1 to 3 terms. `reference_radius_m` is
  /// the radius a of the expansion (6371.2 km for IGRF and WMM). Throws std::invalid_argument
  /// for an empty or unsorted segment list.
  SphericalHarmonicModel(FieldModelInfo info,
                         double reference_radius_m,
                         std::vector<TimeSegment> segments);
  ~SphericalHarmonicModel() override;

  [[nodiscard]] FieldVector field(double year, const geo::Geodetic& position) const override;
  [[nodiscard]] FieldWithRate field_with_rate(double year,
                                              const geo::Geodetic& position) const override;

  [[nodiscard]] double reference_radius_m() const { return reference_radius_m_; }

 private:
  struct Segment;
  [[nodiscard]] const Segment& segment_for(double year) const;

  double reference_radius_m_;
  // Heap-held and never resized after construction: GeographicLib's coefficient views keep
  // iterators into these vectors.
  std::vector<std::unique_ptr<const Segment>> segments_;
  std::vector<double> segment_starts_;
};

}  // namespace larmor::fieldmodels
