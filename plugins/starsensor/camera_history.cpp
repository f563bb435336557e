// starsensor.camera_history: the star camera's frames as the payload's attitude history
// (plugins/starsensor/README.md, "Star camera: the despun phase and the attitude history").
//
// Each solved frame's camera-to-J2000 attitude becomes the body's through flight.yaml's
// star_camera.q_body_from_camera (q_IB = q_IC q_BC^-1), and its covariance (small rotations
// about x_C, y_C, z_C with the frame's sigma_cross and sigma_roll) turns with it. The body rates
// come from a weighted least-squares fit over the solved frames within rate_window_s of each
// frame: the rotation vectors r_j = Log(R_IB,j R_IB,i^T) of the neighbours relative to the frame
// are phi + omega_I (t_j - t_i) (a constant inertial rate, exact for a rotation about a fixed
// axis), each weighted by its own frame's inertial covariance; omega_B = R_IB,i^T omega_I.
//
// The slit sensor's history table (physics.md sec. 3: R_IB = R_IK Rz(CRA - 180) Rx(rho) Rz(SRA))
// for a payload that does not spin: C is the body axis z_B itself, so rho = 0 by definition and
// R_KB = Rz(CRA + SRA - 180); CRA + SRA is the rotation about z_B from K (measured), CRA and
// SRA apart are undetermined (empty cells, as the magnetometer reports them without coning).
// omega_s is the body rate about z_B and omega_c the rate at which z_B moves on the sky.

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/geo/angles.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/sdk.hpp"

namespace larmor::starsensor {

namespace {

constexpr double degree = std::numbers::pi / 180;
constexpr double arcsec = degree / 3600;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// One solved frame in the body frame.
struct BodyFrame {
  std::size_t row = 0;
  double t_s = 0;
  Eigen::Matrix3d R_IB;          // body to J2000
  Eigen::Matrix3d covariance_I;  // small inertial rotations, rad^2
  Eigen::Matrix3d covariance_B;  // the same in body components
};

// The angle of the rotation about z_B from the coning frame K of C = z_B: with rho = 0,
// R_KB = Rz(CRA + SRA - 180), so CRA + SRA = atan2(R_KB(1,0), R_KB(0,0)) + 180 deg.
double cra_plus_sra_rad(const Eigen::Matrix3d& R_IB) {
  const Eigen::Matrix3d R_KB = physics::coning_frame(R_IB.col(2)).transpose() * R_IB;
  return std::atan2(R_KB(1, 0), R_KB(0, 0)) + std::numbers::pi;
}

}  // namespace

class CameraHistory final : public Stage {
 public:
  Input<CameraAttitudes> attitudes{this, "attitudes",
                                   "the attitude per camera frame (starsensor.camera_attitude)"};
  Input<FlightMeta> flight{this, "flight",
                           "flight metadata: star_camera.q_body_from_camera (camera to body)"};

  Output<CameraBodyAttitudes> body{
      this, "body",
      "per frame: the body-to-J2000 quaternion, RA/Dec of z_B, body rates of the local fit, "
      "with sigmas (unsolved frames keep their row, flags and reason)"};
  Output<StarAttitudeHistory> history{
      this, "history",
      "the slit sensor's history table, one row per solved frame: C = z_B, rho = 0, CRA + SRA "
      "(CRA and SRA apart empty), omega_s about z_B, omega_c of z_B on the sky, with sigma_"};
  Output<Quantities> quantities{
      this, "quantities",
      "camera_frames, camera_frames_solved, camera_rate_median (the median magnitude of the "
      "body rates, deg/s)"};

  Param<double> rate_window{this,
                            {.name = "rate_window_s",
                             .unit = "s",
                             .doc = "the body rates of a frame are fitted to the solved frames "
                                    "within half this span on either side",
                             .default_value = 0.5,
                             .min = 0.0,
                             .max = 1e4}};
  Param<std::int64_t> rate_min_frames{this,
                                      {.name = "rate_min_frames",
                                       .doc = "fewer solved frames in the window: no rate",
                                       .default_value = 3,
                                       .min = 2,
                                       .max = 10000}};

  void run(StageContext& context) override {
    const auto& table = attitudes.get();
    using A = CameraAttitudes;
    const std::size_t n = table.rows();
    const auto& meta = flight.get();
    if (n > 0 && !meta.star_camera)
      throw DataError(fmt::format(
          "flight '{}' has camera attitudes but its flight.yaml has no star_camera block: "
          "expected star_camera.q_body_from_camera to turn the camera's attitude into the body's",
          meta.name));
    Eigen::Quaterniond q_BC = Eigen::Quaterniond::Identity();
    if (meta.star_camera) {
      const auto& q = meta.star_camera->q_body_from_camera;
      q_BC = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
      if (!(std::abs(q_BC.norm() - 1) < 1e-6))
        throw DataError(fmt::format(
            "flight '{}': star_camera.q_body_from_camera = [{}, {}, {}, {}] has norm {}: "
            "expected a unit quaternion",
            meta.name, q[0], q[1], q[2], q[3], q_BC.norm()));
      q_BC.normalize();
    }
    const Eigen::Matrix3d R_BC = q_BC.toRotationMatrix();

    // --- The body attitude of every solved frame --------------------------------------------
    const auto frame = table[A::frame];
    const auto t = table[A::t_s];
    const auto solved = table[A::solved];
    const auto qw = table[A::q_w], qx = table[A::q_x], qy = table[A::q_y], qz = table[A::q_z];
    const auto sigma_cross = table[A::sigma_cross_arcsec];
    const auto sigma_roll = table[A::sigma_roll_arcsec];
    const auto flags = table.flags();
    std::vector<BodyFrame> frames;
    std::size_t unusable = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (solved[i] != 1) continue;
      const Eigen::Quaterniond q_IC(qw[i], qx[i], qy[i], qz[i]);
      const bool finite = std::isfinite(t[i]) && std::isfinite(q_IC.norm()) && q_IC.norm() > 0.5 &&
                          std::isfinite(sigma_cross[i]) && std::isfinite(sigma_roll[i]) &&
                          sigma_cross[i] > 0 && sigma_roll[i] > 0;
      if (!finite) {
        ++unusable;  // counted and left out: a solved row without a usable attitude
        continue;
      }
      BodyFrame f;
      f.row = i;
      f.t_s = t[i];
      const Eigen::Matrix3d R_IC = q_IC.normalized().toRotationMatrix();
      f.R_IB = R_IC * R_BC.transpose();
      const Eigen::Vector3d variance_C(std::pow(sigma_cross[i] * arcsec, 2),
                                       std::pow(sigma_cross[i] * arcsec, 2),
                                       std::pow(sigma_roll[i] * arcsec, 2));
      const Eigen::Matrix3d covariance_C = variance_C.asDiagonal();
      f.covariance_I = R_IC * covariance_C * R_IC.transpose();
      f.covariance_B = R_BC * covariance_C * R_BC.transpose();
      frames.push_back(f);
    }
    if (unusable > 0)
      context.warn("{} frames marked solved have no finite attitude or sigmas: left out", unusable);

    // --- Body rates: a local fit of a constant inertial rate ---------------------------------
    struct Rate {
      Eigen::Vector3d omega_B = Eigen::Vector3d::Constant(nan);
      Eigen::Matrix3d covariance_B = Eigen::Matrix3d::Constant(nan);
      std::int64_t frames = 0;
    };
    std::vector<Rate> rates(frames.size());
    const double half_window = 0.5 * rate_window();
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const auto& centre = frames[i];
      Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
      std::int64_t used = 0;
      for (const auto& f : frames) {
        const double dt = f.t_s - centre.t_s;
        if (std::abs(dt) > half_window + 1e-9) continue;
        const Eigen::AngleAxisd relative(f.R_IB * centre.R_IB.transpose());
        const Eigen::Vector3d r = relative.angle() * relative.axis();
        Eigen::Matrix<double, 3, 6> design;
        design << Eigen::Matrix3d::Identity(), dt * Eigen::Matrix3d::Identity();
        const Eigen::Matrix3d weight = f.covariance_I.inverse();
        normal += design.transpose() * weight * design;
        rhs += design.transpose() * weight * r;
        ++used;
      }
      if (used < rate_min_frames()) continue;
      const Eigen::Matrix<double, 6, 6> covariance = normal.inverse();
      if (!covariance.allFinite()) continue;
      const Eigen::Matrix<double, 6, 1> solution = covariance * rhs;
      const Eigen::Matrix3d R_BI = centre.R_IB.transpose();
      rates[i].omega_B = R_BI * solution.tail<3>();
      rates[i].covariance_B = R_BI * covariance.bottomRightCorner<3, 3>() * R_BI.transpose();
      rates[i].frames = used;
    }

    // --- The per-frame body table (every input row) ------------------------------------------
    std::vector<std::int64_t> b_frame(frame.begin(), frame.end()), b_solved(n, 0),
        b_rate_frames(n, 0);
    std::vector<double> b_t(t.begin(), t.end());
    std::vector<double> bw(n, nan), bx(n, nan), by(n, nan), bz(n, nan), b_ra(n, nan), b_dec(n, nan),
        b_sz(n, nan), b_sabout(n, nan);
    std::vector<double> wx(n, nan), wy(n, nan), wz(n, nan), swx(n, nan), swy(n, nan), swz(n, nan);
    std::vector<std::uint32_t> b_flags(flags.begin(), flags.end());
    // History rows, one per solved frame.
    std::vector<double> ht, hra, hde, hrho, hcra, hsra, hsum, hws, hwc;
    std::vector<double> sra, sde, srho, scra, ssra, ssum, sws, swc;
    std::vector<std::int64_t> hstars;
    const auto matched = table[A::matched];
    std::vector<double> rate_magnitudes;
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const auto& f = frames[k];
      const std::size_t i = f.row;
      Eigen::Quaterniond q_IB(f.R_IB);
      q_IB.normalize();
      if (q_IB.w() < 0) q_IB.coeffs() *= -1;  // one sign: the scalar part non-negative
      b_solved[i] = 1;
      bw[i] = q_IB.w();
      bx[i] = q_IB.x();
      by[i] = q_IB.y();
      bz[i] = q_IB.z();
      const Eigen::Vector3d z = f.R_IB.col(2);
      b_ra[i] = geo::wrap_360(std::atan2(z.y(), z.x()) / degree);
      b_dec[i] = std::asin(std::clamp(z.z(), -1.0, 1.0)) / degree;
      // A small body rotation about x_B or y_B tilts z_B; one about z_B leaves it.
      const double sigma_z = std::sqrt(0.5 * (f.covariance_B(0, 0) + f.covariance_B(1, 1)));
      const double sigma_about = std::sqrt(f.covariance_B(2, 2));
      b_sz[i] = sigma_z / arcsec;
      b_sabout[i] = sigma_about / arcsec;
      const auto& rate = rates[k];
      b_rate_frames[i] = rate.frames;
      if (rate.frames > 0) {
        wx[i] = rate.omega_B.x() / degree;
        wy[i] = rate.omega_B.y() / degree;
        wz[i] = rate.omega_B.z() / degree;
        swx[i] = std::sqrt(rate.covariance_B(0, 0)) / degree;
        swy[i] = std::sqrt(rate.covariance_B(1, 1)) / degree;
        swz[i] = std::sqrt(rate.covariance_B(2, 2)) / degree;
        rate_magnitudes.push_back(rate.omega_B.norm() / degree);
      }

      // The history row: C = z_B, rho = 0.
      ht.push_back(f.t_s);
      hra.push_back(b_ra[i]);
      hde.push_back(b_dec[i]);
      // RA's sigma on the sky is sigma_z / cos(Dec).
      sra.push_back(sigma_z / std::max(std::cos(b_dec[i] * degree), 1e-9) / degree);
      sde.push_back(sigma_z / degree);
      hrho.push_back(0);
      srho.push_back(0);
      hcra.push_back(nan);
      scra.push_back(nan);
      hsra.push_back(nan);
      ssra.push_back(nan);
      // CRA + SRA moves with a rotation about z_B and, through y_K (north projected onto the
      // plane of z_B), with z_B's direction: the sigma by a numerical Jacobian of small body
      // rotations, propagated with the body covariance.
      const double sum = cra_plus_sra_rad(f.R_IB);
      Eigen::RowVector3d jacobian;
      for (int axis = 0; axis < 3; ++axis) {
        const double h = 1e-6;
        const Eigen::Matrix3d turned =
            f.R_IB * Eigen::AngleAxisd(h, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
        jacobian[axis] = std::remainder(cra_plus_sra_rad(turned) - sum, 2 * std::numbers::pi) / h;
      }
      hsum.push_back(geo::wrap_360(sum / degree));
      ssum.push_back(
          std::sqrt(std::max(0.0, (jacobian * f.covariance_B * jacobian.transpose())(0))) / degree);
      hws.push_back(wz[i]);
      sws.push_back(swz[i]);
      // z_B moves on the sky at |omega x z_B| = sqrt(omega_x^2 + omega_y^2).
      const double wc = std::hypot(wx[i], wy[i]);
      hwc.push_back(wc);
      swc.push_back(
          wc > 0 ? std::sqrt(std::pow(wx[i] * swx[i], 2) + std::pow(wy[i] * swy[i], 2)) / wc : nan);
      hstars.push_back(matched[i]);
    }

    auto out = body.make();
    using B = CameraBodyAttitudes;
    out->set(B::frame, std::move(b_frame));
    out->set(B::t_s, std::move(b_t));
    out->set(B::solved, std::move(b_solved));
    out->set(B::q_w, std::move(bw));
    out->set(B::q_x, std::move(bx));
    out->set(B::q_y, std::move(by));
    out->set(B::q_z, std::move(bz));
    out->set(B::ra_z_deg, std::move(b_ra));
    out->set(B::dec_z_deg, std::move(b_dec));
    out->set(B::sigma_z_arcsec, std::move(b_sz));
    out->set(B::sigma_about_z_arcsec, std::move(b_sabout));
    out->set(B::omega_x_deg_per_s, std::move(wx));
    out->set(B::omega_y_deg_per_s, std::move(wy));
    out->set(B::omega_z_deg_per_s, std::move(wz));
    out->set(B::sigma_omega_x_deg_per_s, std::move(swx));
    out->set(B::sigma_omega_y_deg_per_s, std::move(swy));
    out->set(B::sigma_omega_z_deg_per_s, std::move(swz));
    out->set(B::rate_frames, std::move(b_rate_frames));
    out->set_flags(std::move(b_flags));
    out->metadata["q"] = "body to J2000 (v_I = q v_B)";
    out->metadata["rate_window_s"] = fmt::format("{}", rate_window());

    auto hist = history.make();
    using H = StarAttitudeHistory;
    hist->metadata["status"] = frames.empty() ? std::string(star_status::undetermined)
                                              : std::string(star_status::identified);
    hist->metadata["definition"] =
        "star camera of a despun payload: C = z_B, rho = 0, CRA and SRA apart undetermined";
    const auto put = [&](const RealColumn& key, std::vector<double> v, std::vector<double> s) {
      hist->set(key, std::move(v));
      hist->add_column("sigma_" + std::string(key.name), std::string(key.unit), std::move(s));
    };
    hist->set(H::t_s, std::move(ht));
    put(H::RA_C_deg, std::move(hra), std::move(sra));
    put(H::DE_C_deg, std::move(hde), std::move(sde));
    put(H::rho_deg, std::move(hrho), std::move(srho));
    put(H::CRA_deg, std::move(hcra), std::move(scra));
    put(H::SRA_deg, std::move(hsra), std::move(ssra));
    put(H::CRA_plus_SRA_deg, std::move(hsum), std::move(ssum));
    put(H::omega_s_deg_per_s, std::move(hws), std::move(sws));
    put(H::omega_c_deg_per_s, std::move(hwc), std::move(swc));
    hist->set(H::transits, std::move(hstars));

    QuantitiesBuilder q("starsensor.camera_history");
    q.measured("camera_frames", static_cast<double>(n), no_value, "");
    q.measured("camera_frames_solved", static_cast<double>(frames.size()), no_value, "");
    if (rate_magnitudes.empty()) {
      q.undetermined("camera_rate_median", "deg/s");
    } else {
      std::nth_element(rate_magnitudes.begin(),
                       rate_magnitudes.begin() + std::ptrdiff_t(rate_magnitudes.size() / 2),
                       rate_magnitudes.end());
      q.measured("camera_rate_median", rate_magnitudes[rate_magnitudes.size() / 2], no_value,
                 "deg/s");
    }
    context.info("camera history: {} frames, {} solved, {} with body rates (window {} s)", n,
                 frames.size(),
                 std::count_if(rates.begin(), rates.end(), [](const Rate& r) { return r.frames; }),
                 rate_window());
    body.put(std::move(out));
    history.put(std::move(hist));
    quantities.put(q.build());
  }
};

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::CameraHistory,
             "starsensor.camera_history",
             "The star camera's frames as the body attitude per frame (with local-fit body "
             "rates) and as the slit sensor's attitude history table");
