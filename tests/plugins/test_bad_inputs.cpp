// The bad-input corpus (tests/data/bad/README.md): every malformed input under
// tests/data/bad/<reader>/ goes to its reader, in a copy of the example flight or on its own,
// and must give exactly the outcome its .expected file states. The cases are listed from the
// folder when ctest runs, so a new file counts.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "expected_lines.hpp"
#include "harness.hpp"
#include "image_io.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/flight/star_camera.hpp"
#include "larmor/flight/stars.hpp"
#include "pipeline.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kCorpus = LARMOR_BAD_INPUT_DIR;
const fs::path kExample = LARMOR_EXAMPLE_FLIGHT_DIR;
const fs::path kScratch = LARMOR_BAD_INPUT_SCRATCH_DIR;

// A case is an input file with a <stem>.expected beside it (so a model's second file, e.g.
// NAME.wmm.cof beside NAME.wmm, is not a case of its own).
std::vector<fs::path> corpus_cases() {
  std::vector<fs::path> cases;
  if (!fs::is_directory(kCorpus)) return cases;
  for (const auto& reader : fs::directory_iterator(kCorpus)) {
    if (!reader.is_directory()) continue;
    for (const auto& item : fs::directory_iterator(reader.path())) {
      const auto& file = item.path();
      if (file.extension() == ".expected") continue;
      if (fs::exists(fs::path(file).replace_extension(".expected"))) cases.push_back(file);
    }
  }
  std::sort(cases.begin(), cases.end());
  return cases;
}

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  if (from.empty()) return text;
  for (auto at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  return text;
}

// What a reader gave: its error, or its log and the rows and flagged rows of its products.
struct Outcome {
  std::optional<std::string> error;
  std::vector<std::string> log;
  std::map<std::string, std::pair<std::size_t, std::size_t>> rows;  // product -> rows, flagged
  std::vector<std::string> other;                                   // e.g. an image's flag
};

// The outcome in the .expected layout, for the failure message.
std::string describe(const Outcome& outcome) {
  std::string text;
  if (outcome.error) text += "error: " + *outcome.error + "\n";
  for (const auto& [name, counts] : outcome.rows)
    text += fmt::format("rows: {} {}\nflagged: {} {}\n", name, counts.first, name, counts.second);
  for (const auto& line : outcome.other) text += line + "\n";
  for (const auto& line : outcome.log) text += "log: " + line + "\n";
  return text;
}

// A scratch folder of its own for each case, in the build tree.
fs::path scratch_folder(const fs::path& input) {
  const auto folder = kScratch / input.parent_path().filename() / input.stem();
  fs::remove_all(folder);
  fs::create_directories(folder);
  return folder;
}

// The input a recipe makes at test time (never committed): `sparse-zeros BYTES` a sparse file
// of zeros, `symlink-loop` a link that points at itself, `empty-folder` a folder with nothing.
fs::path make_from_recipe(const fs::path& recipe, const fs::path& target) {
  std::istringstream words(test::nonempty_lines_of(recipe).at(0));
  std::string kind;
  words >> kind;
  if (kind == "sparse-zeros") {
    std::int64_t bytes = 0;
    words >> bytes;
    fs::remove(target);
    const int descriptor = ::open(target.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    EXPECT_GE(descriptor, 0) << target;
    EXPECT_EQ(::ftruncate(descriptor, bytes), 0) << target;
    ::close(descriptor);
  } else if (kind == "symlink-loop") {
    fs::remove_all(target);
    fs::create_symlink(target.filename(), target);
  } else if (kind == "empty-folder") {
    fs::remove_all(target);
    fs::create_directories(target);
  } else {
    ADD_FAILURE() << recipe << ": unknown recipe '" << kind << "'";
  }
  return target;
}

// Places the case's input at `target`: a copy of the file, or what its recipe makes.
fs::path place(const fs::path& input, const fs::path& target) {
  if (input.extension() == ".recipe") return make_from_recipe(input, target);
  fs::copy_file(input, target, fs::copy_options::overwrite_existing);
  return target;
}

// A copy of the example flight in `folder`; `with_star_sensor` adds flight.yaml's star_sensor
// block (for the star files), `with_camera` its star_camera block.
void copy_example_flight(const fs::path& folder, bool with_star_sensor, bool with_camera) {
  for (const auto* file : {"flight.yaml", "trajectory.csv", "magnetometer_spins.csv"})
    fs::copy_file(kExample / file, folder / file, fs::copy_options::overwrite_existing);
  std::ofstream yaml(folder / "flight.yaml", std::ios::app);
  if (with_star_sensor)
    yaml << "star_sensor:\n  eta_deg: 45\n  fov_deg: 4\n  slit_width_deg: 0.1\n"
            "  sample_rate_Hz: 1000\n  t0_s: 90\n";
  if (with_camera) yaml << "star_camera:\n  q_body_from_camera: [1, 0, 0, 0]\n  fov_deg: 10\n";
}

void record_products(const harness::Products& products, Outcome& outcome) {
  for (const auto& [name, product] : products)
    if (const auto* table = dynamic_cast<const Table*>(product.get())) {
      const auto flags = table->flags();
      const auto flagged = static_cast<std::size_t>(
          std::count_if(flags.begin(), flags.end(), [](auto f) { return f != 0; }));
      outcome.rows[name] = {table->rows(), flagged};
    }
}

// Runs one stage and keeps what it said; `shown` is the input's path as messages name it.
Outcome run_stage(const std::string& type,
                  const std::map<std::string, std::string>& params,
                  const std::string& shown) {
  Outcome outcome;
  harness::RecordingContext context;
  try {
    record_products(harness::run_stage(type, params, {}, context), outcome);
  } catch (const DataError& error) {
    outcome.error = error.what();
  }
  for (const auto& [level, message] : context.messages)
    outcome.log.push_back(replace_all(message, shown, "@FILE@"));
  if (outcome.error) outcome.error = replace_all(*outcome.error, shown, "@FILE@");
  return outcome;
}

// The flight-folder files: the case's input replaces (or adds) one file of a copy of the
// example flight, read by telemetry.flight_folder.
const std::map<std::string, std::string> kFlightFiles{
    {"flight_yaml", "flight.yaml"},
    {"trajectory", "trajectory.csv"},
    {"magnetometer_spins", "magnetometer_spins.csv"},
    {"truth_spins", "truth_spins.csv"},
    {"truth_params", "truth_params.yaml"},
    {"star_pulses", "star_pulses.csv"},
    {"star_detector", "star_detector.f32"},
    {"truth_stars", "truth_stars.csv"}};

Outcome outcome_of(const fs::path& input) {
  const std::string reader = input.parent_path().filename().string();
  const fs::path folder = scratch_folder(input);

  if (reader == "flight_folder") {
    // The input is the folder itself (a recipe: empty, or a symlink loop).
    const auto target = place(input, folder / "flight");
    return run_stage("telemetry.flight_folder", {{"path", target.string()}}, target.string());
  }
  if (const auto file = kFlightFiles.find(reader); file != kFlightFiles.end()) {
    const bool stars = reader == "star_pulses" || reader == "star_detector";
    copy_example_flight(folder, stars, false);
    const auto target = place(input, folder / file->second);
    return run_stage("telemetry.flight_folder", {{"path", folder.string()}}, target.string());
  }
  if (reader == "star_camera") {
    const auto target = place(input, folder / "star_camera.csv");
    return run_stage("telemetry.camera_frames", {{"path", target.string()}}, target.string());
  }
  if (reader == "fieldmodels") {
    // In place: a model's companion files (NAME.wmm.cof) stay beside it.
    const auto target =
        input.extension() == ".recipe" ? place(input, folder / input.stem()) : input;
    return run_stage("fieldmodels.file", {{"path", target.string()}}, target.string());
  }
  if (reader == "catalogue") {
    const auto target = place(input, folder / input.filename().replace_extension(".txt"));
    return run_stage("starsensor.catalogue", {{"path", target.string()}}, target.string());
  }
  if (reader == "scenario") {
    const auto target = place(input, folder / input.filename().replace_extension(".yaml"));
    return run_stage("simulation.trajectory", {{"scenario", target.string()}}, target.string());
  }
  if (reader == "camera_images") {
    const auto target = place(input, folder / input.filename());
    const auto image = starcamera::load_image(target);
    Outcome outcome;
    outcome.other.push_back(fmt::format("image-flags: {}", image.flags));
    outcome.other.push_back("reason: " + replace_all(image.reason, target.string(), "@FILE@"));
    return outcome;
  }
  if (reader == "pipeline") {
    const auto target = place(input, folder / input.filename().replace_extension(".yaml"));
    host::Diagnostics problems;
    const auto resolved = host::load_pipeline(target, {}, harness::build_registry(), problems);
    Outcome outcome;
    if (resolved) outcome.other.push_back("pipeline: resolved");
    for (const auto& problem : problems)
      outcome.other.push_back("problem: " + replace_all(problem.text(), target.string(), "@FILE@"));
    return outcome;
  }
  ADD_FAILURE() << input << ": no reader is known for the folder '" << reader << "'";
  return {};
}

class BadInput : public ::testing::TestWithParam<fs::path> {};

// Each line of the .expected file: `error: MESSAGE` (exactly the error), `rows: PRODUCT N` and
// `flagged: PRODUCT N` (the rows of an output and those with a flag set), `log: LINE` (a line
// the reader logged), or any other line the reader's outcome lists (an image's flags and
// reason, a pipeline's problems), all with the input's path written as @FILE@.
TEST_P(BadInput, GivesExactlyTheExpectedOutcome) {
  const fs::path input = GetParam();
  const auto expected = test::nonempty_lines_of(fs::path(input).replace_extension(".expected"));
  ASSERT_FALSE(expected.empty()) << input << ": empty .expected file";
  const Outcome outcome = outcome_of(input);
  const std::string actual = describe(outcome);
  bool expects_error = false;
  for (const auto& line : expected) {
    if (line.starts_with("error: ")) {
      expects_error = true;
      EXPECT_EQ(outcome.error.value_or("no error"), line.substr(7)) << actual;
    } else if (line.starts_with("log: ")) {
      EXPECT_NE(std::find(outcome.log.begin(), outcome.log.end(), line.substr(5)),
                outcome.log.end())
          << "not logged: " << line.substr(5) << "\nthe outcome:\n"
          << actual;
    } else if (line.starts_with("rows: ") || line.starts_with("flagged: ")) {
      EXPECT_NE(actual.find(line + "\n"), std::string::npos)
          << "expected " << line << "\nthe outcome:\n"
          << actual;
    } else {
      EXPECT_NE(std::find(outcome.other.begin(), outcome.other.end(), line), outcome.other.end())
          << "expected " << line << "\nthe outcome:\n"
          << actual;
    }
  }
  if (!expects_error) {
    EXPECT_FALSE(outcome.error) << actual;
  }
  // A 2 GB sparse file is not left behind.
  fs::remove_all(kScratch / input.parent_path().filename() / input.stem());
}

INSTANTIATE_TEST_SUITE_P(Corpus,
                         BadInput,
                         ::testing::ValuesIn(corpus_cases()),
                         [](const auto& info) {
                           auto name = info.param.parent_path().filename().string() + "_" +
                                       info.param.filename().string();
                           for (auto& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

TEST(BadInputCorpus, HoldsAtLeastSixtyInputsOverEveryReader) {
  const auto cases = corpus_cases();
  EXPECT_GE(cases.size(), 60u);
  std::set<std::string> readers;
  for (const auto& input : cases) readers.insert(input.parent_path().filename().string());
  for (const auto* reader :
       {"flight_yaml", "trajectory", "magnetometer_spins", "truth_spins", "truth_params",
        "star_pulses", "star_detector", "truth_stars", "star_camera", "fieldmodels", "catalogue",
        "camera_images", "scenario", "pipeline", "flight_folder"})
    EXPECT_TRUE(readers.contains(reader)) << "no case for " << reader;
}

}  // namespace
