#pragma once
// The despun phase of a simulated flight and its star camera (issue 11;
// plugins/starsensor/README.md, "Star camera: the despun phase and the attitude history").
//
// Attitude. Until despin_t_s the payload flies the scenario's spinning, coning attitude
// (physics.md sec. 3). At despin_t_s it is despun at once (a yo-yo despin takes a fraction of
// a second, and the camera takes no frame until after it) and then turns at the residual body
// rate omega_B(t) = omega_0 + omega_dot (t - t_d), body components:
//   R_IB(t) = R_IB(t_d) Exp([omega_0 (t - t_d)])                      when omega_dot = 0 (exact),
//   dR_IB/dt = R_IB [omega_B(t)]x, integrated on a 1 ms grid by the exponential of the
//   midpoint rate over each step (second order; the step's error is ~|omega| |omega_dot| dt^3,
//   below 1e-12 rad for the scenario's rates), and from the grid node below t to t the same way.
// The camera looks along q_body_from_camera: R_IC = R_IB R_BC.
//
// Frames. One frame every 1/frame_rate_Hz s over frames_s (mid-exposure payload times),
// rendered by starcamera::simulate_frame with the camera-frame rate omega_C = R_CB omega_B as
// its smear; each frame's random numbers come from its own generator seeded by the scenario's
// camera seed and the frame number, so the frames do not depend on the number of threads.

#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "larmor/context.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/physics/attitude.hpp"
#include "scenario.hpp"

namespace larmor::simulation {

class DespunAttitude {
 public:
  DespunAttitude(const physics::ConingAttitude& spinning, const StarCameraScenario& camera);
  // Body to J2000 at payload time t: the spinning attitude before the despin, the despun one
  // from then on.
  [[nodiscard]] Eigen::Matrix3d body_to_inertial(double t) const;
  // The body rate in body components after the despin, rad/s.
  [[nodiscard]] Eigen::Vector3d body_rate(double t) const;

 private:
  const physics::ConingAttitude& spinning_;
  double t_despin_;
  Eigen::Vector3d rate_, drift_;
  Eigen::Matrix3d R_despin_;
  double step_s_ = 1e-3;
  std::vector<Eigen::Matrix3d> nodes_;  // R_IB at t_despin + k step (only with a drift)
};

struct CameraSimulation {
  std::shared_ptr<CameraFrames> frames;  // file: frames/NNNNNN.png (written with the folder)
  std::shared_ptr<CameraImages> images;
  std::shared_ptr<TruthCamera> truth;
  bool simulated = false;         // false: no star_camera block (empty products)
  std::string truth_params_yaml;  // the `star_camera:` block of truth_params.yaml
  double seconds_per_frame = 0;   // rendering wall time per frame
};

// Empty products of a flight without a camera.
CameraSimulation no_camera_data();

// The scenario's camera frames, their truth and receiver times (light_time_s(t) at payload
// time t), on `threads` threads.
CameraSimulation simulate_camera(const Scenario& scenario,
                                 const StarCatalogue& catalogue,
                                 const std::function<double(double)>& light_time_s,
                                 unsigned threads,
                                 StageContext& context);

// The flight.yaml block of the scenario's camera.
FlightMeta::StarCamera flight_star_camera(const StarCameraScenario& camera);

// frames/NNNNNN.png (16-bit or 8-bit PNG), star_camera.csv and truth_camera.csv in `folder`.
void write_camera_files(const CameraSimulation& camera,
                        const std::filesystem::path& folder,
                        const std::string& header);

}  // namespace larmor::simulation
