#pragma once
// The sheet inversion from Delta phi_c (currents.sheet_inversion, sheet_inversion.cpp): the
// kernel that relates dphi_c/dt to J, the segmentation and its result, and the per-spin
// `series` table that currents.sheet_scores and the report read.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "larmor/flight/currents.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/sdk.hpp"

namespace larmor::currents {

// Per spin: what the inversion used and what it fitted.
namespace sheet_series {
inline constexpr RealColumn t_s{"t_s", "s", "payload time of the spin (maximum T_n)"};
inline constexpr RealColumn delta_phi_c{"delta_phi_c_corrected_deg", "deg",
                                        "Delta phi_c beyond the model's normal change (input)"};
inline constexpr RealColumn kernel{
    "kernel_deg_per_s_per_A_per_m2", "deg/s/(A/m^2)",
    "k: dphi_c/dt per unit upward current density while inside a sheet (exact geometry)"};
inline constexpr RealColumn kernel_sec6{
    "kernel_sec6_deg_per_s_per_A_per_m2", "deg/s/(A/m^2)",
    "|k| from physics.md sec. 6: mu0 V_H sin(beta + I) / (B cos(beta) cos(I - alpha_c))"};
inline constexpr RealColumn G{"G_deg_per_A_per_m2", "deg/(A/m^2)",
                              "integral of k from the first spin: Delta phi_c = J G in a sheet"};
inline constexpr RealColumn beta{"beta_deg", "deg",
                                 "flight-path angle (velocity above horizontal)"};
inline constexpr RealColumn V_H{"V_H_mps", "m/s", "horizontal speed"};
inline constexpr RealColumn dip{"I_deg", "deg", "dip angle of the model field"};
inline constexpr RealColumn alpha_c{"alpha_c_deg", "deg", "zenith angle of C at the payload"};
inline constexpr RealColumn crossing_angle{
    "crossing_angle_deg", "deg",
    "angle between the velocity and the sheet plane (|beta + I| for a meridian flight)"};
inline constexpr RealColumn fit{"fit_deg", "deg", "the fitted piecewise-linear model"};
inline constexpr RealColumn residual{"residual_deg", "deg", "Delta phi_c - fit"};
inline constexpr RealColumn J{"J_A_per_m2", "A/m^2",
                              "J of the segment the spin is in (NaN along "
                              "the field)"};
inline constexpr IntegerColumn segment{"segment", "", "row of `sheets` the spin belongs to"};
const Schema& schema();
}  // namespace sheet_series

// The kernel and the geometry at one spin.
struct KernelSample {
  double t = 0;             // s
  double phi = 0;           // Delta phi_c, rad
  double k = 0;             // rad/s per A/m^2: mu0 speed_across projection
  double speed_across = 0;  // n . v, m/s
  double projection = 0;    // phi_c change per unit jump (u x n) of the field, rad/T
  double k_sec6 = 0;
  double beta = 0, V_H = 0, dip = 0, alpha_c = 0, crossing_angle = 0;  // rad, m/s
};

// dphi_c/dt per unit J (rad/s per A/m^2) at a position with its Earth-fixed velocity (ECEF,
// m/s), the main field there (NED, nT), the ECEF -> inertial rotation and C (inertial unit
// vector), for a sheet elongated at `orientation` (rad, clockwise from magnetic east-west).
KernelSample sheet_kernel(const geo::Geodetic& position,
                          const Eigen::Vector3d& velocity_ecef_mps,
                          const Eigen::Vector3d& field_ned_nT,
                          const Eigen::Matrix3d& ecef_to_inertial,
                          const Eigen::Vector3d& center_inertial,
                          double orientation);

struct SheetSettings {
  double along_field = 0;  // rad
  double min_segment_s = 10;
  double penalty_scale = 1;
  double significance = 3;
  double correlation_block_s = 25;
  double max_gap_s = 3;
  int max_iterations = 100;
  double noise_floor = 0;  // rad
  double min_J = 5e-8;     // A/m^2
  double merge_fraction = 0.1;
};

struct FoundSheet {
  double t_enter = 0, sigma_t_enter = 0, t_exit = 0, sigma_t_exit = 0;
  double J = 0, sigma_J = 0;  // A/m^2
  std::uint32_t flags = 0;
  std::string reason;
  double orientation = std::numeric_limits<double>::quiet_NaN();  // rad, when from an input
};

struct SheetResult {
  std::vector<FoundSheet> sheets;
  std::vector<KernelSample> samples;
  std::vector<double> G, fit;     // rad per A/m^2, rad
  std::vector<std::int64_t> row;  // index into sheets per sample
  std::string rule;
};

// A sheet whose orientation another method fitted (the vector fit): its window, and at every
// spin of the samples the projection and n . v for that orientation.
struct OrientedSheet {
  double t_enter = 0, t_exit = 0, orientation = 0;  // s, s, rad
  std::vector<double> projection, speed_across;
};

// Segments and J from the spins' Delta phi_c and kernel; a segment that an oriented sheet
// covers by more than half takes that sheet's orientation.
SheetResult invert_sheets(std::vector<KernelSample> samples,
                          const SheetSettings& settings,
                          StageContext& context,
                          const std::vector<OrientedSheet>& oriented = {});

std::shared_ptr<Sheets> to_sheets(const SheetResult& result,
                                  const Output<Sheets>& output,
                                  const std::string& source);
std::shared_ptr<Table> to_series(const SheetResult& result, const Output<Table>& output);
// The quantities' source for a sheets source: magnetometer.sheet_inversion, ...
std::string quantity_source(const std::string& source);

}  // namespace larmor::currents
