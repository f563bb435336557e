// truth_camera.csv of a simulated flight with a star camera (plugins/starsensor/README.md,
// "Star camera: the despun phase and the attitude history"): one row per frame, the true
// camera-to-J2000 quaternion and pointing, and optionally the body-to-J2000 quaternion and the
// body rates. It is the simulator's own output, so any bad row is an error naming file:line.

#include <fmt/format.h>

#include <optional>

#include "larmor/csv.hpp"
#include "larmor/flight/star_camera.hpp"
#include "readers.hpp"

namespace larmor::telemetry {

namespace fs = std::filesystem;

std::shared_ptr<TruthCamera> read_truth_camera(const fs::path& file, StageContext& context) {
  const auto csv = read_csv(file);
  context.record_input_file(file);
  using T = TruthCamera;
  const std::size_t frame_column = csv.require_column(std::string(T::frame.name));
  std::vector<RealColumn> keys{T::t_s, T::ra_deg, T::dec_deg, T::roll_deg,      T::q_w,
                               T::q_x, T::q_y,    T::q_z,     T::rate_deg_per_s};
  std::vector<std::size_t> columns;
  for (const auto& key : keys) columns.push_back(csv.require_column(std::string(key.name)));
  for (const auto& key : {T::body_q_w, T::body_q_x, T::body_q_y, T::body_q_z, T::omega_x_deg_per_s,
                          T::omega_y_deg_per_s, T::omega_z_deg_per_s}) {
    if (const auto column = csv.find_column(std::string(key.name))) {
      keys.push_back(key);
      columns.push_back(*column);
    }
  }
  std::vector<std::int64_t> frames;
  std::vector<std::vector<double>> values(keys.size());
  for (const auto& row : csv.rows) {
    if (row.fields.size() != csv.header.size())
      throw DataError(fmt::format("{}:{}: {} fields, the header has {}", file.string(), row.line,
                                  row.fields.size(), csv.header.size()));
    const auto frame = parse_csv_integer(row.fields[frame_column]);
    if (!frame)
      throw DataError(fmt::format("{}:{}: frame is not an integer: '{}'", file.string(), row.line,
                                  row.fields[frame_column]));
    frames.push_back(*frame);
    for (std::size_t c = 0; c < keys.size(); ++c) {
      const auto value = parse_csv_double(row.fields[columns[c]]);
      if (!value)
        throw DataError(fmt::format("{}:{}: field '{}' is not a finite number: '{}'", file.string(),
                                    row.line, keys[c].name, row.fields[columns[c]]));
      values[c].push_back(*value);
    }
  }
  auto truth = std::make_shared<TruthCamera>();
  truth->set(T::frame, std::move(frames));
  for (std::size_t c = 0; c < keys.size(); ++c) truth->set(keys[c], std::move(values[c]));
  truth->metadata["source"] = file.string();
  context.info("{}: simulator truth for {} camera frames", file.string(), truth->rows());
  return truth;
}

std::shared_ptr<TruthCamera> no_truth_camera() {
  using T = TruthCamera;
  auto truth = std::make_shared<TruthCamera>();
  truth->set(T::frame, {});
  for (const auto& key : {T::t_s, T::ra_deg, T::dec_deg, T::roll_deg, T::q_w, T::q_x, T::q_y,
                          T::q_z, T::rate_deg_per_s})
    truth->set(key, {});
  truth->metadata["truth"] = "none";
  return truth;
}

}  // namespace larmor::telemetry
