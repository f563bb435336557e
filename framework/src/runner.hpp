#pragma once
// Running a resolved pipeline: stages in dependency order, products owned by the store,
// then the run folder (products, provenance.json, larmor.log), each file written to a
// temporary name and renamed. A stage that throws stops the run; no product is written.

#include <filesystem>
#include <string>

#include "pipeline.hpp"

namespace larmor::host {

struct RunOptions {
  std::filesystem::path run_folder;
  std::vector<std::string> overrides;  // for provenance
  bool verbose = false;
};

struct RunResult {
  bool ok = false;
  std::string failed_stage;
  std::string message;
  std::vector<std::filesystem::path> written;
};

RunResult run_pipeline(ResolvedPipeline& pipeline, const RunOptions& options);

// Writes `content` to `file` through a temporary file in the same folder and a rename.
void write_file_atomically(const std::filesystem::path& file, const std::string& content);

// SHA-256 of a file as lowercase hex; empty when the file cannot be read.
std::string sha256_of_file(const std::filesystem::path& file);

}  // namespace larmor::host
