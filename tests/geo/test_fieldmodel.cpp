// The SDK's field-model vocabulary: field elements and their rates against hand-derived cases
// and finite differences, the validity check, and FlightField's inertial frame and decimal year.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "larmor/geo/fieldmodel.hpp"
#include "larmor/units.hpp"

namespace larmor {
namespace {

using units::degree;

class RecordingContext final : public StageContext {
 public:
  std::vector<std::string> warnings;
  [[nodiscard]] std::string_view stage_id() const override { return "test"; }
  void log(LogLevel level, std::string message) override {
    if (level == LogLevel::warning) warnings.push_back(std::move(message));
  }
  void progress(double) override {}
  void record_input_file(const std::filesystem::path&) override {}
};

// A field fixed in ECEF components that grows by a known rate: enough to test the frames.
class SteadyField final : public FieldModel {
 public:
  explicit SteadyField(bool strict)
      : FieldModel({"steady", "test", 1975.0, 1980.0, 1, true, strict}) {}
  static constexpr double epoch_year = 1975.0;
  static Eigen::Vector3d ecef_at(double year) {
    return Eigen::Vector3d(1000.0, -2000.0, 50000.0) +
           (year - epoch_year) * Eigen::Vector3d(1.0, 2.0, 3.0);
  }
  FieldVector field(double year, const geo::Geodetic& position) const override {
    const Eigen::Vector3d ecef = ecef_at(year);
    return {geo::ned_to_ecef(position).transpose() * ecef, ecef};
  }
  FieldWithRate field_with_rate(double year, const geo::Geodetic& position) const override {
    const Eigen::Vector3d rate(1.0, 2.0, 3.0);
    return {field(year, position), {geo::ned_to_ecef(position).transpose() * rate, rate}};
  }
};

TEST(FieldElements, HandDerivedCases) {
  const auto e = field_elements({3000.0, 3000.0, 3000.0 * std::sqrt(2.0)});
  EXPECT_NEAR(e.H_nT, 3000.0 * std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(e.F_nT, 6000.0, 1e-9);
  EXPECT_NEAR(e.D_rad, 45.0 * degree, 1e-15);
  EXPECT_NEAR(e.I_rad, 45.0 * degree, 1e-15);
  // Upward field, south-west horizontal: I negative, D in the third quadrant.
  const auto south = field_elements({-1.0, -1.0, -std::sqrt(6.0)});
  EXPECT_NEAR(south.I_rad, -60.0 * degree, 1e-15);
  EXPECT_NEAR(south.D_rad, -135.0 * degree, 1e-15);
}

TEST(FieldElements, RatesMatchAFiniteDifference) {
  const Eigen::Vector3d field(12000.0, 4000.0, 52000.0), rate(-20.0, 15.0, 40.0);
  const double h = 1e-3;
  const auto later = field_elements(field + h * rate), earlier = field_elements(field - h * rate);
  const auto r = field_element_rates(field, rate);
  EXPECT_NEAR(r.H_nT, (later.H_nT - earlier.H_nT) / (2 * h), 1e-6);
  EXPECT_NEAR(r.F_nT, (later.F_nT - earlier.F_nT) / (2 * h), 1e-6);
  EXPECT_NEAR(r.I_rad, (later.I_rad - earlier.I_rad) / (2 * h), 1e-12);
  EXPECT_NEAR(r.D_rad, (later.D_rad - earlier.D_rad) / (2 * h), 1e-12);
  EXPECT_EQ(r.X_nT, -20.0);
}

TEST(FieldModelValidity, WarnsOutsideTheRangeOrThrowsWhenStrict) {
  RecordingContext context;
  SteadyField lenient(false), strict(true);
  lenient.check_years(1976.0, 1979.0, context);
  EXPECT_TRUE(context.warnings.empty());
  lenient.check_years(1978.0, 1981.5, context);
  ASSERT_EQ(context.warnings.size(), 1U);
  EXPECT_NE(context.warnings[0].find(
                "'steady' (test) is valid from 1975.0000 to 1980.0000; asked for 1978.0000 to "
                "1981.5000"),
            std::string::npos)
      << context.warnings[0];
  EXPECT_THROW(strict.check_years(1974.0, 1974.0, context), DataError);
}

TEST(FlightField, InertialVectorIsTheRotatedEcefVectorAndYearsFollowTheClock) {
  const geo::FlightClock clock("1978-03-09T08:13:10Z");
  RecordingContext context;
  const SteadyField model(false);
  const FlightField flight(model, clock, 0.0, 600.0, context);
  EXPECT_TRUE(context.warnings.empty());
  const geo::EarthRotation reference(clock, 0.0, 600.0, 1.0);
  const geo::Geodetic payload{66.0 * degree, -146.0 * degree, 250e3};
  for (const double t : {0.0, 123.4, 600.0}) {
    EXPECT_NEAR(flight.decimal_year(t), clock.decimal_year_utc(t), 1e-10);
    const auto sample = flight.at(t, payload);
    const Eigen::Vector3d expected =
        reference.ecef_to_inertial(t) * SteadyField::ecef_at(clock.decimal_year_utc(t));
    EXPECT_LT((sample.inertial_nT - expected).norm(), 1e-8);
    // The inertial vector keeps its length; NED and ECEF are the same vector.
    EXPECT_NEAR(sample.inertial_nT.norm(), sample.field.ned_nT.norm(), 1e-8);
  }
  EXPECT_THROW((void)flight.at(601.0, payload), std::invalid_argument);
}

TEST(FlightField, SpanOutsideTheModelWarnsOnceAtConstruction) {
  const geo::FlightClock clock("1981-01-01T00:00:00Z");
  RecordingContext context;
  const SteadyField lenient(false), strict(true);
  const FlightField flight(lenient, clock, 0.0, 100.0, context);
  (void)flight.at(50.0, {});
  EXPECT_EQ(context.warnings.size(), 1U);
  EXPECT_THROW(FlightField(strict, clock, 0.0, 100.0, context), DataError);
}

}  // namespace
}  // namespace larmor
