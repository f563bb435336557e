// starsensor.camera_attitude: the attitude of every star-camera frame (plugins/starsensor/
// README.md, "Star camera: identification and attitude"). Frame by frame: the image is read
// (or taken from the simulator's frames in memory), its stars extracted with the smear the
// previous frames' rate predicts, and identified against the catalogue, lost in space or
// tracking from the previous frame's attitude propagated by its rate; the attitude is fitted
// with the focal length (and distortion if wanted) and its covariance. A frame that gives no
// attitude is a row with solved = 0, the reason and a flag bit, counted in the log.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "camera/extraction.hpp"
#include "camera/image_io.hpp"
#include "camera/pattern_solver.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/light_time.hpp"
#include "larmor/flight/quantities.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"
#include "larmor/sdk.hpp"

namespace larmor::starsensor {

class CameraAttitude final : public Stage {
 public:
  Input<StarCatalogue> catalogue{this, "catalogue", "star catalogue (BSC5 to V 6.5)"};
  Input<CameraFrames> frames{this,
                             "frames",
                             "star_camera.csv: frame, t_rx_s, file, exposure_s (+ fov_deg)",
                             {CameraFrames::frame, CameraFrames::t_rx_s, CameraFrames::file,
                              CameraFrames::exposure_s, CameraFrames::fov_deg.optional()}};
  OptionalInput<CameraImages> images{
      this, "images",
      "frames in memory (the simulator's), one per frames row; else each row's file is read "
      "relative to the frames' metadata folder"};
  OptionalInput<FlightMeta> flight{
      this, "flight", "flight metadata: star_camera block (fov or range, k1) and the station"};
  OptionalInput<Trajectory> trajectory{this, "trajectory",
                                       "payload track, with the flight's station: t_s from t_rx_s"};
  Output<CameraAttitudes> attitudes{this, "attitudes",
                                    "one row per frame: attitude (camera to J2000) or reason"};
  Output<ImageStars> stars{this, "stars", "extracted stars with their catalogue match"};
  Output<Quantities> quantities{this, "quantities",
                                "frames solved, median matched count and RMS residual, fov"};

  Param<double> fov{this,
                    {.name = "fov_deg",
                     .unit = "deg",
                     .doc = "known horizontal field of view (default: the flight's, else the "
                            "frames' fov_deg column, else searched over the range)",
                     .optional = true,
                     .min = 0.1,
                     .max = 89.0}};
  Param<double> fov_min{this,
                        {.name = "fov_min_deg",
                         .unit = "deg",
                         .doc = "narrowest field searched (default: the flight's, else 5)",
                         .optional = true,
                         .min = 0.1,
                         .max = 89.0}};
  Param<double> fov_max{this,
                        {.name = "fov_max_deg",
                         .unit = "deg",
                         .doc = "widest field searched (default: the flight's, else 20)",
                         .optional = true,
                         .min = 0.1,
                         .max = 89.0}};
  Param<bool> fit_distortion{
      this,
      {.name = "fit_distortion",
       .doc = "fit the first-order radial distortion k1 with the focal length",
       .default_value = false}};
  Param<double> distortion_k1{this,
                              {.name = "distortion_k1",
                               .doc = "known first-order radial distortion (default: the "
                                      "flight's, else 0); the start when fitted",
                               .optional = true}};
  Param<double> threshold_sigma{this,
                                {.name = "threshold_sigma",
                                 .doc = "extraction threshold over the background, in sigmas "
                                        "of the robust noise",
                                 .default_value = 5.0,
                                 .min = 1.0}};
  Param<double> false_match_limit{
      this,
      {.name = "false_match_limit",
       .doc = "a match more likely chance than this is refused (the frame stays unsolved)",
       .default_value = 1e-9,
       .min = 0.0,
       .max = 1.0}};
  Param<Path> cache_dir{this,
                        {.name = "cache_dir",
                         .doc = "folder of the pattern database's cache (default: "
                                "$XDG_CACHE_HOME/larmor, else ~/.cache/larmor)",
                         .optional = true}};
  Param<std::int64_t> max_stars{this,
                                {.name = "max_stars",
                                 .doc = "brightest stars kept per frame",
                                 .default_value = 50,
                                 .min = 4.0}};
  Param<double> prior_sigma{this,
                            {.name = "prior_sigma_deg",
                             .unit = "deg",
                             .doc = "how far the propagated previous attitude may be off "
                                    "(tracking; a frame that does not track is solved lost "
                                    "in space)",
                             .default_value = 0.5,
                             .min = 0.0}};
  Param<double> prior_gap{this,
                          {.name = "prior_max_gap_s",
                           .unit = "s",
                           .doc = "the previous solved frame is a prior only this close in time",
                           .default_value = 2.0,
                           .min = 0.0}};

  void run(StageContext& context) override;
};

namespace {

constexpr double deg = std::numbers::pi / 180;
constexpr double arcsec = deg / 3600;

// The names of the flag bits set, for a frame's reason.
std::string flag_names(std::uint32_t flags) {
  std::string names;
  for (const FlagBit& bit : camera_frame_flags())
    if (flags & bit.mask) names += (names.empty() ? "" : ", ") + bit.name + " (" + bit.doc + ")";
  return names;
}

// The rotation vector of R (axis times angle).
Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd a(R);
  return a.axis() * a.angle();
}

struct SolvedFrame {
  double t_s;
  Eigen::Quaterniond q;
  starcamera::CameraIntrinsics camera;  // as fitted
  bool tracked;                         // solved from the previous solved frame's prediction
};

}  // namespace

void CameraAttitude::run(StageContext& context) {
  using starcamera::CameraSolution;
  const auto& list = frames.get();
  const std::size_t n = list.rows();
  const FlightMeta* meta = flight.get();
  const FlightMeta::StarCamera* block =
      meta != nullptr && meta->star_camera ? &*meta->star_camera : nullptr;
  const CameraImages* in_memory = images.get();
  if (in_memory != nullptr && in_memory->images.size() != n)
    throw DataError(fmt::format("starsensor.camera_attitude: {} frames listed but {} images given",
                                n, in_memory->images.size()));

  // ---- the camera: parameters override the flight's block ----
  starcamera::PatternDatabaseOptions database_options;
  database_options.fov_min_deg = fov_min.get().value_or(block ? block->fov_min_deg : 5.0);
  database_options.fov_max_deg = fov_max.get().value_or(block ? block->fov_max_deg : 20.0);
  std::optional<double> known_fov = fov.get();
  if (!known_fov && block) known_fov = block->fov_deg;
  std::optional<double> known_focal_px;
  if (!known_fov && block && block->focal_length_mm && block->pixel_size_um)
    known_focal_px = *block->focal_length_mm * 1000 / *block->pixel_size_um;
  std::optional<double> k1 = distortion_k1.get();
  if (!k1 && block) k1 = block->distortion_k1;
  if (known_fov) {
    database_options.fov_min_deg = std::min(database_options.fov_min_deg, *known_fov / 1.05);
    database_options.fov_max_deg = std::max(database_options.fov_max_deg, *known_fov * 1.05);
  }
  if (database_options.fov_min_deg > database_options.fov_max_deg)
    throw DataError(
        fmt::format("starsensor.camera_attitude: fov_min_deg {} is above fov_max_deg {}",
                    database_options.fov_min_deg, database_options.fov_max_deg));

  const std::filesystem::path cache =
      cache_dir.get() ? cache_dir.get()->value : starcamera::PatternDatabase::default_cache_dir();
  const auto database = starcamera::PatternDatabase::build_or_load(
      catalogue.get(), database_options, cache,
      [&context](const std::string& note) { context.info("{}", note); });

  // ---- payload time ----
  std::optional<flight::LightTimeSolver> light_time;
  if (meta != nullptr && trajectory.get())
    light_time.emplace(meta->station, *trajectory.get());
  else
    context.info("no trajectory and flight: t_s is the receiver time t_rx_s (light time ignored)");

  const std::filesystem::path folder = [&] {
    if (const auto it = list.metadata.find("folder"); it != list.metadata.end())
      return std::filesystem::path(it->second);
    if (const auto it = list.metadata.find("source"); it != list.metadata.end())
      return std::filesystem::path(it->second).parent_path();
    return std::filesystem::path(".");
  }();

  const auto frame_numbers = list[CameraFrames::frame];
  const auto receiver_time = list[CameraFrames::t_rx_s];
  const auto files = list[CameraFrames::file];
  const auto exposures = list[CameraFrames::exposure_s];
  const auto listed_fov = list.find(CameraFrames::fov_deg);

  // The output columns, one entry per frame (attitudes) or per star (stars).
  std::vector<std::int64_t> a_frame, a_solved, a_stars, a_matched;
  std::vector<double> a_t_rx, a_t, a_ra, a_dec, a_roll, a_sigma_cross, a_sigma_roll, a_qw, a_qx,
      a_qy, a_qz, a_fov, a_sigma_fov, a_k1, a_probability, a_rms, a_smear;
  std::vector<std::string> a_mode, a_reason;
  std::vector<std::uint32_t> a_flags;
  std::vector<std::int64_t> s_frame, s_pixels, s_bsn;
  std::vector<double> s_x, s_y, s_sx, s_sy, s_flux, s_snr, s_residual;

  std::optional<SolvedFrame> last, before_last;
  std::size_t solved_count = 0, tracked_count = 0;
  std::vector<double> rms_values, matched_values, fov_values;
  std::map<std::string, std::size_t> failures;  // by flag name
  const double nan = std::numeric_limits<double>::quiet_NaN();

  for (std::size_t i = 0; i < n; ++i) {
    context.throw_if_stopped();
    context.progress(static_cast<double>(i) / static_cast<double>(n));
    const double t_rx = receiver_time[i];
    double t = t_rx;
    if (light_time && std::isfinite(t_rx)) t = light_time->solve(t_rx).t_s;
    std::uint32_t flags = list.flags().empty() ? 0 : list.flags()[i];
    std::string reason =
        flags != 0 ? fmt::format("{}: {}", files[i], flag_names(flags)) : std::string();
    CameraSolution solution;
    std::size_t star_count = 0;
    double smear_length = 0;

    // The rate of the two last solved frames, in the camera frame (R(t) = R1 Exp(w (t - t1))),
    // trusted only when the later one tracked from the earlier: two frames solved lost in
    // space may be of unrelated pointings (a slew, a spin, a gap) and give a rate that is not.
    std::optional<Eigen::Vector3d> rate;
    if (last && before_last && last->tracked && last->t_s > before_last->t_s &&
        last->t_s - before_last->t_s <= prior_gap())
      rate = rotation_vector(before_last->q.toRotationMatrix().transpose() *
                             last->q.toRotationMatrix()) /
             (last->t_s - before_last->t_s);

    starcamera::LoadedImage loaded;
    cv::Mat pixels;
    int bits = 16;
    if (flags == 0) {
      if (in_memory != nullptr) {
        pixels = starcamera::image_view(in_memory->images[i]);
        bits = in_memory->images[i].bits;
      } else {
        const std::filesystem::path file = std::filesystem::path(files[i]).is_absolute()
                                               ? std::filesystem::path(files[i])
                                               : folder / files[i];
        loaded = starcamera::load_image(file);
        if (loaded.flags == 0) context.record_input_file(file);
        flags |= loaded.flags;
        reason = loaded.reason;
        pixels = loaded.pixels;
        bits = loaded.bits;
      }
    }
    if (flags == 0) {
      starcamera::ExtractionOptions extraction;
      extraction.threshold_sigma = threshold_sigma();
      extraction.max_stars = static_cast<std::size_t>(max_stars());
      if (rate && last) {
        const double exposure = std::isfinite(exposures[i]) ? exposures[i] : 0;
        extraction.smear_px = starcamera::smear_px(last->camera, *rate, exposure);
        smear_length = extraction.smear_px.norm();
      }
      starcamera::FrameExtraction extracted = starcamera::extract_stars(pixels, bits, extraction);
      if (extracted.flags == 0) {
        starcamera::SolveOptions options;
        options.fov_min_deg = database_options.fov_min_deg;
        options.fov_max_deg = database_options.fov_max_deg;
        options.fov_deg = known_fov;
        if (!options.fov_deg && known_focal_px)
          options.fov_deg =
              starcamera::CameraIntrinsics{pixels.cols, pixels.rows, *known_focal_px}.fov_deg();
        if (!options.fov_deg && listed_fov && std::isfinite((*listed_fov)[i]))
          options.fov_deg = (*listed_fov)[i];
        options.fit_distortion = fit_distortion();
        options.distortion_k1 = k1;
        options.false_match_limit = false_match_limit();
        if (last && std::isfinite(t) && std::abs(t - last->t_s) <= prior_gap()) {
          starcamera::AttitudePrior prior;
          const double dt = t - last->t_s;
          Eigen::Matrix3d R = last->q.toRotationMatrix();
          if (rate) R = R * Eigen::AngleAxisd(rate->norm() * dt, rate->normalized()).matrix();
          prior.q_inertial_from_camera = Eigen::Quaterniond(R);
          prior.sigma_deg = prior_sigma() + (rate ? 0.2 * rate->norm() * std::abs(dt) / deg : 0);
          prior.focal_px = last->camera.focal_px;
          options.prior = prior;
        }
        solution = starcamera::solve_frame(extracted.stars, pixels.cols, pixels.rows,
                                           catalogue.get(), *database, options);
        // The predicted smear may be wrong (the rate changed): once more without it.
        if (!solution.solved && smear_length > 0) {
          extraction.smear_px.setZero();
          starcamera::FrameExtraction unsmeared =
              starcamera::extract_stars(pixels, bits, extraction);
          if (unsmeared.flags == 0) {
            CameraSolution retry = starcamera::solve_frame(
                unsmeared.stars, pixels.cols, pixels.rows, catalogue.get(), *database, options);
            if (retry.solved) {
              extracted = std::move(unsmeared);
              solution = std::move(retry);
              smear_length = 0;
            }
          }
        }
        if (!solution.solved) {
          flags |= solution.flags;
          reason = solution.reason;
        }
      } else {
        flags |= extracted.flags;
        reason = extracted.reason;
      }
      star_count = extracted.stars.size();
      std::vector<std::int64_t> bsn_of(extracted.stars.size(), 0);
      std::vector<double> residual_of(extracted.stars.size(), nan);
      for (const auto& m : solution.matches) {
        bsn_of[m.star] = m.bsn;
        residual_of[m.star] = m.residual_arcsec;
      }
      for (std::size_t s = 0; s < extracted.stars.size(); ++s) {
        const auto& star = extracted.stars[s];
        s_frame.push_back(frame_numbers[i]);
        s_x.push_back(star.x_px);
        s_y.push_back(star.y_px);
        s_sx.push_back(star.sigma_x_px);
        s_sy.push_back(star.sigma_y_px);
        s_flux.push_back(star.flux);
        s_snr.push_back(star.snr);
        s_pixels.push_back(star.pixels);
        s_bsn.push_back(bsn_of[s]);
        s_residual.push_back(residual_of[s]);
      }
    }

    a_frame.push_back(frame_numbers[i]);
    a_t_rx.push_back(t_rx);
    a_t.push_back(t);
    a_stars.push_back(static_cast<std::int64_t>(star_count));
    a_smear.push_back(smear_length);
    // A frame that never reached identification has no false-match probability.
    a_probability.push_back(solution.solved || (solution.flags & camera_frame_flag::no_match)
                                ? solution.false_match_probability
                                : nan);
    if (solution.solved && flags == 0) {
      const Eigen::Quaterniond q = solution.q_inertial_from_camera.normalized();
      const starcamera::Pointing pointing = starcamera::pointing_of(q);
      const Eigen::Matrix3d& C = solution.covariance_rad2;
      a_solved.push_back(1);
      a_mode.push_back(solution.mode);
      a_reason.emplace_back();
      a_ra.push_back(pointing.ra_deg);
      a_dec.push_back(pointing.dec_deg);
      a_roll.push_back(pointing.roll_deg);
      a_sigma_cross.push_back(std::sqrt(std::max(0.0, (C(0, 0) + C(1, 1)) / 2)) / arcsec);
      a_sigma_roll.push_back(std::sqrt(std::max(0.0, C(2, 2))) / arcsec);
      a_qw.push_back(q.w());
      a_qx.push_back(q.x());
      a_qy.push_back(q.y());
      a_qz.push_back(q.z());
      a_fov.push_back(solution.camera.fov_deg());
      a_sigma_fov.push_back(solution.sigma_fov_deg);
      a_k1.push_back(solution.camera.k1);
      a_matched.push_back(static_cast<std::int64_t>(solution.matches.size()));
      a_rms.push_back(solution.rms_residual_arcsec);
      ++solved_count;
      if (solution.mode == "tracking") ++tracked_count;
      rms_values.push_back(solution.rms_residual_arcsec);
      matched_values.push_back(static_cast<double>(solution.matches.size()));
      fov_values.push_back(solution.camera.fov_deg());
      if (std::isfinite(t)) {
        before_last = last;
        last = SolvedFrame{t, q, solution.camera, solution.mode == "tracking"};
      }
    } else {
      a_solved.push_back(0);
      a_mode.emplace_back();
      a_reason.push_back(reason);
      for (auto* column : {&a_ra, &a_dec, &a_roll, &a_sigma_cross, &a_sigma_roll, &a_qw, &a_qx,
                           &a_qy, &a_qz, &a_fov, &a_sigma_fov, &a_k1, &a_rms})
        column->push_back(nan);
      a_matched.push_back(0);
      for (const FlagBit& bit : camera_frame_flags())
        if (flags & bit.mask) ++failures[bit.name];
    }
    a_flags.push_back(flags);
  }

  // ---- the log and the outputs ----
  context.info("{} of {} camera frames solved ({} tracking, {} lost in space)", solved_count, n,
               tracked_count, solved_count - tracked_count);
  if (solved_count < n) {
    std::string counts;
    for (const auto& [name, count] : failures)
      counts += fmt::format("{}{} {}", counts.empty() ? "" : ", ", count, name);
    context.warn("{} camera frames flagged and without attitude: {}", n - solved_count, counts);
  }
  if (light_time) trajectory.get()->warn_interpolation_across_gaps(context, a_t, "frame times");

  auto table = std::make_shared<CameraAttitudes>();
  table->set(CameraAttitudes::frame, std::move(a_frame));
  table->set(CameraAttitudes::t_rx_s, std::move(a_t_rx));
  table->set(CameraAttitudes::t_s, std::move(a_t));
  table->set(CameraAttitudes::solved, std::move(a_solved));
  table->set(CameraAttitudes::mode, std::move(a_mode));
  table->set(CameraAttitudes::reason, std::move(a_reason));
  table->set(CameraAttitudes::ra_deg, std::move(a_ra));
  table->set(CameraAttitudes::dec_deg, std::move(a_dec));
  table->set(CameraAttitudes::roll_deg, std::move(a_roll));
  table->set(CameraAttitudes::sigma_cross_arcsec, std::move(a_sigma_cross));
  table->set(CameraAttitudes::sigma_roll_arcsec, std::move(a_sigma_roll));
  table->set(CameraAttitudes::q_w, std::move(a_qw));
  table->set(CameraAttitudes::q_x, std::move(a_qx));
  table->set(CameraAttitudes::q_y, std::move(a_qy));
  table->set(CameraAttitudes::q_z, std::move(a_qz));
  table->set(CameraAttitudes::fov_deg, std::move(a_fov));
  table->set(CameraAttitudes::sigma_fov_deg, std::move(a_sigma_fov));
  table->set(CameraAttitudes::k1, std::move(a_k1));
  table->set(CameraAttitudes::stars, std::move(a_stars));
  table->set(CameraAttitudes::matched, std::move(a_matched));
  table->set(CameraAttitudes::false_match_probability, std::move(a_probability));
  table->set(CameraAttitudes::rms_residual_arcsec, std::move(a_rms));
  table->set(CameraAttitudes::smear_px, std::move(a_smear));
  table->set_flags(std::move(a_flags));
  table->always_write_flags = true;
  table->metadata["frames"] = std::to_string(n);
  table->metadata["solved"] = std::to_string(solved_count);
  table->metadata["quaternion"] = "camera to J2000 (v_I = q v_C)";
  attitudes.put(std::move(table));

  auto star_table = std::make_shared<ImageStars>();
  star_table->set(ImageStars::frame, std::move(s_frame));
  star_table->set(ImageStars::x_px, std::move(s_x));
  star_table->set(ImageStars::y_px, std::move(s_y));
  star_table->set(ImageStars::sigma_x_px, std::move(s_sx));
  star_table->set(ImageStars::sigma_y_px, std::move(s_sy));
  star_table->set(ImageStars::flux, std::move(s_flux));
  star_table->set(ImageStars::snr, std::move(s_snr));
  star_table->set(ImageStars::pixels, std::move(s_pixels));
  star_table->set(ImageStars::bsn, std::move(s_bsn));
  star_table->set(ImageStars::residual_arcsec, std::move(s_residual));
  stars.put(std::move(star_table));

  const auto median = [nan](std::vector<double> values) {
    std::sort(values.begin(), values.end());
    const std::size_t m = values.size();
    return m == 0 ? nan : m % 2 ? values[m / 2] : 0.5 * (values[m / 2 - 1] + values[m / 2]);
  };
  QuantitiesBuilder rows("starsensor.camera_attitude");
  rows.measured("camera_frames", static_cast<double>(n), 0.0, "");
  rows.measured("camera_frames_solved", static_cast<double>(solved_count), 0.0, "");
  if (solved_count > 0) {
    rows.measured("camera_median_matched_stars", median(matched_values), no_value, "");
    rows.measured("camera_median_rms_residual", median(rms_values), no_value, "arcsec");
    rows.measured("camera_median_fov", median(fov_values), no_value, "deg");
  } else {
    rows.undetermined("camera_median_matched_stars", "");
    rows.undetermined("camera_median_rms_residual", "arcsec");
    rows.undetermined("camera_median_fov", "deg");
  }
  quantities.put(rows.build());
}

}  // namespace larmor::starsensor

LARMOR_STAGE(larmor::starsensor::CameraAttitude,
             "starsensor.camera_attitude",
             "Star-camera frames to attitudes: extraction, lost-in-space identification or "
             "tracking against the catalogue, and the attitude with its covariance");
