// Fuzz target: `--set` overrides, each line of the input one `--set` argument, applied by the
// host's load_pipeline to pipelines/per-spin-field.yaml and validated against the build tree's
// plugins. Its promise is checked on every input: either a resolved pipeline and no problem,
// or no pipeline and at least one problem, each with a message.

#include <string>
#include <string_view>
#include <vector>

#include "fuzz_support.hpp"
#include "harness.hpp"
#include "pipeline.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> overrides;
  std::string_view text(reinterpret_cast<const char*>(data), size);
  while (!text.empty()) {
    const auto end = std::min(text.find('\n'), text.size());
    overrides.emplace_back(text.substr(0, end));
    text.remove_prefix(std::min(end + 1, text.size()));
  }
  const std::filesystem::path pipeline_file = LARMOR_FUZZ_SET_PIPELINE;
  host::Diagnostics problems;
  std::optional<host::ResolvedPipeline> pipeline;
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(
      {}, pipeline =
              host::load_pipeline(pipeline_file, overrides, harness::build_registry(), problems));
  fuzz::require(
      pipeline.has_value() == problems.empty(),
      pipeline ? "a pipeline resolved with problems" : "a pipeline refused without a problem");
  for (const auto& problem : problems)
    fuzz::require(!problem.message.empty(), "a problem without a message");
  return 0;
}
