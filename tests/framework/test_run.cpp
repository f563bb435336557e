// Running pipelines through the host: run folders, provenance, overrides, failures.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "harness.hpp"
#include "larmor/atomic_file.hpp"
#include "pipeline.hpp"
#include "runner.hpp"
#include "test_registry.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

const fs::path kPipeline = fs::path(LARMOR_SOURCE_DIR) / "pipelines" / "per-spin-field.yaml";

fs::path fresh_folder(const std::string& name) {
  const auto folder =
      fs::temp_directory_path() / ("larmor-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(folder);
  return folder;
}

const fs::path kTestPipelines = LARMOR_TEST_PIPELINE_DIR;

host::ResolvedPipeline resolve(const std::vector<std::string>& overrides,
                               const fs::path& file = kPipeline) {
  host::Diagnostics problems;
  auto resolved = host::load_pipeline(file, overrides, test::registry_with_test_stages(), problems);
  for (const auto& p : problems) ADD_FAILURE() << p.text();
  if (!resolved) throw std::runtime_error("pipeline did not resolve");
  return std::move(*resolved);
}

const host::ResolvedParam& param_of(const host::ResolvedPipeline& p,
                                    const std::string& stage,
                                    const std::string& name) {
  for (const auto& s : p.stages)
    if (s.id == stage)
      for (const auto& param : s.params)
        if (param.name == name) return param;
  throw std::out_of_range(stage + "." + name);
}

TEST(Run, WritesProductsProvenanceAndLog) {
  auto pipeline = resolve({});
  const auto folder = fresh_folder("run");
  const auto result = host::run_pipeline(pipeline, {folder, {}, false});
  ASSERT_TRUE(result.ok) << result.message;
  EXPECT_TRUE(fs::exists(folder / "field.per_spin.csv"));
  EXPECT_TRUE(fs::exists(folder / "timing.spins.csv"));
  EXPECT_TRUE(fs::exists(folder / "larmor.log"));
  for (const auto& item : fs::directory_iterator(folder))
    EXPECT_EQ(item.path().string().find(".partial"), std::string::npos) << item.path();

  std::ifstream in(folder / "provenance.json");
  const auto doc = nlohmann::json::parse(in);
  EXPECT_EQ(doc["status"], "ok");
  EXPECT_EQ(doc["pipeline"]["sha256"], host::sha256_of_file(kPipeline));
  EXPECT_EQ(doc["stages"].size(), 3u);
  bool spins_hashed = false;
  for (const auto& file : doc["input_files"])
    if (file["path"].get<std::string>().ends_with("magnetometer_spins.csv"))
      spins_hashed = file["sha256"].get<std::string>().size() == 64;
  EXPECT_TRUE(spins_hashed);
  EXPECT_EQ(doc["time_conventions"]["UT1_minus_UTC"], "0 s (assumed)");
  fs::remove_all(folder);
}

TEST(Run, SourcesOfValuesAreKnown) {
  const auto pipeline = resolve({"field.B0_nT=9900"});
  EXPECT_EQ(param_of(pipeline, "field", "B0_nT").source, "--set field.B0_nT=9900");
  EXPECT_EQ(param_of(pipeline, "field", "drift_correction").source, kPipeline.string() + ":17:25");
  EXPECT_EQ(param_of(pipeline, "field", "branch").source, "default");
  // Relative paths are resolved against the pipeline file's folder.
  EXPECT_EQ(fs::path(param_of(pipeline, "flight", "path").value),
            (kPipeline.parent_path() / "../tests/data/example-flight").lexically_normal());
}

TEST(Run, AFailingStageStopsTheRunAndWritesNoProduct) {
  auto pipeline = resolve({"flight.path=/nonexistent/flight"});
  const auto folder = fresh_folder("fail");
  const auto result = host::run_pipeline(pipeline, {folder, {}, false});
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.failed_stage, "flight");
  EXPECT_NE(result.message.find("/nonexistent/flight: not a folder"), std::string::npos)
      << result.message;
  EXPECT_FALSE(fs::exists(folder / "field.per_spin.csv"));
  EXPECT_FALSE(fs::exists(folder / "timing.spins.csv"));
  std::ifstream in(folder / "provenance.json");
  EXPECT_EQ(nlohmann::json::parse(in)["status"], "failed");
  fs::remove_all(folder);
}

TEST(Run, AFailedRerunRemovesThePreviousRunsProducts) {
  const auto folder = fresh_folder("rerun");
  auto good = resolve({});
  ASSERT_TRUE(host::run_pipeline(good, {folder, {}, false}).ok);
  ASSERT_TRUE(fs::exists(folder / "field.per_spin.csv"));
  std::ofstream(folder / "notes.txt") << "the user's own file\n";
  auto bad = resolve({"flight.path=/nonexistent/flight"});
  EXPECT_FALSE(host::run_pipeline(bad, {folder, {}, false}).ok);
  EXPECT_FALSE(fs::exists(folder / "field.per_spin.csv"));
  EXPECT_FALSE(fs::exists(folder / "timing.spins.csv"));
  EXPECT_TRUE(fs::exists(folder / "notes.txt"));
  fs::remove_all(folder);
}

// The file lists the stages in reverse dependency order.
TEST(Run, StagesRunInDependencyOrder) {
  auto pipeline = resolve({}, kTestPipelines / "out-of-order.yaml");
  std::vector<std::string> order;
  for (const auto& s : pipeline.stages) order.push_back(s.id);
  EXPECT_EQ(order, (std::vector<std::string>{"flight", "timing", "field"}));
  const auto folder = fresh_folder("order");
  EXPECT_TRUE(host::run_pipeline(pipeline, {folder, {}, false}).ok);
  EXPECT_TRUE(fs::exists(folder / "field.per_spin.csv"));
  fs::remove_all(folder);
}

nlohmann::json provenance_of(const fs::path& folder) {
  std::ifstream in(folder / "provenance.json");
  return nlohmann::json::parse(in);
}

// After run() the host checks each table against its output's schema and names the stage.
TEST(Run, AnUndeclaredColumnOrFlagBitFailsTheStage) {
  const auto schema_check = kTestPipelines / "schema-check.yaml";
  for (const auto& [setting, problem] : std::vector<std::pair<std::string, std::string>>{
           {"writer.undeclared_column=true", "column 'extra'"},
           {"writer.undeclared_flag=true", "flag"}}) {
    auto pipeline = resolve({setting}, schema_check);
    const auto folder = fresh_folder("schema");
    const auto result = host::run_pipeline(pipeline, {folder, {}, false});
    EXPECT_FALSE(result.ok) << setting;
    EXPECT_EQ(result.failed_stage, "writer");
    EXPECT_TRUE(result.message.starts_with(
        "stage type test.writer wrote output 'table' against its schema TestTable: "))
        << result.message;
    EXPECT_NE(result.message.find(problem), std::string::npos) << result.message;
    EXPECT_FALSE(fs::exists(folder / "writer.table.csv"));
    fs::remove_all(folder);
  }
  auto good = resolve({}, schema_check);
  const auto folder = fresh_folder("schema-ok");
  EXPECT_TRUE(host::run_pipeline(good, {folder, {}, false}).ok);
  fs::remove_all(folder);
}

// With keep_going every stage whose inputs exist runs and its products are written; the run
// is partial and lists the failure and the stage it could not run.
TEST(Run, KeepGoingRunsWhatItCanAndSaysTheRunIsPartial) {
  auto pipeline = resolve({}, kTestPipelines / "keep-going.yaml");
  const auto folder = fresh_folder("keep-going");
  host::RunOptions options{folder, {}, false};
  options.keep_going = true;
  const auto result = host::run_pipeline(pipeline, options);
  EXPECT_FALSE(result.ok);
  ASSERT_EQ(result.failures.size(), 1U);
  EXPECT_EQ(result.failures[0].stage, "broken");
  ASSERT_EQ(result.skipped.size(), 1U);
  EXPECT_EQ(result.skipped[0].stage, "after_broken");
  EXPECT_TRUE(fs::exists(folder / "good.table.csv"));
  EXPECT_TRUE(fs::exists(folder / "after_good.copy.csv"));
  EXPECT_FALSE(fs::exists(folder / "broken.table.csv"));
  EXPECT_FALSE(fs::exists(folder / "after_broken.copy.csv"));
  const auto doc = provenance_of(folder);
  EXPECT_EQ(doc["status"], "partial");
  ASSERT_EQ(doc["failures"].size(), 1U);
  EXPECT_EQ(doc["failures"][0]["stage"], "broken");
  EXPECT_EQ(doc["failures"][0]["message"], "the writer was told to fail");
  EXPECT_EQ(doc["skipped"][0]["stage"], "after_broken");
  EXPECT_EQ(doc["products"].size(), 2U);
  fs::remove_all(folder);
}

// Without keep_going the same run is complete-or-nothing: `good` ran, but nothing is written.
TEST(Run, WithoutKeepGoingAFailureWritesNothing) {
  auto pipeline = resolve({}, kTestPipelines / "keep-going.yaml");
  const auto folder = fresh_folder("no-keep-going");
  const auto result = host::run_pipeline(pipeline, {folder, {}, false});
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.failed_stage, "broken");
  EXPECT_TRUE(result.written.empty());
  EXPECT_FALSE(fs::exists(folder / "good.table.csv"));
  EXPECT_EQ(provenance_of(folder)["status"], "failed");
  fs::remove_all(folder);
}

// Stages run at once (jobs = 2) give exactly the products of the plain sequence, and the same
// failures and skipped stages.
TEST(Run, StagesRunAtOnceGiveTheSameProducts) {
  const auto read = [](const fs::path& file) {
    std::ifstream in(file);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  std::map<std::size_t, fs::path> folders;
  for (const std::size_t jobs : {std::size_t{1}, std::size_t{2}}) {
    auto pipeline = resolve({});
    folders[jobs] = fresh_folder("jobs-" + std::to_string(jobs));
    host::RunOptions options{folders[jobs], {}, false};
    options.jobs = jobs;
    const auto result = host::run_pipeline(pipeline, options);
    ASSERT_TRUE(result.ok) << result.message;
    EXPECT_EQ(result.timings.size(), pipeline.stages.size());
    EXPECT_EQ(provenance_of(folders[jobs])["jobs"], jobs);
  }
  std::size_t compared = 0;
  for (const auto& item : fs::directory_iterator(folders[1])) {
    if (item.path().extension() != ".csv") continue;
    EXPECT_EQ(read(item.path()), read(folders[2] / item.path().filename())) << item.path();
    ++compared;
  }
  EXPECT_GT(compared, 1U);

  auto keep_going = resolve({}, kTestPipelines / "keep-going.yaml");
  const auto folder = fresh_folder("keep-going-jobs");
  host::RunOptions options{folder, {}, false};
  options.keep_going = true;
  options.jobs = 2;
  const auto result = host::run_pipeline(keep_going, options);
  ASSERT_EQ(result.failures.size(), 1U);
  EXPECT_EQ(result.failures[0].stage, "broken");
  ASSERT_EQ(result.skipped.size(), 1U);
  EXPECT_EQ(result.skipped[0].stage, "after_broken");
  EXPECT_TRUE(fs::exists(folder / "after_good.copy.csv"));
  for (const auto& [jobs, f] : folders) fs::remove_all(f);
  fs::remove_all(folder);
}

TEST(AtomicWrite, ReplacesWholeFiles) {
  const auto folder = fresh_folder("atomic");
  fs::create_directories(folder);
  larmor::write_file_atomically(folder / "a.csv", "one\n");
  larmor::write_file_atomically(folder / "a.csv", "two\n");
  std::ifstream in(folder / "a.csv");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(text, "two\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(folder), fs::directory_iterator()), 1);
  fs::remove_all(folder);
}

}  // namespace
