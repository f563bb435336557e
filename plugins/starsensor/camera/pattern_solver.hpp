#pragma once
// Lost-in-space identification and attitude of one star-camera frame
// (plugins/starsensor/README.md, "Star camera"): 4-star patterns with edge ratios as in Tetra,
// hashed once per catalogue and field-of-view range and cached on disk; verification by the
// probability that the match is chance; an optional prior (the previous frame) for tracking;
// Wahba's problem by SVD, refined with the focal length (and first-order distortion if wanted)
// by Ceres, with covariance.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "camera_model.hpp"
#include "extraction.hpp"
#include "larmor/flight/stars.hpp"

namespace larmor::starcamera {

struct PatternDatabaseOptions {
  double fov_min_deg = 5, fov_max_deg = 20;  // the fields of view the patterns must serve
  double faintest_V_mag = 6.5;               // stars taken into patterns and verification
  // Pattern stars per field: at each scale F (fov_max_deg down to fov_min_deg in steps of
  // sqrt 2), the brightest stars are kept while fewer than this many kept stars lie within F/2.
  int pattern_stars_per_fov = 8;
  int ratio_bins = 50;  // quantisation of each edge ratio in [0, 1] (at most 63)
  // A pattern's widest edge is at most this fraction of its scale (0.75: the short side of a
  // 4:3 field of that size).
  double max_edge_fraction = 0.75;
};

class PatternDatabase {
 public:
  // Builds the database, or loads it from cache_dir when a file there was built from a
  // catalogue with the same content hash and the same options (the key is in its name and
  // header). A cache that cannot be written is a note in `log`, not an error.
  static std::shared_ptr<const PatternDatabase> build_or_load(
      const StarCatalogue& catalogue,
      const PatternDatabaseOptions& options,
      const std::filesystem::path& cache_dir,
      const std::function<void(const std::string&)>& log);
  // The cache folder: $XDG_CACHE_HOME/larmor, else $HOME/.cache/larmor.
  static std::filesystem::path default_cache_dir();

  virtual ~PatternDatabase() = default;
  [[nodiscard]] virtual const PatternDatabaseOptions& options() const = 0;
  [[nodiscard]] virtual std::size_t patterns() const = 0;
  [[nodiscard]] virtual bool loaded_from_cache() const = 0;
};

struct AttitudePrior {
  Eigen::Quaterniond q_inertial_from_camera;  // predicted for this frame
  double sigma_deg = 0.5;                     // how far off it may be
  double focal_px = 0;                        // the last fitted focal length
};

struct SolveOptions {
  double fov_min_deg = 5, fov_max_deg = 20;  // searched when fov_deg is not given
  std::optional<double> fov_deg;             // known horizontal field of view
  bool fit_focal_length = true;
  bool fit_distortion = false;
  std::optional<double> distortion_k1;  // known distortion (held unless fitted)
  double false_match_limit = 1e-9;      // a match more likely chance than this is refused
  std::optional<AttitudePrior> prior;   // tracking: tried first, lost in space if it fails
  std::size_t pattern_stars = 30;       // the brightest image stars combined into patterns
  std::size_t verification_stars = 50;  // the brightest image stars matched in verification
  double ratio_tolerance = 0.004;       // edge-ratio error allowed besides the centroid noise
  // Match radii as fractions of the image width: the coarse one checks a pattern's attitude,
  // the fine one (after the fit) gives the matches and their false-match probability.
  double coarse_match_fraction = 0.01;
  double fine_match_fraction = 0.003;
};

struct StarMatch {
  std::size_t star = 0;        // index into the extracted stars
  std::int64_t bsn = 0;        // catalogue star
  double residual_arcsec = 0;  // observed minus fitted direction
};

struct CameraSolution {
  bool solved = false;
  std::string reason;       // why not, when not solved
  std::uint32_t flags = 0;  // camera_frame_flag::too_few_stars / no_match
  std::string mode;         // "lost_in_space" or "tracking"
  Eigen::Quaterniond q_inertial_from_camera = Eigen::Quaterniond::Identity();
  CameraIntrinsics camera;  // with the fitted focal length (and k1)
  Eigen::Matrix3d covariance_rad2 = Eigen::Matrix3d::Zero();  // small rotations about x_C, y_C, z_C
  double sigma_fov_deg = 0;
  double false_match_probability = 1;
  double rms_residual_arcsec = 0;
  std::vector<StarMatch> matches;
};

CameraSolution solve_frame(const std::vector<ExtractedStar>& stars,
                           int width,
                           int height,
                           const StarCatalogue& catalogue,
                           const PatternDatabase& database,
                           const SolveOptions& options);

}  // namespace larmor::starcamera
