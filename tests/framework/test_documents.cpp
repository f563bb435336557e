// Document products through the host (larmor/document.hpp): a document is written as
// STAGE.EXT with its files as STAGE.NAME, atomically, listed in provenance.json and named by
// the run's result; two products naming one file stop the run before anything is written. A
// stage sees the run's provenance so far (StageContext::run_provenance).

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "pipeline.hpp"
#include "runner.hpp"
#include "test_registry.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

host::ResolvedPipeline documents_pipeline(const std::vector<std::string>& overrides) {
  host::Diagnostics problems;
  auto resolved = host::load_pipeline(fs::path(LARMOR_TEST_PIPELINE_DIR) / "documents.yaml",
                                      overrides, test::registry_with_test_stages(), problems);
  for (const auto& p : problems) ADD_FAILURE() << p.text();
  if (!resolved) throw std::runtime_error("pipeline did not resolve");
  return std::move(*resolved);
}

fs::path fresh_folder(const std::string& name) {
  const auto folder =
      fs::temp_directory_path() / ("larmor-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(folder);
  return folder;
}

std::string read(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(Documents, AreNamedAfterTheirStageWithTheirFilesAndListedInProvenance) {
  auto pipeline = documents_pipeline({});
  const auto folder = fresh_folder("documents");
  const auto result = host::run_pipeline(pipeline, {folder, {}, false});
  ASSERT_TRUE(result.ok) << result.message;
  EXPECT_EQ(read(folder / "report.html"), "documents report");  // from run_provenance()
  EXPECT_EQ(read(folder / "report.figure.svg"), "<svg/>");
  EXPECT_EQ(read(folder / "report.txt"), "notes");
  EXPECT_EQ(result.documents,
            (std::vector<fs::path>{folder / "report.html", folder / "report.txt"}));
  std::ifstream in(folder / "provenance.json");
  const auto provenance = nlohmann::json::parse(in);
  std::set<std::string> products;
  for (const auto& p : provenance["products"]) products.insert(p.get<std::string>());
  EXPECT_EQ(products, (std::set<std::string>{"report.html", "report.figure.svg", "report.txt"}));
  for (const auto& item : fs::directory_iterator(folder))
    EXPECT_EQ(item.path().string().find(".partial"), std::string::npos) << item.path();
}

TEST(Documents, TwoProductsNamingOneFileStopTheRunBeforeAnyIsWritten) {
  auto pipeline = documents_pipeline({"report.notes_extension=html"});
  const auto folder = fresh_folder("documents-clash");
  const auto result = host::run_pipeline(pipeline, {folder, {}, false});
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.failed_stage, "report");
  EXPECT_NE(result.message.find("would both be written as report.html"), std::string::npos)
      << result.message;
  EXPECT_FALSE(fs::exists(folder / "report.html"));
  EXPECT_FALSE(fs::exists(folder / "report.figure.svg"));
  EXPECT_TRUE(result.written.empty());
  EXPECT_TRUE(result.documents.empty());
  std::ifstream in(folder / "provenance.json");
  const auto provenance = nlohmann::json::parse(in);
  EXPECT_EQ(provenance["status"], "failed");
}

}  // namespace
