// The pattern database of the star camera's lost-in-space identification
// (plugins/starsensor/README.md, "Star camera: identification and attitude"): 4-star patterns
// of catalogue stars keyed by their five sorted edge ratios, in an open-addressing hash table,
// built for a field-of-view range and cached on disk.

#include <fmt/format.h>
#include <openssl/evp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <unordered_set>

#include "larmor/atomic_file.hpp"
#include "pattern_database_impl.hpp"

namespace larmor::starcamera {

namespace {

constexpr double deg = std::numbers::pi / 180;
constexpr std::string_view cache_magic = "larmor-star-patterns 3";
// Pattern stars are stored as 16-bit indices: a catalogue is cut to its brightest this many.
constexpr std::size_t max_database_stars = 65535;

std::string sha256_hex(const void* data, std::size_t size) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_MD_CTX* context = EVP_MD_CTX_new();
  EVP_DigestInit_ex(context, EVP_sha256(), nullptr);
  EVP_DigestUpdate(context, data, size);
  EVP_DigestFinal_ex(context, digest, &length);
  EVP_MD_CTX_free(context);
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) hex += fmt::format("{:02x}", digest[i]);
  return hex;
}

Eigen::Vector3d unit_vector(double ra_deg, double de_deg) {
  const double a = ra_deg * deg, d = de_deg * deg;
  return {std::cos(d) * std::cos(a), std::cos(d) * std::sin(a), std::sin(d)};
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return 2 * std::asin(std::min(1.0, (a - b).norm() / 2));
}

// The catalogue rows a database uses (finite, to the faintest magnitude), brightest first.
std::vector<std::uint32_t> usable_rows(const StarCatalogue& catalogue, double faintest_V_mag) {
  const auto V = catalogue[StarCatalogue::V_mag];
  const auto ra = catalogue[StarCatalogue::ra_deg];
  const auto de = catalogue[StarCatalogue::de_deg];
  std::vector<std::uint32_t> rows;
  for (std::size_t row = 0; row < catalogue.rows(); ++row)
    if (std::isfinite(V[row]) && std::isfinite(ra[row]) && std::isfinite(de[row]) &&
        V[row] <= faintest_V_mag)
      rows.push_back(static_cast<std::uint32_t>(row));
  std::stable_sort(rows.begin(), rows.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return V[a] < V[b]; });
  if (rows.size() > max_database_stars) rows.resize(max_database_stars);
  return rows;
}

// SHA-256 of the rows used: row index, BSC number, RA, Dec and V of each, in order.
std::string catalogue_hash(const StarCatalogue& catalogue, const std::vector<std::uint32_t>& rows) {
  const auto bsn = catalogue[StarCatalogue::bsn];
  const auto V = catalogue[StarCatalogue::V_mag];
  const auto ra = catalogue[StarCatalogue::ra_deg];
  const auto de = catalogue[StarCatalogue::de_deg];
  std::string bytes;
  bytes.reserve(rows.size() * 36);
  const auto append = [&bytes](const auto& value) {
    bytes.append(reinterpret_cast<const char*>(&value), sizeof value);
  };
  for (const std::uint32_t row : rows) {
    append(row);
    append(bsn[row]);
    append(ra[row]);
    append(de[row]);
    append(V[row]);
  }
  return sha256_hex(bytes.data(), bytes.size());
}

std::string options_text(const PatternDatabaseOptions& o) {
  return fmt::format(
      "fov_min_deg={:.9g} fov_max_deg={:.9g} faintest_V_mag={:.9g} pattern_stars_per_fov={} "
      "ratio_bins={} max_edge_fraction={:.9g} scale_step=sqrt2",
      o.fov_min_deg, o.fov_max_deg, o.faintest_V_mag, o.pattern_stars_per_fov, o.ratio_bins,
      o.max_edge_fraction);
}

void check_options(const PatternDatabaseOptions& o) {
  if (!(o.fov_min_deg > 0 && o.fov_max_deg >= o.fov_min_deg && o.fov_max_deg < 90))
    throw std::invalid_argument(
        fmt::format("pattern database: field-of-view range {}..{} deg is not 0 < min <= max < 90",
                    o.fov_min_deg, o.fov_max_deg));
  if (o.pattern_stars_per_fov < 4)
    throw std::invalid_argument(
        fmt::format("pattern database: pattern_stars_per_fov {} is below the 4 a pattern needs",
                    o.pattern_stars_per_fov));
  if (o.ratio_bins < 4 || o.ratio_bins > 63)
    throw std::invalid_argument(
        fmt::format("pattern database: ratio_bins {} is outside 4..63", o.ratio_bins));
}

// The scales of the database: fov_max, fov_max/sqrt2, ... down to the first at or below
// fov_min, so that any field in the range has a scale between it and sqrt2 times smaller.
std::vector<double> scales_deg(const PatternDatabaseOptions& o) {
  std::vector<double> scales;
  for (double scale = o.fov_max_deg;; scale /= std::numbers::sqrt2) {
    scales.push_back(scale);
    if (scale <= o.fov_min_deg * (1 + 1e-9)) break;
  }
  return scales;
}

void fill_stars(detail::PatternTable& table,
                const StarCatalogue& catalogue,
                std::vector<std::uint32_t> rows) {
  const auto ra = catalogue[StarCatalogue::ra_deg];
  const auto de = catalogue[StarCatalogue::de_deg];
  table.star_rows = std::move(rows);
  table.star_vectors.clear();
  for (const std::uint32_t row : table.star_rows)
    table.star_vectors.push_back(unit_vector(ra[row], de[row]));
  table.star_grid = detail::SphereGrid(table.star_vectors, 0.05);
  table.catalogue_rows = catalogue.rows();
}

struct Pattern {
  std::uint32_t key;
  detail::PatternStars stars;
  detail::PatternRatios ratios;
};

void build_patterns(detail::PatternTable& table) {
  const PatternDatabaseOptions& o = table.options_;
  const std::size_t n = table.star_vectors.size();
  std::vector<Pattern> patterns;
  std::unordered_set<std::uint64_t> seen;
  std::vector<char> is_pattern_star(n, 0);
  std::vector<int> kept_position(n, -1);
  for (const double scale : scales_deg(o)) {
    // Brightest first, a star is kept while fewer than pattern_stars_per_fov kept stars lie
    // within scale/2: the brightest stars of every field of this size.
    const double thinning_radius = scale / 2 * deg;
    std::vector<std::uint32_t> kept;
    std::fill(kept_position.begin(), kept_position.end(), -1);
    for (std::uint32_t s = 0; s < n; ++s) {
      int near = 0;
      table.star_grid.for_each_near(table.star_vectors[s], thinning_radius, [&](std::uint32_t t) {
        if (kept_position[t] >= 0 &&
            angle_between(table.star_vectors[s], table.star_vectors[t]) <= thinning_radius)
          ++near;
      });
      if (near < o.pattern_stars_per_fov) {
        kept_position[s] = static_cast<int>(kept.size());
        kept.push_back(s);
      }
    }
    // Every 4-set of kept stars that fits the short side of a 4:3 field of this size.
    const double max_edge = o.max_edge_fraction * scale * deg;
    std::vector<std::uint32_t> neighbours;
    for (const std::uint32_t a : kept) {
      neighbours.clear();
      table.star_grid.for_each_near(table.star_vectors[a], max_edge, [&](std::uint32_t t) {
        if (kept_position[t] > kept_position[a] &&
            angle_between(table.star_vectors[a], table.star_vectors[t]) <= max_edge)
          neighbours.push_back(t);
      });
      const std::size_t m = neighbours.size();
      for (std::size_t i = 0; i < m; ++i)
        for (std::size_t j = i + 1; j < m; ++j) {
          const auto& vi = table.star_vectors[neighbours[i]];
          const auto& vj = table.star_vectors[neighbours[j]];
          const double eij = angle_between(vi, vj);
          if (eij > max_edge) continue;
          for (std::size_t k = j + 1; k < m; ++k) {
            const auto& vk = table.star_vectors[neighbours[k]];
            const double eik = angle_between(vi, vk), ejk = angle_between(vj, vk);
            if (eik > max_edge || ejk > max_edge) continue;
            std::array<std::uint16_t, 4> stars{static_cast<std::uint16_t>(a),
                                               static_cast<std::uint16_t>(neighbours[i]),
                                               static_cast<std::uint16_t>(neighbours[j]),
                                               static_cast<std::uint16_t>(neighbours[k])};
            std::array<std::uint16_t, 4> sorted = stars;
            std::sort(sorted.begin(), sorted.end());
            std::uint64_t id = 0;
            for (const auto s : sorted) id = (id << 16) | s;
            if (!seen.insert(id).second) continue;
            const auto& va = table.star_vectors[a];
            std::array<double, 6> edges{
                angle_between(va, vi), angle_between(va, vj), angle_between(va, vk), eij, eik, ejk};
            std::sort(edges.begin(), edges.end());
            if (!(edges[5] > 0)) continue;
            std::array<int, 5> bins;
            detail::PatternRatios ratios;
            for (int e = 0; e < 5; ++e) {
              bins[e] = table.bin_of(edges[e] / edges[5]);
              ratios[e] =
                  static_cast<std::uint16_t>(std::lround(edges[e] / edges[5] * detail::ratio_unit));
            }
            patterns.push_back({table.key_of(bins), stars, ratios});
            for (const auto s : stars) is_pattern_star[s] = 1;
          }
        }
    }
  }
  std::sort(patterns.begin(), patterns.end(),
            [](const Pattern& a, const Pattern& b) { return a.key < b.key; });
  table.patterns_by_key.clear();
  table.patterns_by_key.reserve(patterns.size());
  table.ratios_by_key.clear();
  table.ratios_by_key.reserve(patterns.size());
  std::vector<detail::KeySlot> keys;
  for (const Pattern& p : patterns) {
    if (keys.empty() || keys.back().key != p.key)
      keys.push_back({p.key, static_cast<std::uint32_t>(table.patterns_by_key.size()), 0});
    ++keys.back().count;
    table.patterns_by_key.push_back(p.stars);
    table.ratios_by_key.push_back(p.ratios);
  }
  std::size_t slots = 1;
  while (slots < 2 * keys.size() + 2) slots *= 2;
  table.slots.assign(slots, detail::KeySlot{});
  const std::size_t mask = slots - 1;
  for (const detail::KeySlot& k : keys) {
    std::size_t slot = table.home_slot(k.key);
    while (table.slots[slot].key != detail::KeySlot::empty_key) slot = (slot + 1) & mask;
    table.slots[slot] = k;
  }
  table.pattern_count_ = patterns.size();
  table.pattern_stars.clear();
  for (std::uint32_t s = 0; s < n; ++s)
    if (is_pattern_star[s]) table.pattern_stars.push_back(s);
}

// ---- the cache file: a text header, a blank line, then the binary payload ----

std::string payload_of(const detail::PatternTable& table) {
  std::string payload;
  payload.reserve(table.star_rows.size() * 4 + table.slots.size() * 12 +
                  table.patterns_by_key.size() * 18);
  const auto append = [&payload](const auto& value) {
    payload.append(reinterpret_cast<const char*>(&value), sizeof value);
  };
  for (const std::uint32_t row : table.star_rows) append(row);
  for (const auto& slot : table.slots) {
    append(slot.key);
    append(slot.first);
    append(slot.count);
  }
  for (const auto& stars : table.patterns_by_key)
    for (const auto s : stars) append(s);
  for (const auto& ratios : table.ratios_by_key)
    for (const auto r : ratios) append(r);
  return payload;
}

std::string cache_file_content(const detail::PatternTable& table) {
  const std::string payload = payload_of(table);
  std::string content = fmt::format(
      "{}\ncatalogue_sha256 {}\noptions {}\nstars {}\nslots {}\npatterns {}\npayload_sha256 "
      "{}\n\n",
      cache_magic, table.catalogue_sha256, options_text(table.options_), table.star_rows.size(),
      table.slots.size(), table.pattern_count_, sha256_hex(payload.data(), payload.size()));
  return content + payload;
}

// Reads a cache file into `table` (whose options, catalogue hash and rows are set); returns
// the reason it cannot be used, empty on success.
std::string load_cache(const std::filesystem::path& file,
                       const std::vector<std::uint32_t>& expected_rows,
                       detail::PatternTable& table) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return "cannot be opened";
  std::string content(static_cast<std::size_t>(std::filesystem::file_size(file)), '\0');
  in.read(content.data(), static_cast<std::streamsize>(content.size()));
  if (in.gcount() != static_cast<std::streamsize>(content.size())) return "cannot be read";
  const std::size_t header_end = content.find("\n\n");
  if (header_end == std::string::npos) return "has no header";
  std::istringstream header(content.substr(0, header_end));
  std::string line, magic, catalogue, options, payload_hash;
  std::size_t stars = 0, slots = 0, patterns = 0;
  std::getline(header, magic);
  if (magic != cache_magic) return "is not a pattern database of this version";
  while (std::getline(header, line)) {
    const std::size_t space = line.find(' ');
    if (space == std::string::npos) return "has a malformed header line";
    const std::string name = line.substr(0, space), value = line.substr(space + 1);
    try {
      if (name == "catalogue_sha256") catalogue = value;
      if (name == "options") options = value;
      if (name == "payload_sha256") payload_hash = value;
      if (name == "stars") stars = std::stoull(value);
      if (name == "slots") slots = std::stoull(value);
      if (name == "patterns") patterns = std::stoull(value);
    } catch (const std::exception&) {
      return fmt::format("has a malformed header value '{}'", line);
    }
  }
  if (catalogue != table.catalogue_sha256) return "was built from another catalogue";
  if (options != options_text(table.options_)) return "was built with other options";
  const std::string_view payload = std::string_view(content).substr(header_end + 2);
  if (stars != expected_rows.size() || slots == 0 || (slots & (slots - 1)) != 0 ||
      payload.size() != stars * 4 + slots * 12 + patterns * 18)
    return "is truncated or has inconsistent sizes";
  if (sha256_hex(payload.data(), payload.size()) != payload_hash)
    return "is corrupt (payload hash mismatch)";
  const char* p = payload.data();
  const auto read = [&p](auto& value) {
    std::memcpy(&value, p, sizeof value);
    p += sizeof value;
  };
  for (std::size_t i = 0; i < stars; ++i) {
    std::uint32_t row;
    read(row);
    if (row != expected_rows[i]) return "indexes other catalogue rows";
  }
  table.slots.resize(slots);
  std::size_t counted = 0;
  for (auto& slot : table.slots) {
    read(slot.key);
    read(slot.first);
    read(slot.count);
    if (slot.key == detail::KeySlot::empty_key) continue;
    if (std::size_t{slot.first} + slot.count > patterns)
      return "is corrupt (a key's patterns out of range)";
    counted += slot.count;
  }
  if (counted != patterns) return "is corrupt (pattern count)";
  table.patterns_by_key.resize(patterns);
  for (auto& pattern : table.patterns_by_key)
    for (auto& s : pattern) {
      read(s);
      if (s >= stars) return "is corrupt (a star index out of range)";
    }
  table.ratios_by_key.resize(patterns);
  for (auto& ratios : table.ratios_by_key)
    for (auto& r : ratios) read(r);
  table.pattern_count_ = patterns;
  return {};
}

}  // namespace

namespace detail {

SphereGrid::SphereGrid(const std::vector<Eigen::Vector3d>& vectors, double cell_size)
    : cells_(static_cast<int>(std::ceil(2 / cell_size))), cell_size_(cell_size) {
  std::vector<int> cell_of(vectors.size());
  start_.assign(static_cast<std::size_t>(cells_) * cells_ * cells_ + 1, 0);
  for (std::size_t i = 0; i < vectors.size(); ++i) {
    const Eigen::Vector3d& v = vectors[i];
    cell_of[i] = cell_index(coordinate_cell(v.x()), coordinate_cell(v.y()), coordinate_cell(v.z()));
    ++start_[cell_of[i] + 1];
  }
  for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
  members_.resize(vectors.size());
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < vectors.size(); ++i)
    members_[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
}

int SphereGrid::coordinate_cell(double c) const {
  return std::clamp(static_cast<int>(std::floor((c + 1) / cell_size_)), 0, cells_ - 1);
}

std::uint32_t PatternTable::key_of(const std::array<int, 5>& bins) const {
  std::uint32_t key = 0;
  for (const int b : bins) key = (key << 6) | static_cast<std::uint32_t>(b);
  return key;
}

int PatternTable::bin_of(double ratio) const {
  return std::clamp(static_cast<int>(std::floor(ratio * options_.ratio_bins)), 0,
                    options_.ratio_bins - 1);
}

}  // namespace detail

std::filesystem::path PatternDatabase::default_cache_dir() {
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg != '\0')
    return std::filesystem::path(xdg) / "larmor";
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0')
    return std::filesystem::path(home) / ".cache" / "larmor";
  return std::filesystem::temp_directory_path() / "larmor-cache";
}

std::shared_ptr<const PatternDatabase> PatternDatabase::build_or_load(
    const StarCatalogue& catalogue,
    const PatternDatabaseOptions& options,
    const std::filesystem::path& cache_dir,
    const std::function<void(const std::string&)>& log) {
  check_options(options);
  const auto note = [&log](const std::string& text) {
    if (log) log(text);
  };
  auto table = std::make_shared<detail::PatternTable>();
  table->options_ = options;
  std::vector<std::uint32_t> rows = usable_rows(catalogue, options.faintest_V_mag);
  if (rows.size() < 4)
    throw std::invalid_argument(fmt::format(
        "pattern database: the catalogue has {} usable stars to V {}, a pattern needs 4",
        rows.size(), options.faintest_V_mag));
  table->catalogue_sha256 = catalogue_hash(catalogue, rows);
  const std::string options_hash =
      sha256_hex(options_text(options).data(), options_text(options).size());
  const std::filesystem::path file =
      cache_dir.empty() ? std::filesystem::path()
                        : cache_dir / fmt::format("star_patterns_{}_{}.bin",
                                                  table->catalogue_sha256.substr(0, 16),
                                                  options_hash.substr(0, 16));
  if (!file.empty() && std::filesystem::exists(file)) {
    const std::string why_not = load_cache(file, rows, *table);
    if (why_not.empty()) {
      fill_stars(*table, catalogue, std::move(rows));
      table->loaded_from_cache_ = true;
      note(fmt::format("pattern database: {} patterns loaded from {}", table->pattern_count_,
                       file.string()));
      return table;
    }
    note(fmt::format("pattern database: the cache file {} {}; rebuilding it", file.string(),
                     why_not));
  }
  const auto start = std::chrono::steady_clock::now();
  fill_stars(*table, catalogue, std::move(rows));
  build_patterns(*table);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::string where = "not cached (no cache folder)";
  if (!file.empty()) {
    try {
      std::filesystem::create_directories(cache_dir);
      const std::string content = cache_file_content(*table);
      write_file_atomically(file, content);
      where = fmt::format("cached in {} ({:.1f} MB)", file.string(), content.size() / 1e6);
    } catch (const std::exception& error) {
      where = fmt::format("not cached: {}", error.what());
    }
  }
  note(fmt::format(
      "pattern database: built {} patterns of {} pattern stars ({} stars to V {}, fov {}..{} "
      "deg) in {:.2f} s; {}",
      table->pattern_count_, table->pattern_stars.size(), table->star_rows.size(),
      options.faintest_V_mag, options.fov_min_deg, options.fov_max_deg, seconds, where));
  return table;
}

}  // namespace larmor::starcamera
