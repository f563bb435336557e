// Lost-in-space identification and attitude of one star-camera frame
// (plugins/starsensor/README.md, "Star camera: identification and attitude"). 4-star patterns
// of the brightest image stars are looked up in the pattern database by their edge ratios;
// each catalogue pattern found gives a focal length and a rotation (Wahba by SVD), which is
// verified by predicting every catalogue star in the field and asking how likely that many
// matches are by chance. The first credible hypothesis is refined by Ceres. With a prior (the
// previous frame), stars are matched by prediction first.

#include "pattern_solver.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <stdexcept>

#include "camera_attitude_fit.hpp"
#include "larmor/flight/star_camera.hpp"
#include "pattern_database_impl.hpp"

namespace larmor::starcamera {

namespace {

constexpr double deg = std::numbers::pi / 180;
constexpr double arcsec = deg / 3600;
// A centroid without a stated sigma is taken as good to this, pixels.
constexpr double default_centroid_sigma_px = 0.3;
constexpr int edge_pairs[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return 2 * std::asin(std::min(1.0, (a - b).norm() / 2));
}

double focal_of_fov(int width, double fov_deg) {
  return width / (2 * std::tan(fov_deg * deg / 2));
}

// P(X >= k) for X ~ Binomial(n, p), summed in logarithms.
double binomial_tail(int k, int n, double p) {
  if (k <= 0) return 1;
  if (k > n || p <= 0) return 0;
  if (p >= 1) return 1;
  double sum = 0;
  for (int j = k; j <= n; ++j)
    sum += std::exp(std::lgamma(n + 1.0) - std::lgamma(j + 1.0) - std::lgamma(n - j + 1.0) +
                    j * std::log(p) + (n - j) * std::log1p(-p));
  return std::min(1.0, sum);
}

// The image stars the solver uses, brightest first (by flux; the input order breaks ties).
struct ImageStar {
  std::size_t index;  // into the caller's list
  Eigen::Vector2d pixel;
  Eigen::Vector2d sigma;
};

struct Prediction {
  std::uint32_t star;  // into PatternTable::star_vectors
  Eigen::Vector2d pixel;
};

struct Match {
  std::size_t image;   // into Solver::stars
  std::uint32_t star;  // into PatternTable::star_vectors
};

struct Verified {
  bool accepted = false;
  double probability = 1;
  detail::CameraFit fit;
  std::vector<Match> matches;
};

class Solver {
 public:
  Solver(const std::vector<ExtractedStar>& input,
         int width,
         int height,
         const detail::PatternTable& table,
         const SolveOptions& options)
      : table_(table), options_(options), width_(width), height_(height) {
    for (std::size_t i = 0; i < input.size(); ++i) {
      const ExtractedStar& s = input[i];
      if (!std::isfinite(s.x_px) || !std::isfinite(s.y_px)) continue;
      const auto sigma = [](double value) {
        return std::isfinite(value) && value > 0 ? value : default_centroid_sigma_px;
      };
      stars_.push_back({i, {s.x_px, s.y_px}, {sigma(s.sigma_x_px), sigma(s.sigma_y_px)}});
      flux_.push_back(std::isfinite(s.flux) ? s.flux : 0);
    }
    std::vector<std::size_t> order(stars_.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return flux_[a] > flux_[b]; });
    std::vector<ImageStar> sorted;
    for (const std::size_t i : order) sorted.push_back(stars_[i]);
    stars_ = std::move(sorted);
    verification_count_ = std::min(stars_.size(), options.verification_stars);

    const double k1 = options.distortion_k1.value_or(0);
    base_camera_ = CameraIntrinsics::from_fov(width, height, 10, k1);
    if (options.fov_deg) {
      // A known field of view still leaves its quoted value a little uncertain.
      const double f = focal_of_fov(width, *options.fov_deg);
      focal_lo_ = f / 1.015;
      focal_hi_ = f * 1.015;
    } else {
      focal_lo_ = focal_of_fov(width, options.fov_max_deg);
      focal_hi_ = focal_of_fov(width, options.fov_min_deg);
    }
    coarse_radius_px_ = options.coarse_match_fraction * width;
    fine_radius_px_ = options.fine_match_fraction * width;
  }

  CameraSolution solve() {
    CameraSolution solution;
    if (stars_.size() < 4) {
      solution.flags = camera_frame_flag::too_few_stars;
      solution.reason =
          fmt::format("too few stars: {} extracted, a pattern needs 4", stars_.size());
      return solution;
    }
    Verified found;
    std::string mode;
    if (options_.prior) {
      found = track(*options_.prior);
      mode = "tracking";
    }
    if (!found.accepted) {
      found = lost_in_space();
      mode = "lost_in_space";
    }
    if (!found.accepted) {
      solution.flags = camera_frame_flag::no_match;
      solution.false_match_probability = best_probability_;
      solution.reason =
          hypotheses_ == 0
              ? fmt::format(
                    "no credible match: no catalogue pattern fits the {} stars within the field "
                    "of view {:.3g}..{:.3g} deg",
                    stars_.size(), camera(focal_hi_).fov_deg(), camera(focal_lo_).fov_deg())
              : fmt::format(
                    "no credible match: best false-match probability {:.2g} over limit {:.2g} "
                    "({} hypotheses)",
                    best_probability_, options_.false_match_limit, hypotheses_);
      return solution;
    }
    return finish(found, mode);
  }

 private:
  [[nodiscard]] CameraIntrinsics camera(double focal_px) const {
    CameraIntrinsics c = base_camera_;
    c.focal_px = focal_px;
    return c;
  }

  // ---- lost in space ----

  Verified lost_in_space() {
    const std::size_t n = std::min(stars_.size(), options_.pattern_stars);
    // Combinations in order of their faintest member: the brightest stars are tried first,
    // and a faint false star spoils only the combinations that contain it.
    for (std::size_t l = 3; l < n; ++l)
      for (std::size_t k = 2; k < l; ++k)
        for (std::size_t j = 1; j < k; ++j)
          for (std::size_t i = 0; i < j; ++i) {
            Verified v = try_pattern({i, j, k, l});
            if (v.accepted) return v;
          }
    return {};
  }

  Verified try_pattern(const std::array<std::size_t, 4>& members) {
    double max_pixel_edge = 0, max_sigma = 0;
    for (const auto& e : edge_pairs)
      max_pixel_edge = std::max(max_pixel_edge,
                                (stars_[members[e[0]]].pixel - stars_[members[e[1]]].pixel).norm());
    for (const std::size_t m : members) max_sigma = std::max(max_sigma, stars_[m].sigma.maxCoeff());
    // A pattern a few pixels across has ratios the centroid noise decides.
    if (max_pixel_edge < 0.02 * width_) return {};

    // The edge ratios at both ends of the focal-length range bound them for any focal length
    // in it (the gnomonic projection's stretch grows monotonically with the field).
    std::array<double, 5> lo, hi;
    std::array<double, 6> image_edges_mid{};
    double largest_angle_at_long_focal = 0;
    for (const double focal : {focal_lo_, focal_hi_, std::sqrt(focal_lo_ * focal_hi_)}) {
      const CameraIntrinsics c = camera(focal);
      std::array<Eigen::Vector3d, 4> v;
      for (int a = 0; a < 4; ++a)
        v[a] = camera_vector(c, stars_[members[a]].pixel.x(), stars_[members[a]].pixel.y());
      std::array<double, 6> edges;
      for (int e = 0; e < 6; ++e)
        edges[e] = angle_between(v[edge_pairs[e][0]], v[edge_pairs[e][1]]);
      if (focal != focal_lo_ && focal != focal_hi_) {
        image_edges_mid = edges;
        continue;
      }
      if (focal == focal_hi_)
        largest_angle_at_long_focal = *std::max_element(edges.begin(), edges.end());
      std::sort(edges.begin(), edges.end());
      for (int e = 0; e < 5; ++e) {
        const double r = edges[e] / edges[5];
        lo[e] = focal == focal_lo_ ? r : std::min(lo[e], r);
        hi[e] = focal == focal_lo_ ? r : std::max(hi[e], r);
      }
    }
    // The database holds no pattern wider than its largest scale.
    if (largest_angle_at_long_focal > table_.options().fov_max_deg * deg * 1.01) return {};
    const double tolerance =
        options_.ratio_tolerance + 3 * std::numbers::sqrt2 * max_sigma / max_pixel_edge;
    std::array<int, 5> bin_lo, bin_hi;
    std::array<double, 5> ratio_lo, ratio_hi;  // in the stored units, rounding allowed for
    for (int e = 0; e < 5; ++e) {
      lo[e] -= tolerance;
      hi[e] += tolerance;
      bin_lo[e] = table_.bin_of(lo[e]);
      bin_hi[e] = table_.bin_of(hi[e]);
      ratio_lo[e] = lo[e] * detail::ratio_unit - 1;
      ratio_hi[e] = hi[e] * detail::ratio_unit + 1;
    }
    const double max_mid = *std::max_element(image_edges_mid.begin(), image_edges_mid.end());
    for (auto& e : image_edges_mid) e /= max_mid;

    Verified result;
    std::array<int, 5> bins;
    // Every key in the box of bins, nondecreasing as stored keys are (the ratios are sorted).
    const auto visit_keys = [&](auto&& self, int dimension) -> bool {
      if (dimension == 5) {
        bool accepted = false;
        table_.for_each_pattern(table_.key_of(bins), [&](const detail::PatternStars& slot,
                                                         const detail::PatternRatios& ratios) {
          if (accepted) return;
          for (int e = 0; e < 5; ++e)
            if (ratios[e] < ratio_lo[e] || ratios[e] > ratio_hi[e]) return;
          Verified v = try_candidate(members, slot, lo, hi, image_edges_mid, tolerance);
          if (v.accepted) {
            accepted = true;
            result = std::move(v);
          }
        });
        return accepted;
      }
      const int start = std::max(bin_lo[dimension], dimension > 0 ? bins[dimension - 1] : 0);
      for (int b = start; b <= bin_hi[dimension]; ++b) {
        bins[dimension] = b;
        if (self(self, dimension + 1)) return true;
      }
      return false;
    };
    visit_keys(visit_keys, 0);
    return result;
  }

  Verified try_candidate(const std::array<std::size_t, 4>& members,
                         const detail::PatternStars& slot,
                         const std::array<double, 5>& lo,
                         const std::array<double, 5>& hi,
                         const std::array<double, 6>& image_edges,
                         double tolerance) {
    std::array<Eigen::Vector3d, 4> sky;
    for (int a = 0; a < 4; ++a) sky[a] = table_.star_vectors[slot[a]];
    std::array<double, 6> sky_edges;
    for (int e = 0; e < 6; ++e)
      sky_edges[e] = angle_between(sky[edge_pairs[e][0]], sky[edge_pairs[e][1]]);
    std::array<double, 6> sorted = sky_edges;
    std::sort(sorted.begin(), sorted.end());
    for (int e = 0; e < 5; ++e) {
      const double r = sorted[e] / sorted[5];
      if (r < lo[e] || r > hi[e]) return {};
    }
    // Which catalogue star is which image star: the permutation whose six normalised edges
    // agree best (the edge ratios alone do not say).
    std::array<int, 4> permutation{0, 1, 2, 3}, best_permutation{};
    double best_cost = std::numeric_limits<double>::infinity();
    int edge_index[4][4];
    for (int e = 0; e < 6; ++e) {
      edge_index[edge_pairs[e][0]][edge_pairs[e][1]] = e;
      edge_index[edge_pairs[e][1]][edge_pairs[e][0]] = e;
    }
    do {
      double cost = 0;
      for (int e = 0; e < 6; ++e) {
        const int a = permutation[edge_pairs[e][0]], b = permutation[edge_pairs[e][1]];
        const double d = image_edges[e] - sky_edges[edge_index[a][b]] / sorted[5];
        cost += d * d;
      }
      if (cost < best_cost) best_cost = cost, best_permutation = permutation;
    } while (std::next_permutation(permutation.begin(), permutation.end()));
    if (std::sqrt(best_cost / 6) > 3 * tolerance) return {};

    // The focal length that makes the widest image edge as wide as its catalogue edge. The
    // angle is nearly inversely proportional to the focal length, so f <- f angle(f) / target
    // converges in a few steps (to 1e-9 in four over a 20 deg field).
    int widest = 0;
    for (int e = 1; e < 6; ++e)
      if (image_edges[e] > image_edges[widest]) widest = e;
    const ImageStar& s0 = stars_[members[edge_pairs[widest][0]]];
    const ImageStar& s1 = stars_[members[edge_pairs[widest][1]]];
    const double target = sky_edges[edge_index[best_permutation[edge_pairs[widest][0]]]
                                              [best_permutation[edge_pairs[widest][1]]]];
    const auto angle_at = [&](double focal) {
      const CameraIntrinsics c = camera(focal);
      return angle_between(camera_vector(c, s0.pixel.x(), s0.pixel.y()),
                           camera_vector(c, s1.pixel.x(), s1.pixel.y()));
    };
    double focal = std::sqrt(focal_lo_ * focal_hi_);
    for (int iteration = 0; iteration < 6; ++iteration) focal *= angle_at(focal) / target;
    const double slack = 1.005;
    if (!(focal >= focal_lo_ / slack && focal <= focal_hi_ * slack)) return {};

    const CameraIntrinsics c = camera(focal);
    std::vector<Eigen::Vector3d> in_camera, in_sky;
    for (int a = 0; a < 4; ++a) {
      in_camera.push_back(
          camera_vector(c, stars_[members[a]].pixel.x(), stars_[members[a]].pixel.y()));
      in_sky.push_back(sky[best_permutation[a]]);
    }
    const Eigen::Matrix3d R = detail::wahba_svd(in_camera, in_sky);
    // A mirror image has the same edge ratios; its best rotation leaves large residuals.
    for (int a = 0; a < 4; ++a)
      if (angle_between(R * in_camera[a], in_sky[a]) > coarse_radius_px_ / focal) return {};
    return verify(Eigen::Quaterniond(R), c, 4, 1);
  }

  // ---- tracking ----

  Verified track(const AttitudePrior& prior) {
    const double focal = prior.focal_px > 0 ? prior.focal_px : std::sqrt(focal_lo_ * focal_hi_);
    const CameraIntrinsics c = camera(focal);
    const double radius_px = std::max(coarse_radius_px_, prior.sigma_deg * deg * focal);
    const std::vector<Prediction> predicted = predict(prior.q_inertial_from_camera, c, radius_px);
    // Candidate pairs: every prediction near an image star.
    std::vector<Match> candidates;
    for (std::size_t i = 0; i < verification_count_; ++i)
      for (const Prediction& p : predicted)
        if ((p.pixel - stars_[i].pixel).norm() <= radius_px) candidates.push_back({i, p.star});
    if (candidates.size() < 3) return {};
    // Pairs of candidates are consistent when the image and the sky agree on their separation
    // (rotation-free); the largest mutually consistent set is grown greedily from the best.
    const double focal_spread = prior.focal_px > 0 ? 0.003 : (focal_hi_ - focal_lo_) / focal;
    std::vector<Eigen::Vector3d> directions(verification_count_);
    for (std::size_t i = 0; i < verification_count_; ++i)
      directions[i] = camera_vector(c, stars_[i].pixel.x(), stars_[i].pixel.y());
    const auto consistent = [&](const Match& a, const Match& b) {
      if (a.image == b.image || a.star == b.star) return false;
      const double image_angle = angle_between(directions[a.image], directions[b.image]);
      const double sky_angle =
          angle_between(table_.star_vectors[a.star], table_.star_vectors[b.star]);
      return std::abs(image_angle - sky_angle) <=
             2 * coarse_radius_px_ / focal + focal_spread * sky_angle;
    };
    const std::size_t n = candidates.size();
    std::vector<int> votes(n, 0);
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t b = a + 1; b < n; ++b)
        if (consistent(candidates[a], candidates[b])) ++votes[a], ++votes[b];
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return votes[a] > votes[b]; });
    std::vector<Match> chosen;
    for (const std::size_t a : order) {
      if (votes[a] < 2) break;
      if (std::all_of(chosen.begin(), chosen.end(),
                      [&](const Match& m) { return consistent(m, candidates[a]); }))
        chosen.push_back(candidates[a]);
    }
    if (chosen.size() < 3) return {};
    std::vector<Eigen::Vector3d> in_camera, in_sky;
    for (const Match& m : chosen) {
      in_camera.push_back(directions[m.image]);
      in_sky.push_back(table_.star_vectors[m.star]);
    }
    const Eigen::Matrix3d R = detail::wahba_svd(in_camera, in_sky);
    // Two stars fix a rotation; every candidate pair was a way to be wrong.
    return verify(Eigen::Quaterniond(R), c, 2, static_cast<int>(n));
  }

  // ---- verification ----

  // Every catalogue star whose pixel falls on the sensor (or within margin_px beyond it).
  [[nodiscard]] std::vector<Prediction> predict(const Eigen::Quaterniond& q,
                                                const CameraIntrinsics& c,
                                                double margin_px = 0) const {
    const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
    const double half_diagonal_px = 0.5 * std::hypot(c.width, c.height) + margin_px;
    const double radius = std::atan(half_diagonal_px / c.focal_px) * 1.1 + 0.5 * deg;
    std::vector<Prediction> predicted;
    table_.star_grid.for_each_near(R.col(2), radius, [&](std::uint32_t s) {
      const Eigen::Vector3d v = R.transpose() * table_.star_vectors[s];
      if (v.z() < std::cos(radius)) return;
      const auto pixel = pixel_of(c, v);
      if (pixel && inside(c, *pixel, -margin_px)) predicted.push_back({s, *pixel});
    });
    return predicted;
  }

  // One-to-one matches of predictions to the verification stars, nearest pairs first.
  [[nodiscard]] std::vector<Match> match(const std::vector<Prediction>& predicted,
                                         double radius_px) const {
    struct Pair {
      double distance;
      std::size_t image, prediction;
    };
    std::vector<Pair> pairs;
    for (std::size_t p = 0; p < predicted.size(); ++p)
      for (std::size_t i = 0; i < verification_count_; ++i) {
        const double d = (predicted[p].pixel - stars_[i].pixel).norm();
        if (d <= radius_px) pairs.push_back({d, i, p});
      }
    std::sort(pairs.begin(), pairs.end(),
              [](const Pair& a, const Pair& b) { return a.distance < b.distance; });
    std::vector<char> image_used(verification_count_, 0), prediction_used(predicted.size(), 0);
    std::vector<Match> matches;
    for (const Pair& pair : pairs) {
      if (image_used[pair.image] || prediction_used[pair.prediction]) continue;
      image_used[pair.image] = prediction_used[pair.prediction] = 1;
      matches.push_back({pair.image, predicted[pair.prediction].star});
    }
    return matches;
  }

  // The probability that a wrong attitude matches `matched` of the verification stars within
  // radius_px: each of the stars beyond the `fixing` ones that fixed the hypothesis falls
  // within the radius of one of the predicted stars with the chance of their covered share
  // of the image; times the hypotheses tried so far.
  [[nodiscard]] double chance_probability(std::size_t matched,
                                          std::size_t predicted,
                                          double radius_px,
                                          int fixing) const {
    const double covered = predicted * std::numbers::pi * radius_px * radius_px /
                           (static_cast<double>(width_) * height_);
    const double tail =
        binomial_tail(static_cast<int>(matched) - fixing,
                      static_cast<int>(verification_count_) - fixing, std::min(1.0, covered));
    return std::min(1.0, hypotheses_ * tail);
  }

  [[nodiscard]] detail::CameraFit fit(const std::vector<Match>& matches,
                                      const Eigen::Quaterniond& q,
                                      const CameraIntrinsics& c) const {
    std::vector<detail::FitObservation> observations;
    for (const Match& m : matches)
      observations.push_back(
          {stars_[m.image].pixel, stars_[m.image].sigma, table_.star_vectors[m.star]});
    const bool fit_focal = options_.fit_focal_length && matches.size() >= 3;
    const bool fit_k1 = options_.fit_distortion && matches.size() >= 6;
    return detail::fit_camera(observations, q, c, fit_focal, fit_k1);
  }

  Verified verify(const Eigen::Quaterniond& q, const CameraIntrinsics& c, int fixing, int tried) {
    hypotheses_ += tried;
    Verified v;
    const std::vector<Prediction> coarse_predicted = predict(q, c);
    const std::vector<Match> coarse = match(coarse_predicted, coarse_radius_px_);
    v.probability =
        chance_probability(coarse.size(), coarse_predicted.size(), coarse_radius_px_, fixing);
    best_probability_ = std::min(best_probability_, v.probability);
    // Two matches beyond those that fixed the attitude are the least that can be credible.
    if (static_cast<int>(coarse.size()) < fixing + 2) return v;
    v.fit = fit(coarse, q, c);
    // The fit moves the field a little: match again, tightly, and fit again. The radius is
    // four times the RMS residual of the coarse matches, within 1 px and fine_match_fraction
    // of the width: tight where the centroids and the model are good.
    double radius_px = fine_radius_px_;
    {
      double sum_square = 0;
      const Eigen::Matrix3d R = v.fit.q_inertial_from_camera.toRotationMatrix();
      for (const Match& m : coarse) {
        const auto pixel = pixel_of(v.fit.camera, R.transpose() * table_.star_vectors[m.star]);
        if (pixel) sum_square += (*pixel - stars_[m.image].pixel).squaredNorm();
      }
      radius_px = std::clamp(4 * std::sqrt(sum_square / coarse.size()), 1.0, fine_radius_px_);
    }
    for (int pass = 0; pass < 2; ++pass) {
      const std::vector<Prediction> predicted = predict(v.fit.q_inertial_from_camera, v.fit.camera);
      v.matches = match(predicted, radius_px);
      v.probability = chance_probability(v.matches.size(), predicted.size(), radius_px, fixing);
      if (static_cast<int>(v.matches.size()) < fixing + 2) break;
      v.fit = fit(v.matches, v.fit.q_inertial_from_camera, v.fit.camera);
    }
    best_probability_ = std::min(best_probability_, v.probability);
    const double fov = v.fit.camera.fov_deg();
    const bool fov_in_range = v.fit.camera.focal_px >= focal_lo_ / 1.01 &&
                              v.fit.camera.focal_px <= focal_hi_ * 1.01 && std::isfinite(fov);
    v.accepted = fov_in_range && static_cast<int>(v.matches.size()) >= fixing + 2 &&
                 v.probability <= options_.false_match_limit;
    return v;
  }

  CameraSolution finish(const Verified& found, const std::string& mode) const {
    CameraSolution solution;
    solution.solved = true;
    solution.mode = mode;
    solution.q_inertial_from_camera = found.fit.q_inertial_from_camera;
    solution.camera = found.fit.camera;
    solution.covariance_rad2 = found.fit.covariance_rad2;
    const double a = width_ / 2.0, f = found.fit.camera.focal_px;
    solution.sigma_fov_deg = 2 * a / (f * f + a * a) * found.fit.sigma_focal_px / deg;
    solution.false_match_probability = found.probability;
    const Eigen::Matrix3d R = found.fit.q_inertial_from_camera.toRotationMatrix();
    double sum_square = 0;
    for (const Match& m : found.matches) {
      const ImageStar& s = stars_[m.image];
      const Eigen::Vector3d observed = camera_vector(found.fit.camera, s.pixel.x(), s.pixel.y());
      const double residual = angle_between(R * observed, table_.star_vectors[m.star]) / arcsec;
      sum_square += residual * residual;
      solution.matches.push_back({s.index, 0, residual});
      solution.matches.back().bsn = static_cast<std::int64_t>(m.star);  // row, mapped below
    }
    solution.rms_residual_arcsec =
        found.matches.empty() ? 0 : std::sqrt(sum_square / found.matches.size());
    return solution;
  }

  const detail::PatternTable& table_;
  const SolveOptions& options_;
  int width_, height_;
  std::vector<ImageStar> stars_;
  std::vector<double> flux_;
  std::size_t verification_count_ = 0;
  CameraIntrinsics base_camera_;
  double focal_lo_ = 0, focal_hi_ = 0;  // px: the widest and the narrowest field
  double coarse_radius_px_ = 0, fine_radius_px_ = 0;
  int hypotheses_ = 0;
  double best_probability_ = 1;
};

}  // namespace

CameraSolution solve_frame(const std::vector<ExtractedStar>& stars,
                           int width,
                           int height,
                           const StarCatalogue& catalogue,
                           const PatternDatabase& database,
                           const SolveOptions& options) {
  const auto* table = dynamic_cast<const detail::PatternTable*>(&database);
  if (table == nullptr) throw std::invalid_argument("solve_frame: not a pattern database");
  if (table->catalogue_rows != catalogue.rows())
    throw std::invalid_argument(fmt::format(
        "solve_frame: the pattern database was built from a catalogue of {} rows, not this one "
        "of {}",
        table->catalogue_rows, catalogue.rows()));
  if (width <= 0 || height <= 0)
    throw std::invalid_argument(fmt::format("solve_frame: image size {}x{}", width, height));
  Solver solver(stars, width, height, *table, options);
  CameraSolution solution = solver.solve();
  const auto bsn = catalogue[StarCatalogue::bsn];
  for (StarMatch& m : solution.matches)
    m.bsn = bsn[table->star_rows[static_cast<std::size_t>(m.bsn)]];
  return solution;
}

}  // namespace larmor::starcamera
