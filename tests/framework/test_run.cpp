// Running pipelines through the host: run folders, provenance, overrides, failures.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "harness.hpp"
#include "larmor/atomic_file.hpp"
#include "pipeline.hpp"
#include "runner.hpp"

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

host::ResolvedPipeline resolve(const std::vector<std::string>& overrides) {
  host::Diagnostics problems;
  auto spec = host::parse_pipeline(kPipeline, problems);
  host::apply_overrides(spec, overrides, problems);
  auto resolved = host::resolve_pipeline(std::move(spec), harness::build_registry(), problems);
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
  EXPECT_NE(result.message.find("/nonexistent/flight/flight.yaml"), std::string::npos)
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

TEST(Run, StagesRunInDependencyOrder) {
  const auto pipeline = resolve({});
  std::vector<std::string> order;
  for (const auto& s : pipeline.stages) order.push_back(s.id);
  EXPECT_EQ(order, (std::vector<std::string>{"flight", "timing", "field"}));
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
