#include "camera_simulation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <thread>

#include "camera_model.hpp"
#include "frame_simulator.hpp"
#include "larmor/atomic_file.hpp"
#include "simulator.hpp"

namespace larmor::simulation {

namespace fs = std::filesystem;

namespace {

constexpr double degree = std::numbers::pi / 180;

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& rotation) {
  const double angle = rotation.norm();
  if (angle == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rotation / angle).toRotationMatrix();
}

// A frame's own random stream: splitmix64 of the seed and the frame number.
std::uint64_t frame_seed(std::uint64_t seed, std::uint64_t frame) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ull * (frame + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

std::string frame_file(std::int64_t frame) {
  return fmt::format("frames/{:06d}.png", frame);
}

}  // namespace

DespunAttitude::DespunAttitude(const physics::ConingAttitude& spinning,
                               const StarCameraScenario& camera)
    : spinning_(spinning),
      t_despin_(camera.despin_t_s),
      rate_(camera.rate_rad_per_s),
      drift_(camera.rate_drift_rad_per_s2),
      R_despin_(spinning.body_to_inertial(camera.despin_t_s)) {
  if (drift_.isZero()) return;
  const auto steps = static_cast<std::size_t>(std::ceil(
                         (camera.frames_end_s + camera.exposure_s - t_despin_) / step_s_)) +
                     2;
  nodes_.reserve(steps + 1);
  nodes_.push_back(R_despin_);
  for (std::size_t k = 0; k < steps; ++k) {
    const double t_mid = t_despin_ + (static_cast<double>(k) + 0.5) * step_s_;
    nodes_.push_back(nodes_.back() * exp_so3(body_rate(t_mid) * step_s_));
  }
}

Eigen::Vector3d DespunAttitude::body_rate(double t) const {
  return rate_ + drift_ * (t - t_despin_);
}

Eigen::Matrix3d DespunAttitude::body_to_inertial(double t) const {
  if (t < t_despin_) return spinning_.body_to_inertial(t);
  const double since = t - t_despin_;
  if (nodes_.empty()) return R_despin_ * exp_so3(rate_ * since);
  const auto k = std::min(static_cast<std::size_t>(std::floor(since / step_s_)), nodes_.size() - 1);
  const double t_node = t_despin_ + static_cast<double>(k) * step_s_;
  const double dt = t - t_node;
  return nodes_[k] * exp_so3(body_rate(t_node + 0.5 * dt) * dt);
}

CameraSimulation no_camera_data() {
  CameraSimulation out;
  out.frames = std::make_shared<CameraFrames>();
  out.frames->set(CameraFrames::frame, std::vector<std::int64_t>{});
  out.frames->set(CameraFrames::t_rx_s, std::vector<double>{});
  out.frames->set(CameraFrames::file, std::vector<std::string>{});
  out.frames->set(CameraFrames::exposure_s, std::vector<double>{});
  out.images = std::make_shared<CameraImages>();
  out.truth = std::make_shared<TruthCamera>();
  using T = TruthCamera;
  for (const auto& key : {T::t_s, T::ra_deg, T::dec_deg, T::roll_deg, T::q_w, T::q_x, T::q_y,
                          T::q_z, T::rate_deg_per_s})
    out.truth->set(key, std::vector<double>{});
  out.truth->set(T::frame, std::vector<std::int64_t>{});
  out.truth->metadata["truth"] = "none";
  return out;
}

FlightMeta::StarCamera flight_star_camera(const StarCameraScenario& camera) {
  FlightMeta::StarCamera block;
  block.q_body_from_camera = camera.q_body_from_camera;
  if (camera.stated_fov_range_deg) {
    block.fov_min_deg = camera.stated_fov_range_deg->first;
    block.fov_max_deg = camera.stated_fov_range_deg->second;
  } else {
    block.fov_deg = camera.fov_deg;
  }
  if (camera.distortion_k1 != 0) block.distortion_k1 = camera.distortion_k1;
  return block;
}

CameraSimulation simulate_camera(const Scenario& s,
                                 const StarCatalogue& catalogue,
                                 const std::function<double(double)>& light_time_s,
                                 unsigned threads,
                                 StageContext& context) {
  const auto start = std::chrono::steady_clock::now();
  const auto& camera = *s.star_camera;
  const DespunAttitude attitude(s.attitude, camera);
  const Eigen::Quaterniond q_BC(camera.q_body_from_camera[0], camera.q_body_from_camera[1],
                                camera.q_body_from_camera[2], camera.q_body_from_camera[3]);
  const Eigen::Matrix3d R_BC = q_BC.normalized().toRotationMatrix();

  starcamera::FrameSimulationOptions options;
  options.camera = starcamera::CameraIntrinsics::from_fov(camera.width_px, camera.height_px,
                                                          camera.fov_deg, camera.distortion_k1);
  const auto set = [](auto& option, const auto& value) {
    if (value) option = *value;
  };
  set(options.faintest_V_mag, camera.faintest_V_mag);
  set(options.psf_sigma_px, camera.psf_sigma_px);
  set(options.electrons_per_s_at_V0, camera.electrons_per_s_at_V0);
  set(options.background_e_per_s, camera.background_e_per_s);
  set(options.read_noise_e, camera.read_noise_e);
  set(options.gain_e_per_DN, camera.gain_e_per_DN);
  set(options.bias_DN, camera.bias_DN);
  set(options.false_star_brightest_V, camera.false_star_brightest_V);
  set(options.hot_pixels, camera.hot_pixels);
  set(options.false_stars, camera.false_stars);
  options.bits = camera.bits;
  options.exposure_s = camera.exposure_s;
  options.hot_pixel_seed = camera.seed;  // one camera, one set of hot pixels

  const auto times = camera.frame_times_s();
  const std::size_t n = times.size();
  std::vector<Eigen::Matrix3d> R_IB(n), R_IC(n);
  std::vector<Eigen::Vector3d> rate_B(n);
  for (std::size_t k = 0; k < n; ++k) {
    R_IB[k] = attitude.body_to_inertial(times[k]);
    R_IC[k] = R_IB[k] * R_BC;
    rate_B[k] = attitude.body_rate(times[k]);
  }

  // Rendering, frame by frame on `threads` threads (each frame its own random stream).
  CameraSimulation out;
  out.simulated = true;
  out.images = std::make_shared<CameraImages>();
  out.images->images.resize(n);
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto render_start = std::chrono::steady_clock::now();
  const auto worker = [&] {
    for (std::size_t k = next++; k < n && !context.stop_requested(); k = next++) {
      try {
        auto frame_options = options;
        if (camera.smear) frame_options.rate_rad_per_s = R_BC.transpose() * rate_B[k];
        std::mt19937_64 random(frame_seed(camera.seed, k));
        out.images->images[k] = starcamera::simulate_frame(catalogue, Eigen::Quaterniond(R_IC[k]),
                                                           frame_options, random)
                                    .image;
      } catch (...) {
        const std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  {
    std::vector<std::jthread> pool;
    for (unsigned i = 1; i < std::max(1u, threads); ++i) pool.emplace_back(worker);
    worker();
  }
  if (error) std::rethrow_exception(error);
  context.throw_if_stopped();
  const double render_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
  out.seconds_per_frame = n ? render_seconds / static_cast<double>(n) : 0;

  // The frame list and the truth.
  std::vector<std::int64_t> frame(n);
  std::vector<double> t_rx(n), exposure(n, camera.exposure_s);
  std::vector<std::string> file(n);
  std::vector<double> ra(n), dec(n), roll(n), qw(n), qx(n), qy(n), qz(n), rate(n), bw(n), bx(n),
      by(n), bz(n), wx(n), wy(n), wz(n);
  for (std::size_t k = 0; k < n; ++k) {
    frame[k] = static_cast<std::int64_t>(k);
    t_rx[k] = times[k] + light_time_s(times[k]);
    file[k] = frame_file(frame[k]);
    Eigen::Quaterniond q_IC(R_IC[k]);
    q_IC.normalize();
    if (q_IC.w() < 0) q_IC.coeffs() *= -1;
    const auto pointing = starcamera::pointing_of(q_IC);
    ra[k] = pointing.ra_deg;
    dec[k] = pointing.dec_deg;
    roll[k] = pointing.roll_deg;
    qw[k] = q_IC.w();
    qx[k] = q_IC.x();
    qy[k] = q_IC.y();
    qz[k] = q_IC.z();
    Eigen::Quaterniond q_IB(R_IB[k]);
    q_IB.normalize();
    if (q_IB.w() < 0) q_IB.coeffs() *= -1;
    bw[k] = q_IB.w();
    bx[k] = q_IB.x();
    by[k] = q_IB.y();
    bz[k] = q_IB.z();
    rate[k] = rate_B[k].norm() / degree;
    wx[k] = rate_B[k].x() / degree;
    wy[k] = rate_B[k].y() / degree;
    wz[k] = rate_B[k].z() / degree;
  }
  out.frames = std::make_shared<CameraFrames>();
  out.frames->set(CameraFrames::frame, frame);
  out.frames->set(CameraFrames::t_rx_s, std::move(t_rx));
  out.frames->set(CameraFrames::file, std::move(file));
  out.frames->set(CameraFrames::exposure_s, std::move(exposure));
  out.frames->metadata["source"] = s.file.string();
  using T = TruthCamera;
  out.truth = std::make_shared<TruthCamera>();
  out.truth->set(T::frame, std::move(frame));
  out.truth->set(T::t_s, times);
  out.truth->set(T::ra_deg, std::move(ra));
  out.truth->set(T::dec_deg, std::move(dec));
  out.truth->set(T::roll_deg, std::move(roll));
  out.truth->set(T::q_w, std::move(qw));
  out.truth->set(T::q_x, std::move(qx));
  out.truth->set(T::q_y, std::move(qy));
  out.truth->set(T::q_z, std::move(qz));
  out.truth->set(T::rate_deg_per_s, std::move(rate));
  out.truth->set(T::body_q_w, std::move(bw));
  out.truth->set(T::body_q_x, std::move(bx));
  out.truth->set(T::body_q_y, std::move(by));
  out.truth->set(T::body_q_z, std::move(bz));
  out.truth->set(T::omega_x_deg_per_s, std::move(wx));
  out.truth->set(T::omega_y_deg_per_s, std::move(wy));
  out.truth->set(T::omega_z_deg_per_s, std::move(wz));
  out.truth->metadata["scenario"] = s.file.string();

  Eigen::Quaterniond q_despin(attitude.body_to_inertial(camera.despin_t_s));
  q_despin.normalize();
  if (q_despin.w() < 0) q_despin.coeffs() *= -1;
  const Eigen::Vector3d w0 = camera.rate_rad_per_s / degree;
  const Eigen::Vector3d w1 = camera.rate_drift_rad_per_s2 / degree;
  out.truth_params_yaml = fmt::format(
      "star_camera:  # the despun phase (R_IB(t) = R_IB(t_d) Exp(omega_B (t - t_d)), see README)\n"
      "  despin_t_s: {}\n"
      "  body_to_J2000_at_despin_q: [{:.17g}, {:.17g}, {:.17g}, {:.17g}]\n"
      "  residual_rate_deg_per_s: [{}, {}, {}]  # body components at despin_t_s\n"
      "  rate_drift_deg_per_s2: [{}, {}, {}]\n"
      "  frames: {}\n  frames_s: [{}, {}]\n  frame_rate_Hz: {}\n  exposure_s: {}\n"
      "  fov_deg: {}\n  width_px: {}\n  height_px: {}\n  seed: {}\n",
      camera.despin_t_s, q_despin.w(), q_despin.x(), q_despin.y(), q_despin.z(), w0.x(), w0.y(),
      w0.z(), w1.x(), w1.y(), w1.z(), n, camera.frames_begin_s, camera.frames_end_s,
      camera.frame_rate_Hz, camera.exposure_s, camera.fov_deg, camera.width_px, camera.height_px,
      camera.seed);
  context.info(
      "star camera: {} frames of {}x{} px ({} deg) over {}-{} s after the despin at {} s, "
      "residual rate {:.3f} deg/s; rendering {:.1f} ms per frame on {} threads, {:.3f} s in all",
      n, camera.width_px, camera.height_px, camera.fov_deg, camera.frames_begin_s,
      camera.frames_end_s, camera.despin_t_s, camera.rate_rad_per_s.norm() / degree,
      1e3 * out.seconds_per_frame, std::max(1u, threads),
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return out;
}

void write_camera_files(const CameraSimulation& camera,
                        const fs::path& folder,
                        const std::string& header) {
  fs::create_directories(folder / "frames");
  const auto files = camera.frames->strings(CameraFrames::file.name);
  for (std::size_t k = 0; k < camera.images->images.size(); ++k) {
    const auto& image = camera.images->images[k];
    cv::Mat view(image.height, image.width, CV_16UC1,
                 const_cast<std::uint16_t*>(image.pixels.data()));
    cv::Mat pixels = view;
    if (image.bits == 8) view.convertTo(pixels, CV_8UC1);
    const auto path = folder / files[k];
    if (!cv::imwrite(path.string(), pixels))
      throw DataError(fmt::format("could not write camera frame {}", path.string()));
  }
  write_flight_csv(folder / "star_camera.csv", *camera.frames, header);
  write_flight_csv(folder / "truth_camera.csv", *camera.truth, header);
}

}  // namespace larmor::simulation
