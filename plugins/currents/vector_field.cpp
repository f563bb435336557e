// currents.vector_field: the magnetometer as a vector instrument once the star sensor gives the
// attitude (physics.md sec. 4.2, 4.5).
//
// A scalar magnetometer with a bias coil measures, per spin, the field's magnitude Bg and its
// angle theta from the spin axis (to the tail); the time of the maximum T_n says where the
// field's transverse part is in the body (at the bias azimuth alpha_bias = 90 deg + psi0). With
// the star sensor's SRA(T_n), that body azimuth becomes an azimuth lambda about z_B in the
// precessing frame P, and P is known in I from the star attitude (C, rho, CRA). So each spin
// gives the whole field vector: |B| = Bg, 180 deg - theta from z_B, azimuth lambda about it.
// magnetometer.star_spin_phase already computes lambda(T_n) = SRA(T_n) + alpha_bias with the
// forward model's peak-timing correction; this stage reads it there (one home for that code)
// and adds the same spin's Bg and theta, carried from its midpoint to T_n by the model field's
// change in P over that interval (an interpolation between spins would miss the coning
// modulation of theta: about 2 nT of error at rho = 0.2 deg).
//
// The result, in I and in local NED at the payload, beside the field model's vector there: the
// residual is the vector perturbation (sheets, the model's own error, and the bias
// calibration's error, which currents.vector_sheets separates).
//
// Without a star attitude (undetermined, or a flight without star data) the table is empty and
// the quantities undetermined; the run goes on.

#include "vector_field.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "larmor/flight/flight.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_attitude.hpp"
#include "larmor/flight/star_attitude_model.hpp"
#include "larmor/geo/fieldmodel.hpp"
#include "larmor/geo/geodesy.hpp"
#include "larmor/physics/attitude.hpp"
#include "larmor/sdk.hpp"
#include "larmor/units.hpp"
#include "number_list.hpp"

namespace larmor::currents {

namespace star_phase_columns {  // what this stage reads of magnetometer.star_spin_phase's table
inline constexpr IntegerColumn spin{"spin", "", "spin counter"};
inline constexpr RealColumn t_s{"t_s", "s", "payload time of the maximum T_n"};
inline constexpr RealColumn lambda{"lambda_deg", "deg", "the field head's azimuth about z_B in P"};
}  // namespace star_phase_columns

class VectorField final : public Stage {
 public:
  Input<PerSpinField> per_spin{
      this,
      "per_spin",
      "per-spin field (magnetometer.per_spin_elliptic): Bg_nT and theta_deg at t_mid_s",
      {PerSpinField::spin, PerSpinField::t_max_s, PerSpinField::t_mid_s, PerSpinField::Bg_nT,
       PerSpinField::theta_deg}};
  Input<Table> star_spin_phase{
      this,
      "star_spin_phase",
      "magnetometer.star_spin_phase's table: lambda_deg at each maximum T_n (empty without a "
      "star attitude)",
      {star_phase_columns::spin, star_phase_columns::t_s, star_phase_columns::lambda}};
  Input<StarAttitudeParameters> parameters{
      this, "parameters",
      "the star sensor's attitude (starsensor.attitude): P in I; no row when undetermined",
      star_coning_attitude_columns()};
  Input<FieldModel> model{this, "model", "geomagnetic field model (the residual's reference)"};
  Input<Trajectory> trajectory{this, "trajectory", "payload track"};
  Input<FlightMeta> flight{this, "flight", "flight metadata (launch_utc)"};

  Output<Table> vector_field{this, "vector_field",
                             "per spin: the measured field vector in I and NED, the model "
                             "field and the residual",
                             vector::vector_field_schema()};
  Output<Quantities> quantities{
      this, "quantities",
      "dB_north, dB_east, dB_down (the residual, nT) at times_s: mean of the spins within "
      "window_s, sigma from their scatter; undetermined without a star attitude"};

  Param<std::string> times{this,
                           {.name = "times_s",
                            .doc = "times of the residual quantities (comma-separated seconds)",
                            .default_value = "90, 200, 300"}};
  Param<double> window{this,
                       {.name = "window_s",
                        .unit = "s",
                        .doc = "half-width of the span averaged for each residual quantity",
                        .default_value = 2.0,
                        .min = 0.0}};

  void run(StageContext& context) override;
};

namespace {

using units::degree;

}  // namespace

void VectorField::run(StageContext& context) {
  const auto quantity_times = plugins::number_list(times);
  const auto& phase = star_spin_phase.get();
  const auto& input = per_spin.get();
  const auto& track = trajectory.get();
  const auto& params = parameters.get();
  const char* residual_names[3] = {"dB_north", "dB_east", "dB_down"};
  QuantitiesBuilder rows("currents.vector_field");

  namespace v = vector;
  const auto put_empty = [&](const std::string& why) {
    context.info("{}: no vector field", why);
    auto table = vector_field.make();
    table->set(v::spin, {});
    for (const auto& key :
         {v::t_max_s, v::t_mid_s, v::Bg_nT, v::theta_deg, v::lambda_deg, v::B_I_x_nT, v::B_I_y_nT,
          v::B_I_z_nT, v::B_north_nT, v::B_east_nT, v::B_down_nT, v::model_north_nT,
          v::model_east_nT, v::model_down_nT, v::dB_north_nT, v::dB_east_nT, v::dB_down_nT})
      table->set(key, {});
    table->metadata["status"] = why;
    vector_field.put(std::move(table));
    for (double at : quantity_times)
      for (const char* name : residual_names) rows.undetermined(name, "nT", at);
    quantities.put(rows.build());
  };

  const auto status_it = params.metadata.find("status");
  const std::string status =
      status_it != params.metadata.end() ? status_it->second : std::string(star_status::identified);
  if (status != star_status::identified) return put_empty(fmt::format("star attitude: {}", status));
  const auto attitude = star_coning_attitude(params);
  if (!attitude) return put_empty("star attitude incomplete (no finite row)");
  if (phase.rows() == 0)
    return put_empty("no star spin phase (magnetometer.star_spin_phase empty)");

  // --- The good per-spin rows, by spin ------------------------------------------------------
  const auto numbers = input[PerSpinField::spin];
  const auto t_mid_in = input[PerSpinField::t_mid_s];
  const auto Bg_in = input[PerSpinField::Bg_nT];
  const auto theta_in = input[PerSpinField::theta_deg];
  const auto flags = input.flags();
  std::map<std::int64_t, std::size_t> row_of_spin;
  for (std::size_t i = 0; i < input.rows(); ++i) {
    if ((flags[i] & per_spin_flag::no_solution) != 0) continue;
    if (!std::isfinite(t_mid_in[i]) || !(Bg_in[i] > 0) || !std::isfinite(theta_in[i])) continue;
    if (t_mid_in[i] < track.first_time_s() || t_mid_in[i] > track.last_time_s()) continue;
    row_of_spin.emplace(numbers[i], i);
  }

  // --- Each maximum of the star spin phase with a per-spin row ------------------------------
  const auto phase_spin = phase[star_phase_columns::spin];
  const auto phase_t = phase[star_phase_columns::t_s];
  const auto phase_lambda = phase[star_phase_columns::lambda];
  struct Spin {
    std::int64_t number;
    double t_max, t_mid, Bg_mid, theta_mid, lambda;
  };
  std::vector<Spin> spins;
  std::size_t left_out = 0;
  for (std::size_t k = 0; k < phase.rows(); ++k) {
    const auto it = row_of_spin.find(phase_spin[k]);
    const double t = phase_t[k];
    if (it == row_of_spin.end() || !std::isfinite(t) || !std::isfinite(phase_lambda[k]) ||
        t < track.first_time_s() || t > track.last_time_s()) {
      ++left_out;
      continue;
    }
    const std::size_t i = it->second;
    spins.push_back(
        {phase_spin[k], t, t_mid_in[i], Bg_in[i], theta_in[i] * degree, phase_lambda[k] * degree});
  }
  if (left_out > 0)
    context.warn(
        "{} maxima of the star spin phase left out (no good per-spin row of that spin, no "
        "finite T_n or lambda, or outside the trajectory)",
        left_out);
  if (spins.empty()) return put_empty("no maximum with both a star spin phase and a per-spin row");

  double t_begin = spins.front().t_max, t_end = t_begin;
  for (const auto& s : spins) {
    t_begin = std::min({t_begin, s.t_max, s.t_mid});
    t_end = std::max({t_end, s.t_max, s.t_mid});
  }
  const FlightField field(model.get(), flight->clock(), t_begin, t_end, context);
  const auto position = track.cursor();
  track.warn_interpolation_across_gaps(context, t_begin, t_end, "spin midpoints and maxima");
  const std::size_t n = spins.size();
  std::vector<std::int64_t> number(n);
  std::vector<std::vector<double>> columns(17, std::vector<double>(n));
  for (std::size_t k = 0; k < n; ++k) {
    const auto& s = spins[k];
    const auto P_to_I = [&](double t) {
      return Eigen::Matrix3d(attitude->coning_to_inertial(t) *
                             physics::precessing_to_coning(attitude->angles(t)));
    };
    const Eigen::Matrix3d R_IP = P_to_I(s.t_max);
    const auto where = position.geodetic_at(s.t_max);
    const auto sample = field.at(s.t_max, where);
    // Bg and theta at T_n: the midpoint's, moved by the model's change in P between the two.
    const Eigen::Vector3d model_max_P = R_IP.transpose() * sample.inertial_nT;
    const Eigen::Vector3d model_mid_P =
        P_to_I(s.t_mid).transpose() * field.at(s.t_mid, position.geodetic_at(s.t_mid)).inertial_nT;
    const auto tail_angle = [](const Eigen::Vector3d& B) {
      return std::atan2(std::hypot(B.x(), B.y()), -B.z());
    };
    const double Bg = s.Bg_mid + model_max_P.norm() - model_mid_P.norm();
    const double theta = s.theta_mid + tail_angle(model_max_P) - tail_angle(model_mid_P);
    const Eigen::Vector3d measured_I = R_IP * v::field_in_precessing_frame(Bg, theta, s.lambda);
    const Eigen::Matrix3d ecef_to_ned = geo::ned_to_ecef(where).transpose();
    const Eigen::Vector3d measured_ned =
        ecef_to_ned * (field.rotation().inertial_to_ecef(s.t_max) * measured_I);
    const Eigen::Vector3d model_ned = sample.field.ned_nT;
    number[k] = s.number;
    const double values[17] = {s.t_max,
                               s.t_mid,
                               s.Bg_mid,
                               s.theta_mid / degree,
                               s.lambda / degree,
                               measured_I.x(),
                               measured_I.y(),
                               measured_I.z(),
                               measured_ned.x(),
                               measured_ned.y(),
                               measured_ned.z(),
                               model_ned.x(),
                               model_ned.y(),
                               model_ned.z(),
                               measured_ned.x() - model_ned.x(),
                               measured_ned.y() - model_ned.y(),
                               measured_ned.z() - model_ned.z()};
    for (std::size_t c = 0; c < 17; ++c) columns[c][k] = values[c];
  }

  // --- Quantities: the residual's mean near each time ---------------------------------------
  for (double at : quantity_times)
    for (std::size_t c = 0; c < 3; ++c) {
      double sum = 0, sum2 = 0;
      std::size_t count = 0;
      for (std::size_t k = 0; k < n; ++k)
        if (std::abs(columns[0][k] - at) <= window()) {
          sum += columns[14 + c][k];
          sum2 += columns[14 + c][k] * columns[14 + c][k];
          ++count;
        }
      if (count < 2) {
        rows.undetermined(residual_names[c], "nT", at);
        continue;
      }
      const double mean = sum / double(count);
      const double variance =
          std::max(0.0, (sum2 - double(count) * mean * mean) / double(count - 1));
      rows.measured(residual_names[c], mean, std::sqrt(variance / double(count)), "nT", at);
    }

  auto table = vector_field.make();
  table->set(v::spin, std::move(number));
  const RealColumn* keys[17] = {
      &v::t_max_s,    &v::t_mid_s,        &v::Bg_nT,         &v::theta_deg,     &v::lambda_deg,
      &v::B_I_x_nT,   &v::B_I_y_nT,       &v::B_I_z_nT,      &v::B_north_nT,    &v::B_east_nT,
      &v::B_down_nT,  &v::model_north_nT, &v::model_east_nT, &v::model_down_nT, &v::dB_north_nT,
      &v::dB_east_nT, &v::dB_down_nT};
  double rms[3] = {0, 0, 0};
  for (std::size_t c = 0; c < 3; ++c) {
    for (double r : columns[14 + c]) rms[c] += r * r;
    rms[c] = std::sqrt(rms[c] / double(n));
  }
  for (std::size_t c = 0; c < 17; ++c) table->set(*keys[c], std::move(columns[c]));
  table->metadata["model"] = model->info().name;
  vector_field.put(std::move(table));
  quantities.put(rows.build());
  context.info(
      "{} spins {:.1f}-{:.1f} s: the field vector from Bg, theta and the star spin phase; RMS "
      "residual against '{}' north {:.1f}, east {:.1f}, down {:.1f} nT",
      n, spins.front().t_max, spins.back().t_max, model->info().name, rms[0], rms[1], rms[2]);
}

}  // namespace larmor::currents

LARMOR_STAGE(larmor::currents::VectorField,
             "currents.vector_field",
             "The field vector per spin from the magnetometer with the star attitude, and its "
             "residual against the field model");
