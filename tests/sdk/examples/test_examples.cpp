// The examples of sdk/README.md: each page block is exactly the marked region of its source
// file, and each example stage does what the page says.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "examples.hpp"
#include "harness.hpp"

namespace fs = std::filesystem;
using namespace larmor;

namespace {

std::string text_of(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// The lines between the two `// [example]` markers of a source file.
std::string marked_region(const std::string& source) {
  const std::string marker = "// [example]\n";
  const auto begin = source.find(marker);
  const auto end = source.find(marker, begin + 1);
  if (begin == std::string::npos || end == std::string::npos) return {};
  return source.substr(begin + marker.size(), end - begin - marker.size());
}

// One example stage, created from this executable's own stage list, run on `inputs`.
harness::Products run_example(const std::string& type,
                              const std::map<std::string, std::string>& params,
                              const harness::Products& inputs,
                              harness::RecordingContext& context) {
  for (const auto& info : detail::plugin_stages()) {
    if (type != info.type) continue;
    auto stage = info.create();
    for (const auto& [name, value] : params) {
      auto* param = stage->find_param(name);
      if (param == nullptr) throw std::invalid_argument("no parameter " + name);
      if (const auto error = param->assign(value); !error.empty())
        throw std::invalid_argument(name + ": " + error);
    }
    for (const auto& [name, product] : inputs) stage->find_input(name)->bind(product, name);
    stage->run(context);
    harness::Products out;
    for (auto* output : stage->outputs()) out[output->spec().name] = output->take();
    return out;
  }
  throw std::invalid_argument("no example stage " + type);
}

std::shared_ptr<PerSpinField> spins(std::vector<double> t, std::vector<double> Bg) {
  auto table = std::make_shared<PerSpinField>();
  std::vector<std::int64_t> counter(t.size());
  std::iota(counter.begin(), counter.end(), 0);
  table->set(PerSpinField::spin, std::move(counter))
      .set(PerSpinField::t_max_s, t)
      .set(PerSpinField::period_s, std::vector<double>(t.size(), 0.5))
      .set(PerSpinField::Bg_nT, std::move(Bg));
  return table;
}

TEST(SdkExamples, PageBlocksAreTheMarkedRegionsOfTheirFiles) {
  const fs::path source = LARMOR_SOURCE_DIR;
  const std::string page = text_of(source / "sdk/README.md");
  const std::string tag = "<!-- example: ";
  std::size_t examples = 0;
  for (auto at = page.find(tag); at != std::string::npos; at = page.find(tag, at + 1)) {
    const auto name_end = page.find(" -->", at);
    const std::string file = page.substr(at + tag.size(), name_end - at - tag.size());
    const auto block = page.find("```cpp\n", name_end) + 7;
    const std::string shown = page.substr(block, page.find("```\n", block) - block);
    const std::string region = marked_region(text_of(source / file));
    EXPECT_FALSE(region.empty()) << file << " has no // [example] region";
    EXPECT_EQ(shown, region) << "sdk/README.md's block for " << file << " differs from the file";
    ++examples;
  }
  EXPECT_EQ(examples, 6U) << "the page shows six examples";
}

TEST(SdkExamples, SchemaOutputIsFilledThroughItsKeysAndRefusesUndeclaredColumns) {
  harness::RecordingContext context;
  const auto out =
      run_example("example.peaks", {}, {{"per_spin", spins({1, 2, 3}, {5, 5, 5})}}, context);
  const auto& peaks = harness::product<Table>(out, "peaks");
  EXPECT_TRUE(peaks.schema().problems_of(peaks).empty());
  const auto t = peaks[RealColumn{"t_peak_s", "s", ""}];
  EXPECT_EQ(std::vector<double>(t.begin(), t.end()), (std::vector<double>{1, 2, 3}));
  Table table(peaks.schema());
  EXPECT_THROW(table.set(RealColumn{"undeclared_s", "s", ""}, {1.0}), std::logic_error);
}

TEST(SdkExamples, OptionalInputIsNullWhenUnconnected) {
  harness::RecordingContext context;
  const RealColumn mean{"mean_Bg_nT", "nT", ""};
  const auto alone =
      run_example("example.mean_field", {}, {{"per_spin", spins({1, 2, 3}, {1, 2, 6})}}, context);
  EXPECT_DOUBLE_EQ(harness::product<Table>(alone, "mean").value(mean), 3.0);
  auto offset = std::make_shared<Table>();
  offset->add_column("offset_nT", "nT", std::vector<double>{0.5});
  const auto with_offset =
      run_example("example.mean_field", {},
                  {{"per_spin", spins({1, 2, 3}, {1, 2, 6})}, {"offset", offset}}, context);
  EXPECT_DOUBLE_EQ(harness::product<Table>(with_offset, "mean").value(mean), 2.5);
}

TEST(SdkExamples, ParameterGroupParametersBelongToTheStage) {
  harness::RecordingContext context;
  const auto out = run_example("example.count_spins", {{"from_s", "1.5"}, {"to_s", "3"}},
                               {{"per_spin", spins({1, 2, 3, 4}, {0, 0, 0, 0})}}, context);
  EXPECT_EQ(harness::product<Table>(out, "count").value(IntegerColumn{"spins", "", ""}), 2);
}

TEST(SdkExamples, RegistryPicksTheReaderWhoseSniffAccepts) {
  harness::RecordingContext context;
  const TextColumn value{"value", "", ""};
  const auto equals = run_example("example.any_pairs", {{"text", "a=1\nb=2"}}, {}, context);
  EXPECT_EQ(harness::product<Table>(equals, "pairs").value(value, 1), "2");
  const auto colon = run_example("example.any_pairs", {{"text", "a:7"}}, {}, context);
  EXPECT_EQ(harness::product<Table>(colon, "pairs").value(value), "7");
  EXPECT_NE(context.text().find("format colon"), std::string::npos) << context.text();
  EXPECT_THROW(run_example("example.any_pairs", {{"text", "a 1"}}, {}, context), DataError);
}

TEST(SdkExamples, QuantitiesRowsPairInTheSummary) {
  harness::RecordingContext context;
  const auto out =
      run_example("example.spin_rate", {}, {{"per_spin", spins({10, 11}, {0, 0})}}, context);
  auto truth = QuantitiesBuilder("truth").measured("omega_s", 719.0, no_value, "deg/s", 10).build();
  const auto summary = harness::run_stage_with_lists(
      "report.summary", {}, {{"quantities", {out.at("quantities"), truth}}}, context);
  const auto& table = harness::product<Table>(summary, "summary");
  const auto quantity = table.strings("quantity");
  const auto row = static_cast<std::size_t>(std::find(quantity.begin(), quantity.end(), "omega_s") -
                                            quantity.begin());
  ASSERT_LT(row, table.rows());
  EXPECT_EQ(table.strings("source")[row], "example.spin_rate");
  EXPECT_DOUBLE_EQ(table.doubles("value")[row], 720.0);
  EXPECT_DOUBLE_EQ(table.doubles("value_minus_truth")[row], 1.0);
}

TEST(SdkExamples, DocumentCarriesItsTextAndFiles) {
  harness::RecordingContext context;
  const auto out =
      run_example("example.field_page", {}, {{"per_spin", spins({1, 2}, {5e4, 5e4})}}, context);
  const auto& page = dynamic_cast<const Document&>(*out.at("page"));
  EXPECT_EQ(page.file_extension(), "html");
  EXPECT_NE(page.text.find("2 spins, pipeline (none)"), std::string::npos) << page.text;
  ASSERT_EQ(page.files().size(), 1U);
  EXPECT_EQ(page.files()[0].name, "Bg.csv");
}

}  // namespace
