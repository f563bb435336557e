#pragma once
// Flight products: metadata, trajectory, per-spin magnetometer counts and results, and the
// simulator's truth. Each table kind declares its columns and flag bits (schema.hpp) after
// docs/formats.md; every column name carries its unit.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "larmor/context.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/geo/time.hpp"
#include "larmor/table.hpp"

namespace larmor {

namespace flight {
// libLarmorFlight's release version ("1.0.0").
const char* library_version();
}  // namespace flight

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
    double sigma_psi0_deg = 0;  // 0: not given (flight.yaml's optional sigma_psi0_deg)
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
  // flight.yaml `star_camera:` (the image sensor of issue 11). The lens is known either as
  // pixel_size_um + focal_length_mm, or as fov_deg (horizontal, across the image width), or
  // only as a range fov_min_deg..fov_max_deg; lost-in-space identification searches the range.
  struct StarCamera {
    // Camera-to-body rotation: v_B = q v_C, q = (w, x, y, z), unit. Camera frame: +z_C the
    // boresight, +x_C along increasing pixel column, +y_C along increasing pixel row.
    std::array<double, 4> q_body_from_camera{1, 0, 0, 0};
    std::optional<double> pixel_size_um, focal_length_mm;  // both or neither
    std::optional<double> fov_deg;                         // horizontal field of view
    double fov_min_deg = 5, fov_max_deg = 20;              // search range when fov unknown
    std::optional<double> distortion_k1;                   // first-order radial, see README
  };

  std::string name;
  std::string launch_utc;  // ISO 8601, UTC
  Station station;
  std::optional<Magnetometer> magnetometer;
  std::optional<StarSensor> star_sensor;
  std::optional<StarCamera> star_camera;

  [[nodiscard]] std::string_view product_kind() const override { return kind; }
  void write(std::ostream& out) const override;  // YAML in the flight.yaml layout
  [[nodiscard]] std::string_view file_extension() const override { return "yaml"; }
  // The magnetometer block; throws a clear error naming the flight when absent.
  [[nodiscard]] const Magnetometer& require_magnetometer() const;
  // The flight clock from launch_utc; throws DataError naming the flight and the value when
  // launch_utc is not an ISO 8601 UTC time.
  [[nodiscard]] geo::FlightClock clock() const;
};

// trajectory.csv: t_s, lat_deg, lon_deg, height_m (+ optional velocities, passed through).
class Trajectory : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "Trajectory";
  static constexpr RealColumn t_s{"t_s", "s", "flight time (payload)"};
  static constexpr RealColumn lat_deg{"lat_deg", "deg", "WGS84 geodetic latitude"};
  static constexpr RealColumn lon_deg{"lon_deg", "deg", "east longitude"};
  static constexpr RealColumn height_m{"height_m", "m", "height above the WGS84 ellipsoid"};
  static constexpr RealColumn vn_mps{"vn_mps", "m/s", "velocity north"};
  static constexpr RealColumn ve_mps{"ve_mps", "m/s", "velocity east"};
  static constexpr RealColumn vu_mps{"vu_mps", "m/s", "velocity up"};
  static const Schema& kind_schema();

  Trajectory() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }

  struct Point {
    double lat_deg, lon_deg, height_m;
  };
  // Linear interpolation in flight time (1 Hz radar fixes: a parabolic climb leaves under
  // 1 m of interpolation error). Throws std::out_of_range outside [first, last] t_s.
  // Each call looks the columns up; a loop over many times takes a cursor() instead.
  [[nodiscard]] Point at(double t_s) const;
  // The same point as a geodetic position (radians, metres).
  [[nodiscard]] geo::Geodetic geodetic_at(double t_s) const;

  // The same interpolation with the columns looked up once. It remembers the interval of the
  // last call, so a run of nearby times costs no search. It refers to the trajectory's
  // columns: the trajectory must outlive it, and it is meant for one loop (one thread).
  class Cursor {
   public:
    explicit Cursor(const Trajectory& trajectory);
    [[nodiscard]] Point at(double t_s) const;
    [[nodiscard]] geo::Geodetic geodetic_at(double t_s) const;

   private:
    std::span<const double> t_, lat_, lon_, height_;
    mutable std::size_t interval_ = 1;  // t_s in [t_[interval_ - 1], t_[interval_]]
  };
  [[nodiscard]] Cursor cursor() const { return Cursor(*this); }

  [[nodiscard]] double first_time_s() const;
  [[nodiscard]] double last_time_s() const;

  // A stretch without fixes longer than three median steps, declared by the reader of the
  // track (telemetry's trajectory.csv reader) from the fixes it kept: from the last fix before
  // it to the first after it, flight time (s), and as UTC ("...Z") when the launch is known
  // (empty otherwise). Interpolation inside one spans the whole gap.
  struct Gap {
    double start_s = 0, end_s = 0;
    std::string start_utc, end_utc;
  };
  std::vector<Gap> gaps;
  // "from 120 s to 132 s (1978-03-09T08:15:10.000Z to 08:15:22.000Z), 12 s without a fix"
  [[nodiscard]] static std::string describe(const Gap& gap);
  // Warns once for each declared gap that one of `times_s` falls strictly inside, naming the
  // gap, how many of the times and `what` they are ("spin times"): the stage interpolates the
  // track across it. Returns the number of gaps crossed. Every stage that evaluates the track
  // calls it (or the overload for a span) with the times it evaluates.
  std::size_t warn_interpolation_across_gaps(StageContext& context,
                                             std::span<const double> times_s,
                                             std::string_view what) const;
  // The same for every time of [first_s, last_s] (a stage that samples the track densely).
  std::size_t warn_interpolation_across_gaps(StageContext& context,
                                             double first_s,
                                             double last_s,
                                             std::string_view what) const;
};

// Flag bits of per-spin count rows (SpinCounts, TimedSpinCounts). Any bit set excludes the row
// from reduction. Their names and meanings, as data, are in the kinds' schemas.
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

// magnetometer_spins.csv as received: spin, t1_rx_s, R1, R2, C1, C2 (+ quality and any other
// columns of the file, passed through). Time codes are receiver times.
class SpinCounts : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "SpinCounts";
  static constexpr IntegerColumn spin{"spin", "", "spin counter (jumps across a dropout)"};
  static constexpr RealColumn t1_rx_s{"t1_rx_s", "s",
                                      "receiver time code of the crossing that opens the spin"};
  static constexpr IntegerColumn R1{"R1", "", "reference counts over the high half"};
  static constexpr IntegerColumn R2{"R2", "", "reference counts over the low half"};
  static constexpr IntegerColumn C1{"C1", "", "Larmor-cycle counts over the high half"};
  static constexpr IntegerColumn C2{"C2", "", "Larmor-cycle counts over the low half"};
  static constexpr IntegerColumn quality{"quality", "", "ground-station quality (0 = good)"};
  static const Schema& kind_schema();

  SpinCounts() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// Spin counts on payload time, after the light-time correction: the SpinCounts columns plus
// t1_s and light_time_s. A stage that needs payload times takes this kind, so a pipeline that
// skips the light-time stage fails validation.
class TimedSpinCounts : public SpinCounts {
 public:
  using Base = SpinCounts;
  static constexpr std::string_view kind = "TimedSpinCounts";
  static constexpr RealColumn t1_s{"t1_s", "s", "payload time of the crossing that opens the spin"};
  static constexpr RealColumn light_time_s{"light_time_s", "s", "light time station-payload"};
  static const Schema& kind_schema();

  TimedSpinCounts() : SpinCounts(kind_schema()) {}
  using SpinCounts::SpinCounts;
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
  static constexpr IntegerColumn spin{"spin", "", "spin counter"};
  static constexpr RealColumn t_max_s{"t_max_s", "s", "payload time of the peak of f"};
  static constexpr RealColumn t_mid_s{"t_mid_s", "s", "payload time of the spin midpoint"};
  static constexpr RealColumn period_s{"period_s", "s", "spin period"};
  static constexpr RealColumn Bg_nT{"Bg_nT", "nT", "geomagnetic field magnitude at t_mid_s"};
  static constexpr RealColumn theta_deg{"theta_deg", "deg",
                                        "angle from the spin axis to the field's tail at t_mid_s"};
  static constexpr TextColumn branch{"branch", "", "solution branch: plus or minus"};
  static const Schema& kind_schema();

  PerSpinField() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

// truth_spins.csv of a simulated flight (formats.md): the attitude and field at each spin's
// peak (unsuffixed) and midpoint (`_mid`). A flight without truth gives the columns with no row
// (metadata `truth: none`). Other columns of the file are passed on.
class TruthSpins : public Table {
 public:
  using Base = Table;
  static constexpr std::string_view kind = "TruthSpins";
  static constexpr IntegerColumn spin{"spin", "", "spin counter"};
  static constexpr RealColumn t_max_s{"t_max_s", "s", "payload time of the peak of f"};
  static constexpr RealColumn t_mid_s{"t_mid_s", "s", "payload time of the spin midpoint"};
  static constexpr RealColumn Bg_nT{"Bg_nT", "nT", "field magnitude at t_max_s"};
  static constexpr RealColumn theta_deg{"theta_deg", "deg", "theta at t_max_s"};
  static constexpr RealColumn theta_c_deg{"theta_c_deg", "deg", "angle from C to the field's tail"};
  static constexpr RealColumn phi_c_deg{"phi_c_deg", "deg", "azimuth of the field about C"};
  static constexpr RealColumn SRA_deg{"SRA_deg", "deg", "spin rotation angle"};
  static constexpr RealColumn CRA_deg{"CRA_deg", "deg", "coning rotation angle"};
  static constexpr RealColumn rho_deg{"rho_deg", "deg", "coning half-angle"};
  static constexpr RealColumn RA_C_deg{"RA_C_deg", "deg", "RA of the coning center C (J2000)"};
  static constexpr RealColumn DE_C_deg{"DE_C_deg", "deg", "Dec of the coning center C (J2000)"};
  static constexpr RealColumn Bg_mid_nT{"Bg_mid_nT", "nT", "field magnitude at t_mid_s"};
  static constexpr RealColumn theta_mid_deg{"theta_mid_deg", "deg", "theta at t_mid_s"};
  static const Schema& kind_schema();

  TruthSpins() : Table(kind_schema()) {}
  using Table::Table;
  [[nodiscard]] std::string_view product_kind() const override { return kind; }
};

}  // namespace larmor
