#pragma once
// Flight products: metadata, trajectory, per-spin magnetometer counts and results, field
// vectors. Column layouts follow docs/formats.md; every column name carries its unit.

#include <cstdint>
#include <optional>
#include <string>

#include "larmor/table.hpp"

namespace larmor {

// flight.yaml (docs/formats.md). Angles in degrees and fields in nT, as in the file;
// convert at the point of use.
class FlightMeta : public Product {
 public:
  using Base = Product;
  static constexpr std::string_view kind = "FlightMeta";

  struct Station {
    double lat_deg = 0, lon_deg = 0, height_m = 0;  // WGS84 geodetic
  };
  struct Bias {
    double B0_nT = 0, gamma_deg = 0, psi0_deg = 0;
    double sigma_B0_nT = 0, sigma_gamma_deg = 0;
  };
  struct Magnetometer {
    double K_Hz_per_nT = 0;
    double f_R_Hz = 0;
    std::optional<double> f_ref_Hz;  // informational
    Bias bias;
  };
  struct StarSensor {
    double eta_deg = 0, fov_deg = 0, slit_width_deg = 0, sample_rate_Hz = 0, t0_s = 0;
    double limiting_magnitude = 0;
  };

  std::string name;
  std::string launch_utc;  // ISO 8601, UTC
  Station station;
  std::optional<Magnetometer> magnetometer;
  std::optional<StarSensor> star_sensor;

  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  void write(std::ostream& out) const override;  // YAML in the flight.yaml layout
  [[nodiscard]] std::string_view file_extension() const override { return "yaml"; }
  // The magnetometer block; throws a clear error naming the flight when absent.
  [[nodiscard]] const Magnetometer& require_magnetometer() const;
};

// trajectory.csv: t_s, lat_deg, lon_deg, height_m (+ optional velocities, passed through).
class Trajectory : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "Trajectory";
  [[nodiscard]] std::string_view product_kind() const override { return kind; }

  struct Point {
    double lat_deg, lon_deg, height_m;
  };
  // Linear interpolation in flight time (1 Hz radar fixes: a parabolic climb leaves under
  // 1 m of interpolation error). Throws std::out_of_range outside [first, last] t_s.
  [[nodiscard]] Point at(double t_s) const;
  [[nodiscard]] double first_time_s() const;
  [[nodiscard]] double last_time_s() const;
};

// Flag bits of per-spin count rows (SpinCounts). Any bit set excludes the row from reduction.
namespace spin_flag {
inline constexpr std::uint32_t ground_quality = 1u << 0;  // `quality` column non-zero
inline constexpr std::uint32_t out_of_order = 1u << 1;    // spin or time code not increasing
inline constexpr std::uint32_t duplicate = 1u << 2;       // same spin number as an earlier row
inline constexpr std::uint32_t negative = 1u << 3;        // a negative count
inline constexpr std::uint32_t period_range = 1u << 4;    // (R1+R2)/f_R outside 0.05-10 s
inline constexpr std::uint32_t field_range = 1u << 5;     // C1+C2 implies |B| outside 1e3-1e5 nT
inline constexpr std::uint32_t count_outlier = 1u << 6;   // C1+C2 or R1+R2 off its running median
inline constexpr std::uint32_t no_trajectory = 1u << 7;   // time code outside the trajectory
}  // namespace spin_flag

// magnetometer_spins.csv: spin, t1_rx_s, R1, R2, C1, C2 (+ quality, passed-through columns).
// After the light-time stage it also has t1_s, the payload time of the crossing.
class SpinCounts : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "SpinCounts";
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// Flag bits of the per-spin field product.
namespace per_spin_flag {
inline constexpr std::uint32_t no_solution = 1u << 0;        // counts admit no (Bg, theta)
inline constexpr std::uint32_t drift_uncorrected = 1u << 1;  // no usable neighbour for the drift
inline constexpr std::uint32_t branch_jump = 1u << 2;        // continuity could not decide
}  // namespace per_spin_flag

// The per-spin field: spin, t_max_s, t_mid_s, period_s, Bg_nT, theta_deg, branch, flag.
// Bg_nT and theta_deg (to the field's tail) refer to t_mid_s.
class PerSpinField : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "PerSpinField";
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// Field vectors along a trajectory: t_s, X_nT, Y_nT, Z_nT (north, east, down) and more.
class FieldVectors : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "FieldVectors";
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
