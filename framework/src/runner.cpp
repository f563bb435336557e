#include "runner.hpp"

#include <fmt/chrono.h>
#include <fmt/format.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "larmor/atomic_file.hpp"
#include "larmor/document.hpp"
#include "larmor/flight/flight.hpp"
#include "larmor/geo/versions.hpp"
#include "larmor/physics/version.hpp"
#include "larmor/table.hpp"
#include "larmor/version.hpp"

namespace larmor::host {

namespace fs = std::filesystem;

std::string sha256_of_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return {};
  EVP_MD_CTX* context = EVP_MD_CTX_new();
  EVP_DigestInit_ex(context, EVP_sha256(), nullptr);
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    EVP_DigestUpdate(context, buffer.data(), static_cast<std::size_t>(in.gcount()));
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestFinal_ex(context, digest, &length);
  EVP_MD_CTX_free(context);
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) hex += fmt::format("{:02x}", digest[i]);
  return hex;
}

namespace {

std::string utc_now() {
  return fmt::format("{:%Y-%m-%dT%H:%M:%S}Z",
                     std::chrono::floor<std::chrono::seconds>(std::chrono::system_clock::now()));
}

const char* level_name(LogLevel level) {
  switch (level) {
    case LogLevel::debug:
      return "debug";
    case LogLevel::info:
      return "info";
    case LogLevel::warning:
      return "warning";
    case LogLevel::error:
      return "error";
  }
  return "?";
}

// The run's log. Stages may run on several threads at once, so every member locks.
class RunLog {
 public:
  explicit RunLog(bool verbose) : verbose_(verbose), tty_(isatty(STDERR_FILENO) == 1) {}
  void write(LogLevel level, const std::string& source, const std::string& message) {
    const std::lock_guard lock(mutex_);
    clear_progress_locked();
    const auto line = fmt::format("[{}] {}: {}", source, level_name(level), message);
    text_ += utc_now() + " " + line + "\n";
    if (level != LogLevel::debug || verbose_) std::cerr << line << '\n';
  }
  void progress(const std::string& source, double fraction) {
    if (!tty_) return;
    const std::lock_guard lock(mutex_);
    std::cerr << fmt::format("\r[{}] {:3.0f}%", source, 100.0 * std::clamp(fraction, 0.0, 1.0))
              << std::flush;
    progress_shown_ = true;
  }
  void clear_progress() {
    const std::lock_guard lock(mutex_);
    clear_progress_locked();
  }
  void record_input_file(const fs::path& file) {
    const std::lock_guard lock(mutex_);
    input_files_.insert(fs::absolute(file));
  }
  // The input files recorded until now with their SHA-256, each file hashed once per run (a
  // report stage asks during the run, provenance.json at its end).
  std::vector<RunProvenance::InputFile> hashed_input_files() {
    std::set<fs::path> files;
    {
      const std::lock_guard lock(mutex_);
      files = input_files_;
    }
    std::vector<RunProvenance::InputFile> hashed;
    for (const auto& file : files) {
      std::string hash;
      {
        const std::lock_guard lock(mutex_);
        if (const auto found = hashes_.find(file); found != hashes_.end()) hash = found->second;
      }
      if (hash.empty()) {
        hash = sha256_of_file(file);
        const std::lock_guard lock(mutex_);
        hashes_[file] = hash;
      }
      hashed.push_back({file.string(), hash});
    }
    return hashed;
  }
  // After the run (no stage running).
  [[nodiscard]] const std::string& text() const { return text_; }

 private:
  void clear_progress_locked() {
    if (progress_shown_) std::cerr << "\r\033[K" << std::flush;
    progress_shown_ = false;
  }
  std::mutex mutex_;
  std::set<fs::path> input_files_;
  std::map<fs::path, std::string> hashes_;
  bool verbose_;
  bool tty_;
  bool progress_shown_ = false;
  std::string text_;
};

class HostContext final : public StageContext {
 public:
  HostContext(std::string id, RunLog& log, std::function<RunProvenance()> provenance)
      : id_(std::move(id)), log_(log), provenance_(std::move(provenance)) {}
  [[nodiscard]] std::string_view stage_id() const override { return id_; }
  void log(LogLevel level, std::string message) override { log_.write(level, id_, message); }
  void progress(double fraction) override { log_.progress(id_, fraction); }
  void record_input_file(const fs::path& file) override { log_.record_input_file(file); }
  [[nodiscard]] RunProvenance run_provenance() const override { return provenance_(); }

 private:
  std::string id_;
  RunLog& log_;
  std::function<RunProvenance()> provenance_;
};

std::map<std::string, std::string> all_library_versions() {
  auto libraries = geo::library_versions();
  libraries["LarmorCore"] = sdk_version();
  libraries["LarmorFlight"] = flight::library_version();
  libraries["LarmorPhysics"] = physics::library_version();
  libraries["nlohmann_json"] =
      fmt::format("{}.{}.{}", NLOHMANN_JSON_VERSION_MAJOR, NLOHMANN_JSON_VERSION_MINOR,
                  NLOHMANN_JSON_VERSION_PATCH);
  return libraries;
}

// What provenance.json will say, as far as it is known while stages run.
RunProvenance provenance_so_far(const ResolvedPipeline& pipeline,
                                const RunOptions& options,
                                const std::string& pipeline_sha256,
                                const std::string& started,
                                RunLog& log) {
  RunProvenance p;
  p.known = true;
  p.larmor_version = LARMOR_HOST_VERSION;
  p.sdk_abi_tag = LARMOR_SDK_ABI_TAG;
  p.pipeline_file = fs::absolute(pipeline.spec.file).string();
  p.pipeline_name = pipeline.spec.name;
  p.pipeline_sha256 = pipeline_sha256;
  p.overrides = options.overrides;
  p.started_utc = started;
  for (const auto& stage : pipeline.stages)
    p.stages.push_back(
        {stage.id, stage.type, stage.loaded->plugin_name, stage.loaded->plugin_version});
  p.input_files = log.hashed_input_files();
  for (const auto& [name, version] : all_library_versions())
    p.libraries.emplace_back(name, version);
  return p;
}

nlohmann::json provenance(const ResolvedPipeline& pipeline,
                          const RunOptions& options,
                          const std::vector<RunProvenance::InputFile>& input_files,
                          const std::string& started,
                          const RunResult& result) {
  nlohmann::json doc;
  doc["larmor_version"] = LARMOR_HOST_VERSION;
  doc["sdk_abi_tag"] = LARMOR_SDK_ABI_TAG;
  doc["pipeline"] = {{"file", fs::absolute(pipeline.spec.file).string()},
                     {"name", pipeline.spec.name},
                     {"sha256", sha256_of_file(pipeline.spec.file)}};
  doc["overrides"] = options.overrides;
  doc["jobs"] = options.jobs;
  doc["stages"] = nlohmann::json::array();
  std::map<std::string, double> seconds_of;
  for (const auto& timing : result.timings) seconds_of[timing.stage] = timing.seconds;
  doc["run_seconds"] = result.total_seconds;
  for (const auto& stage : pipeline.stages) {
    nlohmann::json params = nlohmann::json::object();
    for (const auto& p : stage.params) params[p.name] = {{"value", p.value}, {"source", p.source}};
    doc["stages"].push_back({{"id", stage.id},
                             {"type", stage.type},
                             {"plugin", stage.loaded->plugin_name},
                             {"plugin_version", stage.loaded->plugin_version},
                             {"plugin_file", stage.loaded->plugin_file.string()},
                             {"parameters", params}});
    if (const auto found = seconds_of.find(stage.id); found != seconds_of.end())
      doc["stages"].back()["seconds"] = found->second;
  }
  doc["input_files"] = nlohmann::json::array();
  for (const auto& file : input_files)
    doc["input_files"].push_back({{"path", file.path}, {"sha256", file.sha256}});
  doc["libraries"] = all_library_versions();
  doc["time_conventions"] = geo::time_conventions();
  doc["started_utc"] = started;
  doc["finished_utc"] = utc_now();
  doc["status"] = result.ok ? "ok" : (result.written.empty() ? "failed" : "partial");
  doc["products"] = nlohmann::json::array();
  for (const auto& file : result.written) doc["products"].push_back(file.filename().string());
  if (!result.ok) {
    doc["error"] = {{"stage", result.failed_stage}, {"message", result.message}};
    doc["failures"] = nlohmann::json::array();
    for (const auto& failure : result.failures)
      doc["failures"].push_back({{"stage", failure.stage}, {"message", failure.message}});
    doc["skipped"] = nlohmann::json::array();
    for (const auto& skipped : result.skipped)
      doc["skipped"].push_back({{"stage", skipped.stage}, {"reason", skipped.message}});
  }
  return doc;
}

// A rerun into the same folder must not leave the previous run's products beside its own
// provenance: remove the products the previous provenance.json lists (and nothing else).
void remove_previous_products(const fs::path& run_folder) {
  std::ifstream in(run_folder / "provenance.json");
  if (!in) return;
  const auto previous = nlohmann::json::parse(in, nullptr, false);
  if (previous.is_discarded() || !previous.contains("products")) return;
  for (const auto& name : previous["products"]) {
    const fs::path file = run_folder / fs::path(name.get<std::string>()).filename();
    std::error_code ignored;
    fs::remove(file, ignored);
  }
}

}  // namespace

void check_output_schema(std::string_view stage_type,
                         const OutputBase& output,
                         const Product& product) {
  const auto* table = dynamic_cast<const Table*>(&product);
  if (table == nullptr || !output.spec().schema) return;
  const auto problems = output.spec().schema->problems_of(*table);
  if (problems.empty()) return;
  throw std::logic_error(fmt::format("stage type {} wrote output '{}' against its schema {}: {}",
                                     stage_type, output.spec().name, output.spec().schema->name,
                                     fmt::join(problems, "; ")));
}

RunResult run_pipeline(ResolvedPipeline& pipeline, const RunOptions& options) {
  RunResult result;
  RunLog log(options.verbose);
  const auto started = utc_now();
  const auto run_begin = std::chrono::steady_clock::now();
  const std::string pipeline_sha256 = sha256_of_file(pipeline.spec.file);
  std::map<std::pair<std::string, std::string>, std::shared_ptr<const Product>> store;

  log.write(
      LogLevel::info, "larmor",
      fmt::format("running {} ({} stages)", pipeline.spec.file.string(), pipeline.stages.size()));

  // Stages run as soon as the stages they read from have finished, up to options.jobs at once,
  // each started in pipeline order among those ready (so jobs = 1 is the plain sequence).
  // Products are immutable once stored; the lock guards the store, the states and the result.
  enum class State { waiting, running, finished };
  const std::size_t count = pipeline.stages.size();
  std::vector<State> state(count, State::waiting);
  std::vector<std::vector<std::size_t>> sources(count);
  {
    std::map<std::string, std::size_t> index_of;
    for (std::size_t i = 0; i < count; ++i) index_of[pipeline.stages[i].id] = i;
    for (std::size_t i = 0; i < count; ++i)
      for (const auto& connection : pipeline.stages[i].connections)
        sources[i].push_back(index_of.at(connection.from_stage));
  }
  std::vector<std::optional<StageTiming>> timing_of(count);
  std::mutex mutex;
  std::condition_variable changed;
  bool stopped = false;  // a stage failed without keep_going: start nothing more
  std::size_t running = 0;

  // The next stage whose sources have all finished, or none; call with the lock held.
  const auto next_ready = [&]() -> std::optional<std::size_t> {
    for (std::size_t i = 0; i < count; ++i) {
      if (state[i] != State::waiting) continue;
      const bool ready = std::all_of(sources[i].begin(), sources[i].end(),
                                     [&](std::size_t j) { return state[j] == State::finished; });
      if (ready) return i;
    }
    return std::nullopt;
  };

  const auto run_stage = [&](std::size_t i) {
    auto& stage = pipeline.stages[i];
    HostContext context(stage.id, log, [&] {
      return provenance_so_far(pipeline, options, pipeline_sha256, started, log);
    });
    const auto begin = std::chrono::steady_clock::now();
    try {
      stage.instance->run(context);
      std::vector<std::pair<std::string, std::shared_ptr<const Product>>> produced;
      for (auto* output : stage.instance->outputs()) {
        auto product = output->take();
        if (!product)
          throw std::logic_error(fmt::format("stage type {} did not produce its output '{}'",
                                             stage.type, output->spec().name));
        check_output_schema(stage.type, *output, *product);
        produced.emplace_back(output->spec().name, std::move(product));
      }
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
      log.clear_progress();
      log.write(LogLevel::debug, stage.id, fmt::format("done in {:.3f} s", seconds));
      const std::lock_guard lock(mutex);
      for (auto& [name, product] : produced) store[{stage.id, name}] = std::move(product);
      timing_of[i] = StageTiming{stage.id, stage.type, seconds};
    } catch (const std::exception& e) {
      log.clear_progress();
      log.write(LogLevel::error, stage.id, e.what());
      const std::lock_guard lock(mutex);
      result.failures.push_back({stage.id, e.what()});
      if (!options.keep_going) stopped = true;
    }
  };

  const auto worker = [&] {
    std::unique_lock lock(mutex);
    while (true) {
      const auto next = stopped ? std::nullopt : next_ready();
      if (!next) {
        if (running == 0) break;  // nothing runs that could make another stage ready
        changed.wait(lock);
        continue;
      }
      const std::size_t i = *next;
      auto& stage = pipeline.stages[i];
      // With --keep-going a stage whose input came from a failed or skipped stage is skipped.
      std::string missing;
      for (const auto& connection : stage.connections)
        if (!store.count({connection.from_stage, connection.from_output}))
          missing = connection.from_stage + "." + connection.from_output;
      if (!missing.empty()) {
        const auto reason = fmt::format("not run: its input {} does not exist", missing);
        log.write(LogLevel::warning, stage.id, reason);
        result.skipped.push_back({stage.id, reason});
        state[i] = State::finished;
        changed.notify_all();
        continue;
      }
      for (const auto& connection : stage.connections)
        stage.instance->find_input(connection.input)
            ->bind(store.at({connection.from_stage, connection.from_output}),
                   connection.from_stage + "." + connection.from_output);
      state[i] = State::running;
      ++running;
      lock.unlock();
      run_stage(i);
      lock.lock();
      state[i] = State::finished;
      --running;
      changed.notify_all();
    }
    changed.notify_all();
  };

  const std::size_t jobs =
      std::clamp<std::size_t>(options.jobs, 1, std::max<std::size_t>(count, 1));
  std::vector<std::thread> helpers;
  for (std::size_t k = 1; k < jobs; ++k) helpers.emplace_back(worker);
  worker();
  for (auto& helper : helpers) helper.join();
  for (auto& timing : timing_of)
    if (timing) result.timings.push_back(std::move(*timing));
  result.ok = result.failures.empty();
  if (!result.ok) {
    result.failed_stage = result.failures.front().stage;
    result.message = result.failures.front().message;
  }

  fs::create_directories(options.run_folder);
  remove_previous_products(options.run_folder);
  const auto write_begin = std::chrono::steady_clock::now();
  if (result.ok || options.keep_going) {
    // Every file first, so that two products naming the same file stop the run before any
    // is written. A document is named after its stage (document.hpp), its files beside it.
    struct PlannedFile {
      std::string stage;
      fs::path file;
      std::function<void(std::ostream&)> writer;
    };
    std::vector<PlannedFile> planned;
    for (const auto& [stage_id, output_name] : pipeline.outputs) {
      const auto found = store.find({stage_id, output_name});
      if (found == store.end()) continue;  // its stage failed or was skipped (--keep-going)
      const auto* product = found->second.get();
      if (const auto* document = dynamic_cast<const Document*>(product)) {
        const auto page =
            options.run_folder / fmt::format("{}.{}", stage_id, document->file_extension());
        planned.push_back(
            {stage_id, page, [document](std::ostream& out) { document->write(out); }});
        result.documents.push_back(page);
        for (const auto& attached : document->files())
          planned.push_back({stage_id, options.run_folder / (stage_id + "." + attached.name),
                             [&attached](std::ostream& out) { out << attached.content; }});
        continue;
      }
      planned.push_back({stage_id,
                         options.run_folder / fmt::format("{}.{}.{}", stage_id, output_name,
                                                          product->file_extension()),
                         [product](std::ostream& out) { product->write(out); }});
    }
    std::map<fs::path, std::string> writer_of;
    for (const auto& p : planned) {
      const auto [existing, inserted] = writer_of.emplace(p.file.filename(), p.stage);
      if (inserted) continue;
      const auto message =
          fmt::format("the products of stages '{}' and '{}' would both be written as {}",
                      existing->second, p.stage, p.file.filename().string());
      log.write(LogLevel::error, p.stage, message);
      result.failures.push_back({p.stage, message});
      result.ok = false;
      result.failed_stage = result.failures.front().stage;
      result.message = result.failures.front().message;
      planned.clear();
      result.documents.clear();
      break;
    }
    for (const auto& p : planned) {
      write_file_atomically(p.file, p.writer);
      result.written.push_back(p.file);
    }
    log.write(
        LogLevel::info, "larmor",
        fmt::format("wrote {} products to {}", result.written.size(), options.run_folder.string()));
  }
  const auto seconds_since = [](std::chrono::steady_clock::time_point begin) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  };
  result.write_seconds = seconds_since(write_begin);
  if (!result.ok) {
    std::vector<std::string> failed;
    for (const auto& failure : result.failures) failed.push_back(failure.stage);
    log.write(LogLevel::error, "larmor",
              options.keep_going ? fmt::format("run partial: {} failed, {} skipped",
                                               fmt::join(failed, ", "), result.skipped.size())
                                 : fmt::format("run stopped in stage '{}'; no product was written",
                                               result.failed_stage));
  }
  result.total_seconds = seconds_since(run_begin);
  write_file_atomically(
      options.run_folder / "provenance.json",
      provenance(pipeline, options, log.hashed_input_files(), started, result).dump(2) + "\n");
  write_file_atomically(options.run_folder / "larmor.log", log.text());
  return result;
}

void print_timings(const RunResult& result, std::ostream& out) {
  std::size_t id_width = 9, type_width = 4;  // "(writing)"
  for (const auto& timing : result.timings) {
    id_width = std::max(id_width, timing.stage.size());
    type_width = std::max(type_width, timing.type.size());
  }
  out << fmt::format("{:<{}}  {:<{}}  {:>9}\n", "stage", id_width, "type", type_width, "time_s");
  double stages = 0;
  for (const auto& timing : result.timings) {
    out << fmt::format("{:<{}}  {:<{}}  {:>9.3f}\n", timing.stage, id_width, timing.type,
                       type_width, timing.seconds);
    stages += timing.seconds;
  }
  out << fmt::format("{:<{}}  {:<{}}  {:>9.3f}\n", "(stages)", id_width, "", type_width, stages);
  out << fmt::format("{:<{}}  {:<{}}  {:>9.3f}\n", "(writing)", id_width, "", type_width,
                     result.write_seconds);
  out << fmt::format("{:<{}}  {:<{}}  {:>9.3f}\n", "(run)", id_width, "", type_width,
                     result.total_seconds);
}

}  // namespace larmor::host
