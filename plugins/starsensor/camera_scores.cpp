// starsensor.camera_scores: a simulated flight's camera attitudes against the truth
// (plugins/starsensor/README.md, "Star camera: the despun phase and the attitude history").
//
// Frames pair by frame number. The error of a solved frame is the small rotation delta, in
// camera components, with R_solved = R_true Exp(delta): delta_x and delta_y tilt the boresight
// (its angular error is the angle between the two boresights), delta_z turns the image about
// it (the roll error, signed). Pulls are each component over the frame's stated sigma
// (sigma_cross for x and y, sigma_roll for z); their robust width (1.4826 times the median
// absolute deviation) is near 1 when the sigmas are right. A frame further off than
// wrong_limit_deg is wrong. With the body table (starsensor.camera_history) and a truth that
// has the body rates, the rates are scored too.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <vector>

#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/sdk.hpp"

namespace larmor::starsensor {

namespace {

constexpr double degree = std::numbers::pi / 180;
constexpr double arcsec = degree / 3600;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

double quantile(std::vector<double> values, double p) {
  if (values.empty()) return nan;
  std::sort(values.begin(), values.end());
  const double x = p * static_cast<double>(values.size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(x));
  const std::size_t j = std::min(i + 1, values.size() - 1);
  return values[i] + (x - static_cast<double>(i)) * (values[j] - values[i]);
}

// 1.4826 times the median absolute deviation from the median: a Gaussian's sigma.
double robust_width(const std::vector<double>& values) {
  if (values.size() < 2) return nan;
  const double median = quantile(values, 0.5);
  std::vector<double> deviation;
  for (double v : values) deviation.push_back(std::abs(v - median));
  return 1.4826 * quantile(deviation, 0.5);
}

}  // namespace

class CameraScores final : public Stage {
 public:
  Input<CameraAttitudes> attitudes{this, "attitudes", "the solved camera attitudes"};
  Input<TruthCamera> truth{
      this,
      "truth_camera",
      "the simulator's camera truth (no rows: no truth)",
      {TruthCamera::frame, TruthCamera::t_s, TruthCamera::q_w, TruthCamera::q_x, TruthCamera::q_y,
       TruthCamera::q_z, TruthCamera::omega_x_deg_per_s.optional(),
       TruthCamera::omega_y_deg_per_s.optional(), TruthCamera::omega_z_deg_per_s.optional()}};
  OptionalInput<CameraBodyAttitudes> body{
      this, "body", "starsensor.camera_history's body table: its rates are scored as well"};

  Output<larmor::CameraScores> scores{
      this, "scores",
      "per frame: boresight and roll errors (arcsec), pulls, wrong (further off than "
      "wrong_limit_deg)"};
  Output<Quantities> quantities{
      this, "quantities",
      "camera_solved_fraction, camera_wrong_fraction, camera_boresight_error_median and _p95, "
      "camera_roll_error_median (arcsec), camera_pull_width_cross and _roll, "
      "camera_rate_error_rms"};

  Param<double> wrong_limit{this,
                            {.name = "wrong_limit_deg",
                             .unit = "deg",
                             .doc = "a solved boresight further off than this is wrong",
                             .default_value = 0.1,
                             .min = 0.0,
                             .max = 180.0}};

  void run(StageContext& context) override {
    const auto& solved_table = attitudes.get();
    const auto& truth_table = truth.get();
    using A = CameraAttitudes;
    using T = TruthCamera;
    const std::string source = "starsensor.camera_scores";
    QuantitiesBuilder q(source);

    std::map<std::int64_t, std::size_t> truth_row;
    const auto truth_frame = truth_table[T::frame];
    for (std::size_t i = 0; i < truth_table.rows(); ++i) truth_row[truth_frame[i]] = i;
    const auto tw = truth_table[T::q_w], tx = truth_table[T::q_x], ty = truth_table[T::q_y],
               tz = truth_table[T::q_z];

    const std::size_t n = solved_table.rows();
    const auto frame = solved_table[A::frame];
    const auto t = solved_table[A::t_s];
    const auto solved = solved_table[A::solved];
    const auto qw = solved_table[A::q_w], qx = solved_table[A::q_x], qy = solved_table[A::q_y],
               qz = solved_table[A::q_z];
    const auto sigma_cross = solved_table[A::sigma_cross_arcsec];
    const auto sigma_roll = solved_table[A::sigma_roll_arcsec];
    std::vector<std::int64_t> s_frame, s_solved, s_wrong;
    std::vector<double> s_t, s_bore, s_roll, s_px, s_py, s_pr;
    std::vector<std::uint32_t> s_flags;
    std::vector<double> bore, roll_abs, pulls_cross, pulls_roll;
    std::size_t scored = 0, solved_count = 0, wrong_count = 0, without_truth = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto found = truth_row.find(frame[i]);
      if (found == truth_row.end()) {
        ++without_truth;
        continue;
      }
      ++scored;
      const std::size_t j = found->second;
      s_frame.push_back(frame[i]);
      s_t.push_back(t[i]);
      s_flags.push_back(solved_table.flags()[i]);
      const Eigen::Quaterniond q_solved(qw[i], qx[i], qy[i], qz[i]);
      const bool ok = solved[i] == 1 && std::isfinite(q_solved.norm()) && q_solved.norm() > 0.5;
      s_solved.push_back(ok ? 1 : 0);
      if (!ok) {
        s_wrong.push_back(0);
        for (auto* column : {&s_bore, &s_roll, &s_px, &s_py, &s_pr}) column->push_back(nan);
        continue;
      }
      ++solved_count;
      const Eigen::Matrix3d R_solved = q_solved.normalized().toRotationMatrix();
      const Eigen::Matrix3d R_true =
          Eigen::Quaterniond(tw[j], tx[j], ty[j], tz[j]).normalized().toRotationMatrix();
      const Eigen::AngleAxisd error(R_true.transpose() * R_solved);
      const Eigen::Vector3d delta = error.angle() * error.axis();
      const double boresight = std::atan2(R_solved.col(2).cross(R_true.col(2)).norm(),
                                          R_solved.col(2).dot(R_true.col(2)));
      const bool wrong = boresight > wrong_limit() * degree;
      wrong_count += wrong ? 1 : 0;
      s_wrong.push_back(wrong ? 1 : 0);
      s_bore.push_back(boresight / arcsec);
      s_roll.push_back(delta.z() / arcsec);
      const double px = delta.x() / arcsec / sigma_cross[i];
      const double py = delta.y() / arcsec / sigma_cross[i];
      const double pr = delta.z() / arcsec / sigma_roll[i];
      s_px.push_back(px);
      s_py.push_back(py);
      s_pr.push_back(pr);
      if (wrong) continue;  // a wrong match is counted apart, not in the accuracy
      bore.push_back(boresight / arcsec);
      roll_abs.push_back(std::abs(delta.z()) / arcsec);
      if (std::isfinite(px) && std::isfinite(py)) {
        pulls_cross.push_back(px);
        pulls_cross.push_back(py);
      }
      if (std::isfinite(pr)) pulls_roll.push_back(pr);
    }
    if (without_truth > 0)
      context.warn("{} camera frames have no truth row (frame numbers not in truth_camera)",
                   without_truth);

    auto out = scores.make();
    using S = larmor::CameraScores;
    out->set(S::frame, std::move(s_frame));
    out->set(S::t_s, std::move(s_t));
    out->set(S::solved, std::move(s_solved));
    out->set(S::wrong, std::move(s_wrong));
    out->set(S::boresight_error_arcsec, std::move(s_bore));
    out->set(S::roll_error_arcsec, std::move(s_roll));
    out->set(S::pull_x, std::move(s_px));
    out->set(S::pull_y, std::move(s_py));
    out->set(S::pull_roll, std::move(s_pr));
    out->set_flags(std::move(s_flags));
    out->metadata["wrong_limit_deg"] = fmt::format("{}", wrong_limit());

    const auto measured_or_not = [&](std::string_view name, double value, std::string_view unit) {
      if (std::isfinite(value))
        q.measured(name, value, no_value, unit);
      else
        q.undetermined(name, unit);
    };
    const double scored_d = static_cast<double>(scored);
    measured_or_not("camera_frames_scored", scored ? scored_d : nan, "");
    measured_or_not("camera_solved_fraction",
                    scored ? static_cast<double>(solved_count) / scored_d : nan, "");
    measured_or_not("camera_wrong_fraction",
                    scored ? static_cast<double>(wrong_count) / scored_d : nan, "");
    measured_or_not("camera_boresight_error_median", quantile(bore, 0.5), "arcsec");
    measured_or_not("camera_boresight_error_p95", quantile(bore, 0.95), "arcsec");
    measured_or_not("camera_roll_error_median", quantile(roll_abs, 0.5), "arcsec");
    measured_or_not("camera_pull_width_cross", robust_width(pulls_cross), "");
    measured_or_not("camera_pull_width_roll", robust_width(pulls_roll), "");

    // Body rates against the truth's, where both are there.
    double rate_rms = nan;
    std::vector<double> rate_pulls;  // neighbouring frames share frames: correlated pulls
    if (const auto* table = body.get(); table != nullptr && truth_table.has(T::omega_x_deg_per_s) &&
                                        truth_table.has(T::omega_y_deg_per_s) &&
                                        truth_table.has(T::omega_z_deg_per_s)) {
      using B = CameraBodyAttitudes;
      const auto b_frame = (*table)[B::frame];
      const auto wx = (*table)[B::omega_x_deg_per_s], wy = (*table)[B::omega_y_deg_per_s],
                 wz = (*table)[B::omega_z_deg_per_s];
      const auto tx_rate = truth_table[T::omega_x_deg_per_s],
                 ty_rate = truth_table[T::omega_y_deg_per_s],
                 tz_rate = truth_table[T::omega_z_deg_per_s];
      const auto swx = (*table)[B::sigma_omega_x_deg_per_s],
                 swy = (*table)[B::sigma_omega_y_deg_per_s],
                 swz = (*table)[B::sigma_omega_z_deg_per_s];
      double sum = 0;
      std::size_t count = 0;
      for (std::size_t i = 0; i < table->rows(); ++i) {
        const auto found = truth_row.find(b_frame[i]);
        if (found == truth_row.end() || !std::isfinite(wx[i])) continue;
        const std::size_t j = found->second;
        sum += std::pow(wx[i] - tx_rate[j], 2) + std::pow(wy[i] - ty_rate[j], 2) +
               std::pow(wz[i] - tz_rate[j], 2);
        ++count;
        for (const double pull : {(wx[i] - tx_rate[j]) / swx[i], (wy[i] - ty_rate[j]) / swy[i],
                                  (wz[i] - tz_rate[j]) / swz[i]})
          if (std::isfinite(pull)) rate_pulls.push_back(pull);
      }
      if (count > 0) rate_rms = std::sqrt(sum / static_cast<double>(3 * count));
    }
    measured_or_not("camera_rate_error_rms", rate_rms, "deg/s");
    measured_or_not("camera_rate_pull_width", robust_width(rate_pulls), "");
    if (bore.empty())
      context.info(
          "camera scores: {} frames with truth, {} solved, {} wrong (> {} deg): no "
          "frame solved right, the errors are undetermined",
          scored, solved_count, wrong_count, wrong_limit());
    else
      context.info(
          "camera scores: {} frames with truth, {} solved, {} wrong (> {} deg); boresight error "
          "median {:.2f} arcsec, 95% {:.2f} arcsec; pull widths {:.2f} (cross), {:.2f} (roll)",
          scored, solved_count, wrong_count, wrong_limit(), quantile(bore, 0.5),
          quantile(bore, 0.95), robust_width(pulls_cross), robust_width(pulls_roll));
    scores.put(std::move(out));
    quantities.put(q.build());
  }
};

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::CameraScores,
             "starsensor.camera_scores",
             "A simulated flight's camera attitudes against the truth: boresight and roll "
             "errors, pulls, solved and wrong fractions");
