// Every bad pipeline under bad_pipelines/ must produce exactly the messages of its .expected
// file (one per line, the pipeline's path written as @FILE@), before anything runs.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "expected_lines.hpp"
#include "pipeline.hpp"
#include "test_registry.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

std::vector<fs::path> bad_pipelines() {
  std::vector<fs::path> files;
  for (const auto& item : fs::directory_iterator(LARMOR_BAD_PIPELINE_DIR))
    if (item.path().extension() == ".yaml") files.push_back(item.path());
  std::sort(files.begin(), files.end());
  return files;
}

class BadPipeline : public ::testing::TestWithParam<fs::path> {};

TEST_P(BadPipeline, ReportsExactlyTheExpectedProblems) {
  const fs::path file = GetParam();
  auto args = test::nonempty_lines_of(fs::path(file).replace_extension(".args"));
  std::vector<std::string> overrides;
  for (std::size_t i = 0; i + 1 < args.size(); i += 2) {
    ASSERT_EQ(args[i], "--set");
    overrides.push_back(args[i + 1]);
  }
  host::Diagnostics problems;
  const auto resolved =
      host::load_pipeline(file, overrides, test::registry_with_test_stages(), problems);
  EXPECT_FALSE(resolved.has_value());

  std::vector<std::string> actual;
  for (const auto& problem : problems) {
    auto text = problem.text();
    if (text.starts_with(file.string())) text = "@FILE@" + text.substr(file.string().size());
    actual.push_back(text);
  }
  EXPECT_EQ(actual, test::nonempty_lines_of(fs::path(file).replace_extension(".expected")));
}

INSTANTIATE_TEST_SUITE_P(Files,
                         BadPipeline,
                         ::testing::ValuesIn(bad_pipelines()),
                         [](const auto& info) {
                           auto name = info.param.stem().string();
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

TEST(BadPipelines, AtLeastFifteenAreShipped) {
  EXPECT_GE(bad_pipelines().size(), 15u);
}

TEST(ClosestNames, SuggestsTheUnitSpelling) {
  EXPECT_EQ(host::closest_names("B0_uT", {"B0_nT", "gamma_deg", "psi0_deg"}),
            std::vector<std::string>{"B0_nT"});
  EXPECT_TRUE(host::closest_names("completely_else", {"B0_nT"}).empty());
}

}  // namespace
