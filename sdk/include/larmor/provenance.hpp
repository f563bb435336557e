#pragma once
// The run's provenance as far as it goes while a stage runs, for a stage that reports it (a
// reduction report): what the host writes into provenance.json at the end of the run, minus
// what only the end knows (products written, finish time, status). Read-only: the host makes
// a fresh copy for each call (StageContext::run_provenance()).

#include <string>
#include <utility>
#include <vector>

namespace larmor {

struct RunProvenance {
  struct Stage {
    std::string id, type, plugin, plugin_version;
  };
  struct InputFile {
    std::string path;    // absolute
    std::string sha256;  // lowercase hex; empty when the file cannot be read
  };

  bool known = false;  // false: the context has no run (a test, a plugin command)
  std::string larmor_version, sdk_abi_tag;
  std::string pipeline_file, pipeline_name, pipeline_sha256;
  std::vector<std::string> overrides;  // --set ... as given
  std::string started_utc;
  std::vector<Stage> stages;  // every stage of the pipeline, in its file's order
  // The files stages have recorded (StageContext::record_input_file) until now.
  std::vector<InputFile> input_files;
  std::vector<std::pair<std::string, std::string>> libraries;  // name, version
};

}  // namespace larmor
