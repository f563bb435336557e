#include "spherical_harmonic_model.hpp"

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/SphericalEngine.hpp>
#include <GeographicLib/SphericalHarmonic.hpp>
#include <GeographicLib/SphericalHarmonic1.hpp>
#include <GeographicLib/SphericalHarmonic2.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>

#include "larmor/units.hpp"

namespace larmor::fieldmodels {

using GeographicLib::SphericalEngine;
using GeographicLib::SphericalHarmonic;
using GeographicLib::SphericalHarmonic1;
using GeographicLib::SphericalHarmonic2;

GaussCoefficients::GaussCoefficients(int degree)
    : degree_(degree),
      g_(static_cast<std::size_t>((degree + 1) * (degree + 2) / 2), 0.0),
      h_(g_.size(), 0.0) {
  if (degree < 0) throw std::invalid_argument("GaussCoefficients: negative degree");
}

void GaussCoefficients::set(int n, int m, double g, double h) {
  if (n < 1 || n > degree_ || m < 0 || m > n)
    throw std::out_of_range("GaussCoefficients::set: (n, m) outside the triangle");
  g_[index(n, m)] = g;
  h_[index(n, m)] = m == 0 ? 0.0 : h;
}

int GaussCoefficients::nonzero_degree() const {
  for (int n = degree_; n >= 1; --n)
    for (int m = 0; m <= n; ++m)
      if (g(n, m) != 0 || h(n, m) != 0) return n;
  return 0;
}

GaussCoefficients GaussCoefficients::resized(int degree) const {
  GaussCoefficients out(degree);
  for (int n = 1; n <= std::min(degree, degree_); ++n)
    for (int m = 0; m <= n; ++m) out.set(n, m, g(n, m), h(n, m));
  return out;
}

std::vector<TimeSegment> piecewise_linear_segments(
    const std::vector<double>& epochs,
    const std::vector<GaussCoefficients>& fields,
    const std::optional<GaussCoefficients>& secular_variation) {
  if (epochs.empty() || epochs.size() != fields.size())
    throw std::invalid_argument("piecewise_linear_segments: one field per epoch needed");
  std::vector<TimeSegment> segments;
  for (std::size_t i = 0; i + 1 < epochs.size(); ++i) {
    const int degree = std::max(fields[i].degree(), fields[i + 1].degree());
    const auto start = fields[i].resized(degree), end = fields[i + 1].resized(degree);
    GaussCoefficients slope(degree);
    const double span = epochs[i + 1] - epochs[i];
    for (int n = 1; n <= degree; ++n)
      for (int m = 0; m <= n; ++m)
        slope.set(n, m, (end.g(n, m) - start.g(n, m)) / span, (end.h(n, m) - start.h(n, m)) / span);
    segments.push_back({epochs[i], {start, slope}});
  }
  TimeSegment last{epochs.back(), {fields.back()}};
  if (secular_variation) last.terms.push_back(*secular_variation);
  segments.push_back(std::move(last));
  return segments;
}

namespace {

// Geocentric::Forward hands out its rotation only into a std::vector of 9; one per thread,
// allocated once, keeps the const evaluation thread-safe and free of per-call allocation.
thread_local std::vector<double> rotation_buffer(9);

struct Site {
  double X = 0, Y = 0, Z = 0;  // ECEF, m
  const double* M = nullptr;   // local ENU -> ECEF, row-major
};

Site locate(const geo::Geodetic& position) {
  Site site;
  GeographicLib::Geocentric::WGS84().Forward(position.latitude / units::degree,
                                             position.longitude / units::degree, position.height,
                                             site.X, site.Y, site.Z, rotation_buffer);
  site.M = rotation_buffer.data();
  return site;
}

// B = -a grad V, in ECEF and in the local north-east-down basis.
FieldVector from_gradient(double gx, double gy, double gz, const Site& site, double a) {
  FieldVector out;
  out.ecef_nT = {-a * gx, -a * gy, -a * gz};
  const double* M = site.M;
  const auto& b = out.ecef_nT;
  const double east = M[0] * b.x() + M[3] * b.y() + M[6] * b.z();
  const double north = M[1] * b.x() + M[4] * b.y() + M[7] * b.z();
  const double up = M[2] * b.x() + M[5] * b.y() + M[8] * b.z();
  out.ned_nT = {north, east, -up};
  return out;
}

FieldVector field_of(const SphericalHarmonic& harmonic, const Site& site, double a) {
  double gx = 0, gy = 0, gz = 0;
  harmonic(site.X, site.Y, site.Z, gx, gy, gz);
  return from_gradient(gx, gy, gz, site, a);
}
FieldVector field_of(const SphericalHarmonic1& harmonic, double tau, const Site& site, double a) {
  double gx = 0, gy = 0, gz = 0;
  harmonic(tau, site.X, site.Y, site.Z, gx, gy, gz);
  return from_gradient(gx, gy, gz, site, a);
}
FieldVector field_of(
    const SphericalHarmonic2& harmonic, double tau1, double tau2, const Site& site, double a) {
  double gx = 0, gy = 0, gz = 0;
  harmonic(tau1, tau2, site.X, site.Y, site.Z, gx, gy, gz);
  return from_gradient(gx, gy, gz, site, a);
}

}  // namespace

struct SphericalHarmonicModel::Segment {
  double start_year = 0;
  int degree = 0;
  std::vector<GaussCoefficients> terms;
  // Each term in GeographicLib's column-major layout, and a sum over it.
  std::vector<std::vector<double>> C, S;
  std::vector<SphericalHarmonic> harmonics;
  // The linear and quadratic laws summed in one pass (GeographicLib evaluates the terms'
  // sums together, sharing the Legendre recursion): value = V0 + dt V1 [+ dt^2/2 V2], rate of
  // the quadratic law = V1 + dt V2.
  std::optional<SphericalHarmonic1> linear_value, quadratic_rate;
  std::optional<SphericalHarmonic2> quadratic_value;

  Segment(const TimeSegment& source, double reference_radius_m)
      : start_year(source.start_year), terms(source.terms) {
    for (const auto& term : terms) degree = std::max(degree, term.nonzero_degree());
    const int N = degree;
    const auto c_size = static_cast<std::size_t>(SphericalEngine::coeff::Csize(N, N));
    const auto s_size = static_cast<std::size_t>(SphericalEngine::coeff::Ssize(N, N));
    C.assign(terms.size(), std::vector<double>(c_size, 0.0));
    S.assign(terms.size(), std::vector<double>(s_size, 0.0));
    for (std::size_t k = 0; k < terms.size(); ++k) {
      const auto& term = terms[k];
      for (int n = 1; n <= std::min(N, term.degree()); ++n)
        for (int m = 0; m <= n; ++m) {
          const auto i = static_cast<std::size_t>(m * N - m * (m - 1) / 2 + n);
          C[k][i] = term.g(n, m);
          if (m > 0) S[k][i - static_cast<std::size_t>(N + 1)] = term.h(n, m);
        }
    }
    // Built only after C and S are final: the harmonics point into them.
    harmonics.reserve(terms.size());
    for (std::size_t k = 0; k < terms.size(); ++k)
      harmonics.emplace_back(C[k], S[k], N, reference_radius_m, SphericalHarmonic::SCHMIDT);
    const auto schmidt = SphericalHarmonic::SCHMIDT;
    if (terms.size() == 2)
      linear_value.emplace(C[0], S[0], N, C[1], S[1], N, reference_radius_m, schmidt);
    if (terms.size() == 3) {
      quadratic_value.emplace(C[0], S[0], N, C[1], S[1], N, C[2], S[2], N, reference_radius_m,
                              schmidt);
      quadratic_rate.emplace(C[1], S[1], N, C[2], S[2], N, reference_radius_m, schmidt);
    }
  }
  Segment(const Segment&) = delete;
  Segment& operator=(const Segment&) = delete;

  [[nodiscard]] FieldVector value(double year, const Site& site, double reference_radius_m) const;
  [[nodiscard]] FieldVector rate(double year, const Site& site, double reference_radius_m) const;
};

SphericalHarmonicModel::SphericalHarmonicModel(FieldModelInfo info,
                                               double reference_radius_m,
                                               std::vector<TimeSegment> segments)
    : FieldModel(std::move(info)), reference_radius_m_(reference_radius_m) {
  if (segments.empty()) throw std::invalid_argument("SphericalHarmonicModel: no time segments");
  if (!(reference_radius_m > 0))
    throw std::invalid_argument("SphericalHarmonicModel: reference radius must be positive");
  for (std::size_t i = 0; i < segments.size(); ++i) {
    if (segments[i].terms.empty() || segments[i].terms.size() > 3)
      throw std::invalid_argument(
          "SphericalHarmonicModel: a time segment needs 1 to 3 terms (value, rate, second "
          "derivative)");
    if (i > 0 && !(segments[i].start_year > segments[i - 1].start_year))
      throw std::invalid_argument("SphericalHarmonicModel: time segments out of order");
    segment_starts_.push_back(segments[i].start_year);
    segments_.push_back(std::make_unique<const Segment>(segments[i], reference_radius_m));
  }
}

SphericalHarmonicModel::~SphericalHarmonicModel() = default;

const SphericalHarmonicModel::Segment& SphericalHarmonicModel::segment_for(double year) const {
  const auto after = std::upper_bound(segment_starts_.begin(), segment_starts_.end(), year);
  const auto index = after == segment_starts_.begin() ? 0 : after - segment_starts_.begin() - 1;
  return *segments_[static_cast<std::size_t>(index)];
}

FieldVector SphericalHarmonicModel::Segment::value(double year,
                                                   const Site& site,
                                                   double reference_radius_m) const {
  const double dt = year - start_year;
  if (terms.size() == 1) return field_of(harmonics[0], site, reference_radius_m);
  if (linear_value) return field_of(*linear_value, dt, site, reference_radius_m);
  return field_of(*quadratic_value, dt, dt * dt / 2, site, reference_radius_m);
}

FieldVector SphericalHarmonicModel::Segment::rate(double year,
                                                  const Site& site,
                                                  double reference_radius_m) const {
  if (terms.size() == 1) return {};
  // A linear law's rate is its constant slope term: no combination needed.
  if (terms.size() == 2) return field_of(harmonics[1], site, reference_radius_m);
  const double dt = year - start_year;
  return field_of(*quadratic_rate, dt, site, reference_radius_m);
}

FieldVector SphericalHarmonicModel::field(double year, const geo::Geodetic& position) const {
  return segment_for(year).value(year, locate(position), reference_radius_m_);
}

FieldWithRate SphericalHarmonicModel::field_with_rate(double year,
                                                      const geo::Geodetic& position) const {
  const auto& segment = segment_for(year);
  const Site site = locate(position);
  return {segment.value(year, site, reference_radius_m_),
          segment.rate(year, site, reference_radius_m_)};
}

}  // namespace larmor::fieldmodels
