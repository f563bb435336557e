#pragma once
// The star sensor's attitude from identified transit times (physics.md sec. 5.1): a coarse
// attitude bootstrapped from the transits alone, the batch Ceres fit of the sec. 3 model with
// a robust loss and rejection, a covariance that knows when one star's transits share an
// error, and windowed fits for the time history. The stage (attitude.cpp), its tests and the
// sigma-honesty tool (tools/star_sigma_check.cpp) share this code.

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "attitude_model.hpp"
#include "larmor/context.hpp"

namespace larmor::starsensor::attitude {

// One identified transit: payload time, its one-sigma timing error, the star's J2000 unit
// vector and the star it is (the cluster of the covariance).
struct Transit {
  double t_s = 0;
  double sigma_s = 0;
  Eigen::Vector3d star = Eigen::Vector3d::UnitZ();
  std::int64_t star_id = 0;
};

enum class CovarianceModel {
  star_offsets,   // every star's transits share a random offset, its variance pooled over
                  // stars of like timing sigma: honest when a few bright stars carry a
                  // parameter (the default)
  star_clusters,  // sandwich estimator grouped by star: honest when a star's transits share
                  // an error (a faint neighbour shifts every transit of a star alike)
  independent,    // (J^T J)^-1 scaled by the residuals: every transit independent
};

struct FitOptions {
  physics::SlitSensor sensor;  // eta, tilt: start values (and fixed unless fitted)
  int spin_degree = 2;         // omega_s polynomial degree
  bool fit_eta = false;
  bool fit_tilt = false;
  double huber_sigmas = 3;   // the robust loss bends at this many sigmas
  double reject_sigmas = 5;  // transits beyond this many robust sigmas are rejected
  int max_passes = 4;        // fit-and-reject passes
  int max_iterations = 50;   // Levenberg-Marquardt iterations per pass
  CovarianceModel covariance = CovarianceModel::star_offsets;
  int threads = 1;
  // The host's stop request (a time limit) ends Ceres's iterations and the fit-and-reject
  // passes; the caller then calls context->throw_if_stopped(). None: never stopped.
  const StageContext* context = nullptr;
};

struct Bootstrap {
  bool ok = false;
  std::string why;  // when not ok
  double t_ref = 0;
  Eigen::VectorXd p;
  double spin_period_s = 0;  // apparent period, from repeated transits of the same star
  std::size_t windows = 0;   // single-spin fixed-axis fits used
};

struct FitResult {
  bool ok = false;
  std::string why;   // when not ok
  double t_ref = 0;  // reference time of p (the middle of the data)
  Eigen::VectorXd p;
  std::vector<bool> free;  // parameters the fit adjusted
  // Reported covariance (the model chosen), and the independent-transit one for comparison.
  Eigen::MatrixXd covariance, covariance_independent;
  std::vector<double> residual_s;  // observed minus fitted transit time, per input transit
  std::vector<char> used;          // 1 when the transit is in the final fit
  std::size_t n_used = 0, n_rejected = 0, n_stars = 0;
  double chi2_per_dof = 0;  // with the input sigmas
  double robust_scale = 0;  // 1.4826 MAD of the normalised residuals
  int iterations = 0;
  int passes = 0;
  Bootstrap start;
  double seconds_bootstrap = 0, seconds_fit = 0, seconds_covariance = 0;
};

// The coarse attitude: single-spin fixed-axis fits give the spin axis one spin at a time, a
// circle through those axes gives C, rho, CRA and omega_c, and each transit then gives SRA.
Bootstrap bootstrap_attitude(std::span<const Transit> transits, const FitOptions& options);

// The batch fit (bootstrapped internally).
FitResult fit_attitude(std::span<const Transit> transits, const FitOptions& options);

// A derived value with its sigma (internal units: rad, rad/s).
struct Estimate {
  double value = 0, sigma = 0;
};
// A linear function g . p of the parameters with its sigma from `covariance`.
Estimate linear_estimate(const Eigen::VectorXd& p,
                         const Eigen::MatrixXd& covariance,
                         const Eigen::VectorXd& gradient);

// Gradients of the reported quantities (d quantity / d p) at time t for parameters at t_ref.
namespace gradient {
Eigen::VectorXd ra_c(int n, double t_ref, double t);
Eigen::VectorXd de_c(int n, double t_ref, double t);
Eigen::VectorXd rho(int n, double t_ref, double t);
Eigen::VectorXd cra(int n, double t_ref, double t);
Eigen::VectorXd sra(int n, double t_ref, double t);
Eigen::VectorXd cra_plus_sra(int n, double t_ref, double t);
Eigen::VectorXd omega_s(int n, double t_ref, double t);
Eigen::VectorXd omega_c(int n);
Eigen::VectorXd rho_rate(int n);
}  // namespace gradient

// One window of the history: parameters referred to the window's middle with their
// covariance (C, rho, CRA, SRA and omega_s free; omega_c and the rates from the batch fit).
struct HistoryWindow {
  double t_s = 0, t_begin_s = 0, t_end_s = 0;
  Eigen::VectorXd p;
  Eigen::MatrixXd covariance;
  std::size_t transits = 0;
};
std::vector<HistoryWindow> fit_history(std::span<const Transit> transits,
                                       const FitResult& batch,
                                       const FitOptions& options,
                                       double window_s);

}  // namespace larmor::starsensor::attitude
