#pragma once
// The coning center C from a field model (physics.md sec. 4.6; thesis sec. 2.2.8, 3.2.6), for
// any instrument that measures theta_c, the angle between C and the model field's TAIL
// u = -B/|B| (the magnetometer today, a fluxgate next). Inertial frame I (J2000), radians.
//
// 1. Two-time cone intersection. With u1, u2 the model tails at t1, t2 and theta_c1, theta_c2
//    the measured angles there, C lies on both cones angle(C, u_i) = theta_c,i. Writing
//    C = x u1 + y u2 + z n (n = unit(u1 x u2), gamma = angle(u1, u2)), C.u1 = cos theta_c1 and
//    C.u2 = cos theta_c2 give x and y, and |C| = 1 gives z = +-sqrt(1 - |x u1 + y u2|^2): two
//    solutions, mirror images about the plane of u1, u2 (one when they touch, none when the
//    root is imaginary). When the cones miss, they are closest along the great circle through
//    u1 and u2: the non-closure is the gap there, and the smallest change of theta_c2 that
//    closes them (theta_c1 kept) moves C to the point of cone 1 on that great circle nearest
//    cone 2 (the "touching" solution).
// 2. Least squares over the whole series: minimise sum_i (angle(C(t_i), u(t_i)) - theta_c,i)^2
//    over RA/DE of C at t1 (optionally with linear RA/DE rates) with Ceres. The covariance is
//    s^2 (J^T J)^-1 with s^2 = SSR / (n - p). Because u(t) moves nearly along a great circle,
//    C and its mirror image about that circle fit almost equally well: the fit starts from both
//    sides and returns every distinct minimum, lowest SSR first.
// 3. The tail's azimuth about C, phi_c, and its mean rate over the series: the coning stages
//    measure the theta modulation rate omega_theta = omega_c - dphi_c/dt, so the inertial
//    coning rate is omega_c = omega_theta + dphi_c/dt (physics.md sec. 3).

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace larmor::physics {

// One measurement of theta_c with the model tail at its time.
struct ConeSample {
  double t_s = 0;
  double theta_c = 0;                              // rad
  Eigen::Vector3d tail = Eigen::Vector3d::Zero();  // unit field tail u in I
};

// The two-cone problem at t1, t2.
struct ConeIntersection {
  double separation = 0;                    // gamma = angle(u1, u2), rad
  std::vector<Eigen::Vector3d> solutions;   // 0, 1 or 2 unit vectors (the +n side first)
  double closure = 0;                       // gap between the cones, rad (0 when they meet)
  std::optional<Eigen::Vector3d> touching;  // when they miss: cone 1's point nearest cone 2
  double theta_c2_change = 0;               // rad: angle(touching, u2) - theta_c2
};

// Requires u1, u2 unit and not (anti)parallel (the caller checks their separation).
ConeIntersection intersect_cones(const Eigen::Vector3d& u1,
                                 const Eigen::Vector3d& u2,
                                 double theta_c1,
                                 double theta_c2);

// C(t): RA = ra + ra_rate (t - epoch), DE = de + de_rate (t - epoch). rad, rad/s, s.
struct CenterTrack {
  double epoch_s = 0;
  double ra = 0, de = 0;
  double ra_rate = 0, de_rate = 0;
  [[nodiscard]] Eigen::Vector3d at(double t_s) const;
};

// One minimum of the least squares.
struct CenterFit {
  CenterTrack track;
  bool drift = false;             // rates fitted (4 parameters) or held at 0 (2)
  Eigen::MatrixXd covariance;     // of (ra, de[, ra_rate, de_rate]); rad^2, rad^2/s, rad^2/s^2
  double ssr = 0;                 // rad^2
  std::vector<double> residuals;  // angle(C(t_i), u_i) - theta_c,i per sample, rad
  [[nodiscard]] int parameters() const { return drift ? 4 : 2; }
  // s^2 = SSR / (n - p).
  [[nodiscard]] double residual_variance() const;
};

// Starting points for the least squares: each intersection (or the touching point) and the
// point between them tilted out of the plane of u1, u2 to both sides (the plane is a line of
// symmetry of the two-cone problem that a Gauss-Newton step would not leave).
std::vector<Eigen::Vector3d> center_starting_points(const Eigen::Vector3d& u1,
                                                    const Eigen::Vector3d& u2,
                                                    const ConeIntersection& cones);

// The least squares from every starting point, referred to epoch t1_s; the distinct minima
// (more than 1e-6 rad apart at t1), lowest SSR first. Requires more samples than parameters.
std::vector<CenterFit> fit_coning_center(const std::vector<ConeSample>& samples,
                                         double t1_s,
                                         const std::vector<Eigen::Vector3d>& starts,
                                         bool drift);

// Residuals angle(c, u_i) - theta_c,i of a fixed center, rad.
std::vector<double> center_residuals(const std::vector<ConeSample>& samples,
                                     const CenterTrack& track);

// phi_c: azimuth of the tail u (any length) about C in the coning frame K of C (rad,
// (-pi, pi]), given C or its frame R_IK (physics::coning_frame).
double tail_azimuth(const Eigen::Vector3d& tail_inertial, const Eigen::Vector3d& center_inertial);
double tail_azimuth(const Eigen::Vector3d& tail_inertial,
                    const Eigen::Matrix3d& coning_to_inertial);

// dphi_c/dt over the samples (rad/s): the slope of a straight line fitted to the unwrapped
// phi_c(t_i) of the samples' tails about C(t_i). Requires at least 3 samples in time order.
double tail_azimuth_rate(const std::vector<ConeSample>& samples, const CenterTrack& track);

}  // namespace larmor::physics
