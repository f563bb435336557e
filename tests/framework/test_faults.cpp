// Faults in a run: a stage that puts no output, a file size limit met while the run folder is
// written, a stage past its time limit; after each, a rerun into the same folder succeeds and
// gives a clean run's products. (A run killed with SIGKILL, and a stage that ignores the stop
// request, end the process: they are driven from the command line, kill_run.sh and
// CMakeLists.txt.)

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "pipeline.hpp"
#include "runner.hpp"
#include "test_registry.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kTestPipelines = LARMOR_TEST_PIPELINE_DIR;

fs::path fresh_folder(const std::string& name) {
  const auto folder =
      fs::temp_directory_path() / ("larmor-faults-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(folder);
  return folder;
}

host::ResolvedPipeline resolve(const fs::path& file, const std::vector<std::string>& overrides) {
  host::Diagnostics problems;
  auto resolved = host::load_pipeline(file, overrides, test::registry_with_test_stages(), problems);
  for (const auto& p : problems) ADD_FAILURE() << p.text();
  if (!resolved) throw std::runtime_error("pipeline did not resolve");
  return std::move(*resolved);
}

host::RunResult run(const fs::path& pipeline_file,
                    const fs::path& folder,
                    const std::vector<std::string>& overrides = {},
                    double stage_timeout_s = 0) {
  auto pipeline = resolve(pipeline_file, overrides);
  host::RunOptions options{folder, overrides, false};
  options.stage_timeout_s = stage_timeout_s;
  return host::run_pipeline(pipeline, options);
}

nlohmann::json provenance_of(const fs::path& folder) {
  std::ifstream in(folder / "provenance.json");
  return nlohmann::json::parse(in);
}

// Every product of a run folder (all but provenance.json and larmor.log) with its SHA-256.
std::map<std::string, std::string> product_hashes(const fs::path& folder) {
  std::map<std::string, std::string> hashes;
  for (const auto& item : fs::directory_iterator(folder)) {
    const auto name = item.path().filename().string();
    if (name == "provenance.json" || name == "larmor.log") continue;
    hashes[name] = host::sha256_of_file(item.path());
  }
  return hashes;
}

// Nothing that a run writes on its way: no .partial file in the folder, no staging folder
// beside it.
void expect_no_leftovers(const fs::path& folder) {
  if (fs::exists(folder)) {
    for (const auto& item : fs::directory_iterator(folder))
      EXPECT_FALSE(item.path().filename().string().ends_with(".partial")) << item.path();
  }
  for (const auto& item : fs::directory_iterator(folder.parent_path()))
    EXPECT_EQ(item.path().filename().string().find(folder.filename().string() + ".larmor-staging"),
              std::string::npos)
        << item.path();
}

// A file size limit for this process (RLIMIT_FSIZE), with SIGXFSZ ignored as larmor does, so
// that the write passing it fails with EFBIG; the limit is lifted again at the end of the scope.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    std::signal(SIGXFSZ, SIG_IGN);
    getrlimit(RLIMIT_FSIZE, &previous_);
    rlimit limit = previous_;
    limit.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  ~FileSizeLimit() { setrlimit(RLIMIT_FSIZE, &previous_); }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  rlimit previous_{};
};

TEST(Faults, AStageThatPutsNoOutputFailsAndARerunSucceeds) {
  const auto pipeline = kTestPipelines / "schema-check.yaml";
  const auto folder = fresh_folder("no-output");
  const auto clean = fresh_folder("no-output-clean");
  ASSERT_TRUE(run(pipeline, clean).ok);

  const auto failed = run(pipeline, folder, {"writer.no_output=true"});
  EXPECT_FALSE(failed.ok);
  EXPECT_EQ(failed.failed_stage, "writer");
  EXPECT_EQ(failed.message, "stage type test.writer did not produce its output 'table'");
  EXPECT_FALSE(fs::exists(folder / "writer.table.csv"));
  EXPECT_EQ(provenance_of(folder)["status"], "failed");
  expect_no_leftovers(folder);

  ASSERT_TRUE(run(pipeline, folder).ok);
  EXPECT_EQ(product_hashes(folder), product_hashes(clean));
  EXPECT_EQ(provenance_of(folder)["status"], "ok");
  fs::remove_all(folder);
  fs::remove_all(clean);
}

// The limit lets provenance.json and the log through but not the 2 MB table: the run fails
// naming the table in the run folder and the reason, nothing of it is left, and provenance.json
// says the run failed. A limit that not even provenance.json passes leaves the folder as the
// previous run left it.
TEST(Faults, AFileSizeLimitFailsTheRunNamingTheFile) {
  const auto pipeline = kTestPipelines / "big-table.yaml";
  const auto folder = fresh_folder("disk-full");
  const auto clean = fresh_folder("disk-full-clean");
  ASSERT_TRUE(run(pipeline, clean).ok);
  ASSERT_GT(fs::file_size(clean / "writer.table.csv"), 1u << 20);

  host::RunResult failed;
  {
    const FileSizeLimit limit(256 * 1024);
    failed = run(pipeline, folder);
  }
  EXPECT_FALSE(failed.ok);
  EXPECT_EQ(failed.failed_stage, "(run folder)");
  EXPECT_EQ(failed.message, "cannot write " +
                                (fs::weakly_canonical(folder) / "writer.table.csv").string() +
                                ": File too large");
  EXPECT_TRUE(failed.written.empty());
  EXPECT_FALSE(fs::exists(folder / "writer.table.csv"));
  EXPECT_EQ(provenance_of(folder)["status"], "failed");
  expect_no_leftovers(folder);

  ASSERT_TRUE(run(pipeline, folder).ok);
  EXPECT_EQ(product_hashes(folder), product_hashes(clean));

  host::RunResult nothing_fits;
  {
    const FileSizeLimit limit(64);
    nothing_fits = run(pipeline, folder);
  }
  EXPECT_FALSE(nothing_fits.ok);
  EXPECT_TRUE(nothing_fits.message.ends_with("the run folder was left as it was"))
      << nothing_fits.message;
  EXPECT_EQ(provenance_of(folder)["status"], "ok");  // the previous run's, complete
  EXPECT_EQ(product_hashes(folder), product_hashes(clean));
  expect_no_leftovers(folder);
  fs::remove_all(folder);
  fs::remove_all(clean);
}

// A stage that checks the stop request fails with its id and the limit; the stages before it
// ran, the one after it is not run, nothing is written; a rerun without the limit succeeds.
TEST(Faults, AStagePastItsTimeLimitStopsWithItsIdAndTheLimit) {
  const auto pipeline = kTestPipelines / "sleeper.yaml";
  const auto folder = fresh_folder("timeout");
  const auto stopped = run(pipeline, folder, {}, 0.2);
  EXPECT_FALSE(stopped.ok);
  EXPECT_EQ(stopped.failed_stage, "sleep");
  EXPECT_EQ(stopped.message,
            "stage 'sleep' stopped: it ran past its time limit of 0.2 s (--stage-timeout)");
  EXPECT_FALSE(fs::exists(folder / "good.table.csv"));
  const auto doc = provenance_of(folder);
  EXPECT_EQ(doc["status"], "failed");
  EXPECT_EQ(doc["stage_timeout_s"], 0.2);
  expect_no_leftovers(folder);

  ASSERT_TRUE(run(pipeline, folder, {"sleep.seconds=0"}).ok);
  EXPECT_TRUE(fs::exists(folder / "after_sleep.copy.csv"));
  fs::remove_all(folder);
}

// A rerun replaces the previous run's products and keeps the user's own files, also in a
// folder of the user's inside the run folder.
TEST(Faults, ARerunKeepsTheUsersFiles) {
  const auto pipeline = kTestPipelines / "keep-going.yaml";
  const auto folder = fresh_folder("users-files");
  ASSERT_TRUE(run(pipeline, folder, {"broken.fail=false"}).ok);
  std::ofstream(folder / "notes.txt") << "the user's notes\n";
  fs::create_directories(folder / "plots");
  std::ofstream(folder / "plots" / "a.svg") << "<svg/>\n";
  ASSERT_TRUE(run(pipeline, folder, {"broken.fail=false"}).ok);
  EXPECT_TRUE(fs::exists(folder / "notes.txt"));
  EXPECT_TRUE(fs::exists(folder / "plots" / "a.svg"));
  EXPECT_TRUE(fs::exists(folder / "after_broken.copy.csv"));
  EXPECT_FALSE(run(pipeline, folder).ok);
  EXPECT_TRUE(fs::exists(folder / "notes.txt"));
  EXPECT_FALSE(fs::exists(folder / "after_broken.copy.csv"));
  expect_no_leftovers(folder);
  fs::remove_all(folder);
}

// A string from the input that is not UTF-8 (here an override) does not stop provenance.json.
TEST(Faults, ProvenanceIsWrittenWhateverTheInputStrings) {
  const auto pipeline = kTestPipelines / "schema-check.yaml";
  const auto folder = fresh_folder("utf8");
  auto resolved = resolve(pipeline, {});
  host::RunOptions options{folder, {"writer.fail=false", "\xE4\xFF garbage"}, false};
  options.command_line = {"larmor", "run", "\xC3"};
  ASSERT_TRUE(host::run_pipeline(resolved, options).ok);
  const auto doc = provenance_of(folder);
  EXPECT_EQ(doc["status"], "ok");
  EXPECT_EQ(doc["overrides"][1], "\xEF\xBF\xBD\xEF\xBF\xBD garbage");  // U+FFFD for each byte
  fs::remove_all(folder);
}

}  // namespace
