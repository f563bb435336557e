#pragma once
// What the host gives a running stage: logging, progress, provenance hooks, and the request to
// stop (a per-stage time limit, `larmor run --stage-timeout`).

#include <fmt/format.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

#include "larmor/provenance.hpp"

namespace larmor {

enum class LogLevel { debug, info, warning, error };

class StageContext {
 public:
  virtual ~StageContext() = default;

  [[nodiscard]] virtual std::string_view stage_id() const = 0;
  virtual void log(LogLevel level, std::string message) = 0;
  // Reports progress as a fraction in [0, 1]; shown on a terminal, silent otherwise.
  virtual void progress(double fraction) = 0;
  // Records a file the stage read, so provenance can hash it.
  virtual void record_input_file(const std::filesystem::path& file) = 0;
  // The run's provenance so far (pipeline, versions, stages, input files recorded until now
  // with their SHA-256). A context without a run gives one with `known` false.
  [[nodiscard]] virtual RunProvenance run_provenance() const { return {}; }

  // True once the host asks the stage to stop (it ran past its time limit). Long loops check it
  // once per iteration, also from worker threads (safe to call from any thread, cheap: an
  // atomic load); a worker that sees it returns, and the stage's own thread then calls
  // throw_if_stopped(). A context without a run never asks.
  [[nodiscard]] virtual bool stop_requested() const { return false; }
  // Throws StopRequested, whose message names the stage and its limit, once the host has asked
  // the stage to stop. Call it from the thread that runs Stage::run, never from a worker.
  virtual void throw_if_stopped() const {}

  template <class... Args>
  void info(fmt::format_string<Args...> format, Args&&... args) {
    log(LogLevel::info, fmt::format(format, std::forward<Args>(args)...));
  }
  template <class... Args>
  void warn(fmt::format_string<Args...> format, Args&&... args) {
    log(LogLevel::warning, fmt::format(format, std::forward<Args>(args)...));
  }
  template <class... Args>
  void debug(fmt::format_string<Args...> format, Args&&... args) {
    log(LogLevel::debug, fmt::format(format, std::forward<Args>(args)...));
  }
};

// An error in the data a stage was given (not a bug): the host reports it with the stage id
// and stops the run before anything is written.
class DataError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Thrown by StageContext::throw_if_stopped(): the stage stopped at the host's request. The host
// reports it as the stage's failure with its message ("stage 'ID' stopped: it ran past its time
// limit of S s"); a stage lets it pass (catching std::exception to add context must rethrow it).
class StopRequested : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace larmor
