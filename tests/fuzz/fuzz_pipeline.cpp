// Fuzz target: a pipeline file, parsed and validated by the host's load_pipeline against the
// build tree's plugins (what `larmor validate` and `larmor run` do before any stage runs).
// Its promise is checked on every input: either a resolved pipeline and no problem, or no
// pipeline and at least one problem, each with a message and the file or `--set` it is about.

#include "fuzz_support.hpp"
#include "harness.hpp"
#include "pipeline.hpp"

using namespace larmor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = fuzz::write_input(data, size, "pipeline.yaml");
  host::Diagnostics problems;
  std::optional<host::ResolvedPipeline> pipeline;
  LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(
      file, pipeline = host::load_pipeline(file, {}, harness::build_registry(), problems));
  fuzz::require(
      pipeline.has_value() == problems.empty(),
      pipeline ? "a pipeline resolved with problems" : "a pipeline refused without a problem");
  for (const auto& problem : problems)
    fuzz::require(
        !problem.message.empty() && problem.where.file == file.string(),
        "a problem without a message or not located in the pipeline file: " + problem.text());
  return 0;
}
