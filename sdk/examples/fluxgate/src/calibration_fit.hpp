// The joint calibration and spin-axis fit of one science zone of a spinning three-axis
// fluxgate, against a field model along the orbit (one Ceres problem per zone, with covariance).
//
// Frames:
// - I: the inertial frame the model field and the spin axis are given in (the data's GEI; the
//   orbit-field stage turns the model into it). Unit vectors, nT.
// - S: the spin frame, fixed in I: z = the spin axis s (the direction of the angular velocity,
//   so the spin rate is positive), x = unit(Z_I x s) (the ascending node of the spin plane on
//   the equator of I; X_I x s when s is within 1e-6 rad of Z_I), y = z x x.
// - B: the spinning body frame: B = S turned by the inertial spin phase phi(t) about z,
//   v_B = Rz(phi)^T v_S.
//
// Sensor model (the UCLA ELFIN FGM convention): axis i (i = 1, 2, 3) has the unit direction
// n_i = (sin th_i cos ph_i, sin th_i sin ph_i, cos th_i) in B (th_i from the spin axis, ph_i its
// azimuth), a gain G_i (counts per nT) and an offset O_i (nT, i.e. the README's O/G):
//     counts_i(t) = G_i * (n_i . B_B(t) + O_i),   B_B(t) = Rz(phi(t))^T R_IS^T B_I(t).
// phi(t) = phi0 + omega (t - t_ref) + alpha (t - t_ref)^2 / 2 (inertial phase, rad).
//
// What the data determine: a turn of the sensor about the spin axis and the phase origin are
// one freedom (ph_i + c and phi0 + c give identical counts), and nothing in the data fixes it.
// Convention: ph_1 = 0, i.e. the body x axis is sensor axis 1's projection on the spin plane,
// and phi0 is fitted. Everything else (G_i, O_i, th_i, ph_2, ph_3, the spin axis, phi0, omega,
// alpha) is fitted; 16 parameters.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace larmor_fluxgate {

// One zone's data, in time order.
struct ZoneSamples {
  std::vector<double> t_s;                // s, any origin; increasing
  std::vector<Eigen::Vector3d> counts;    // raw sensor counts, axes 1..3
  std::vector<Eigen::Vector3d> model_nT;  // model field at each sample, in I, nT
};

// The field's apparent spin (relative to the field) from the zero crossings of one axis.
struct ApparentSpin {
  double t_ref_s = 0;   // a time inside the zone (its middle), same origin as t_s
  double period_s = 0;  // apparent period
  double sigma_period_s = 0;
  double upward_crossing_s = 0;  // one upward zero crossing of `axis` near t_ref_s
  int axis = 2;                  // 0-based sensor axis whose crossings were timed
};

struct FitOptions {
  double loss_scale_nT = 100;         // soft-L1 scale of the residuals (auroral currents)
  int phase_degree = 2;               // 1: phi0 + omega dt; 2: adds alpha
  double max_axis_sigma_deg = 0.5;    // above this the axis is reported undetermined (flag)
  bool fit_non_orthogonality = true;  // false: th_i = 90, 90, 0 deg and ph = 0, 90 deg fixed
  int max_iterations = 100;           // per Ceres solve
  int min_samples = 200;              // fewer usable samples: not solved
  // Two distinct minima (axes > 2 deg apart) whose costs differ by less than this fraction are
  // not told apart, and the axis is reported undetermined: on real data the cost is dominated
  // by model error (external fields, hundreds of nT), not noise, so a small margin is no
  // evidence. ELFIN-A's 2022-01-12 zones have mirror minima within 1-14 % of the best (and the
  // wrong one wins in three zones); a noise-limited synthetic zone's mirror costs 40 times more.
  double ambiguity_cost_margin = 0.5;
};

struct SensorCalibration {
  std::array<double, 3> gain_counts_per_nT{};  // G_i
  std::array<double, 3> offset_nT{};           // O_i (= O/G)
  std::array<double, 3> polar_deg{};           // th_i, from the spin axis
  std::array<double, 3> azimuth_deg{};         // ph_i; ph_1 = 0 by convention
};

struct ZoneFit {
  bool solved = false;
  std::string reason;            // why not, when !solved; or what is undetermined
  bool axis_determined = false;  // sigma_spin_axis_deg <= max_axis_sigma_deg
  SensorCalibration calibration;
  SensorCalibration sigma;  // 1-sigma of each entry (0 for the fixed ph_1)
  Eigen::Vector3d spin_axis = Eigen::Vector3d::UnitZ();  // unit, in I
  double sigma_spin_axis_deg = 0;  // sqrt of the larger eigenvalue of its 2x2 covariance
  double t_ref_s = 0;
  double phase_rad = 0;        // phi0 at t_ref_s
  double spin_rate_rad_s = 0;  // inertial, at t_ref_s
  double sigma_spin_rate_rad_s = 0;
  double spin_period_s = 0;  // 2 pi / spin_rate
  double sigma_spin_period_s = 0;
  double spin_acceleration_rad_s2 = 0;        // alpha (0 when phase_degree = 1)
  double vector_residual_rms_nT = 0;          // |counts/G - O - N B_B| over the samples
  double magnitude_residual_rms_nT = 0;       // RMS of |B_cal| - |B_model|
  std::vector<double> magnitude_residual_nT;  // per sample
  double field_direction_change_deg = 0;      // largest angle between model field directions
  double axis_field_angle_min_deg = 0;        // range of the angle between s and the model field
  double axis_field_angle_max_deg = 0;
  std::vector<std::string> parameter_names;
  Eigen::MatrixXd covariance;  // of the fitted parameters, in parameter_names order
  int iterations = 0;
  // How the fit went, for the log and the zone's flag.
  int samples_used = 0;
  int samples_excluded = 0;                 // non-finite counts or field, zero field, time disorder
  int start_candidates = 0;                 // spin-axis starts tried (the cone fit's minima)
  double field_azimuth_rate_rad_s = 0;      // d(field azimuth about s)/dt: omega - apparent rate
  double residual_sigma_nT = 0;             // robust-weighted residual standard deviation per axis
  double residual_correlation_samples = 1;  // integrated autocorrelation time of the residual
  double second_minimum_cost_ratio = 0;     // cost of the best other minimum / the best's (0: none)
  double second_minimum_angle_deg = 0;      // its axis from the best one
  double covariance_scale = 1;              // residual_sigma^2 * correlation: (J^T J)^-1 times this
};

// The fit of one zone. The start comes from the data alone: the spin axis from the cone
// intersection of larmor/physics/cone.hpp, the phase from `apparent`. Never throws for bad
// data: returns solved = false with the reason.
ZoneFit fit_zone(const ZoneSamples& zone,
                 const ApparentSpin& apparent,
                 const FitOptions& options = {});

// The exact forward model above (for round trips and simulations).
Eigen::Matrix3d spin_frame(const Eigen::Vector3d& spin_axis);  // columns x, y, z of S in I
Eigen::Vector3d predicted_counts(const SensorCalibration& calibration,
                                 const Eigen::Vector3d& spin_axis,
                                 double phase_rad,
                                 const Eigen::Vector3d& field_inertial_nT);
// The calibrated field in B from counts (inverts the sensor model).
Eigen::Vector3d calibrated_field_body(const SensorCalibration& calibration,
                                      const Eigen::Vector3d& counts);

}  // namespace larmor_fluxgate
