#include "runner.hpp"

#include <fcntl.h>
#include <fmt/chrono.h>
#include <fmt/format.h>
#include <openssl/evp.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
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
  // A copy: with --keep-going the log is written while stages still run.
  [[nodiscard]] std::string text() {
    const std::lock_guard lock(mutex_);
    return text_;
  }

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
  HostContext(std::string id,
              RunLog& log,
              std::function<RunProvenance()> provenance,
              const std::atomic<bool>& stop,
              std::string stop_message)
      : id_(std::move(id)),
        log_(log),
        provenance_(std::move(provenance)),
        stop_(stop),
        stop_message_(std::move(stop_message)) {}
  [[nodiscard]] std::string_view stage_id() const override { return id_; }
  void log(LogLevel level, std::string message) override { log_.write(level, id_, message); }
  void progress(double fraction) override { log_.progress(id_, fraction); }
  void record_input_file(const fs::path& file) override { log_.record_input_file(file); }
  [[nodiscard]] RunProvenance run_provenance() const override { return provenance_(); }
  [[nodiscard]] bool stop_requested() const override {
    return stop_.load(std::memory_order_relaxed);
  }
  void throw_if_stopped() const override {
    if (stop_requested()) throw StopRequested(stop_message_);
  }

 private:
  std::string id_;
  RunLog& log_;
  std::function<RunProvenance()> provenance_;
  const std::atomic<bool>& stop_;
  std::string stop_message_;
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
  doc["command_line"] = options.command_line;
  doc["overrides"] = options.overrides;
  doc["jobs"] = options.jobs;
  doc["stage_timeout_s"] = options.stage_timeout_s;
  doc["stages"] = nlohmann::json::array();
  // Every seed a stage takes, from the file, --set or its default: with the inputs' hashes,
  // what a rerun needs to give the same products.
  doc["seeds"] = nlohmann::json::object();
  std::map<fs::path, std::string> plugin_sha256;
  std::map<std::string, double> seconds_of;
  for (const auto& timing : result.timings) seconds_of[timing.stage] = timing.seconds;
  doc["run_seconds"] = result.total_seconds;
  for (const auto& stage : pipeline.stages) {
    nlohmann::json params = nlohmann::json::object();
    for (const auto& p : stage.params) {
      params[p.name] = {{"value", p.value}, {"source", p.source}};
      if (p.name.find("seed") != std::string::npos) doc["seeds"][stage.id + "." + p.name] = p.value;
    }
    auto& plugin_hash = plugin_sha256[stage.loaded->plugin_file];
    if (plugin_hash.empty()) plugin_hash = sha256_of_file(stage.loaded->plugin_file);
    doc["stages"].push_back({{"id", stage.id},
                             {"type", stage.type},
                             {"plugin", stage.loaded->plugin_name},
                             {"plugin_version", stage.loaded->plugin_version},
                             {"plugin_file", stage.loaded->plugin_file.string()},
                             {"plugin_sha256", plugin_hash},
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

// --- The run folder ---------------------------------------------------------------------
//
// Without --keep-going the whole run folder is committed at once: the products,
// provenance.json and larmor.log are written into a staging folder beside the run folder (the
// same file system), which then takes the run folder's place by one rename(2) when there is no
// run folder yet, or by one renameat2(RENAME_EXCHANGE) when there is. Either call swaps
// directory entries in a single step of the kernel, so a process killed at any moment leaves
// the run folder as it was (the previous run's complete products, or none) or as the new run
// made it, never a mixture. Files in the old folder that are not a previous run's (a user's
// notes) are hard-linked into the staging folder first, so the exchange keeps them. What a
// killed run leaves behind (a staging folder, an exchanged-out old folder, a .partial file) is
// removed by the next run into the same folder. This guards against a killed process, not a
// lost machine: nothing is fsync'ed.

// The failure's "stage" when the run folder could not be written (no stage id has brackets).
constexpr const char* kRunFolderStage = "(run folder)";

// The names a run's provenance.json lists as its own: its products, the files being written
// when it was last rewritten, and the two run files.
std::set<std::string> files_of_previous_run(const fs::path& run_folder) {
  std::set<std::string> names{"provenance.json", "larmor.log"};
  std::ifstream in(run_folder / "provenance.json");
  if (!in) return names;
  const auto previous = nlohmann::json::parse(in, nullptr, false);
  if (previous.is_discarded() || !previous.is_object()) return names;
  for (const char* key : {"products", "writing"}) {
    const auto list = previous.find(key);
    if (list == previous.end() || !list->is_array()) continue;
    for (const auto& name : *list)
      if (name.is_string()) names.insert(fs::path(name.get<std::string>()).filename().string());
  }
  return names;
}

// A temporary file of write_file_atomically, left by a killed run.
bool is_partial_file(const std::string& name) {
  return name.size() > 9 && name.front() == '.' && name.ends_with(".partial");
}

// The run folder as one absolute path without a trailing separator and through symbolic links,
// so that the exchange swaps the folder itself, never a link to it.
fs::path real_run_folder(const fs::path& run_folder) {
  auto folder = fs::weakly_canonical(fs::absolute(run_folder));
  if (folder.filename().empty()) folder = folder.parent_path();
  return folder;
}

std::string staging_prefix(const fs::path& run_folder) {
  return "." + run_folder.filename().string() + ".larmor-staging-";
}

// Removes staging folders beside the run folder that killed runs left: those whose process is
// gone (a live one belongs to a run still writing).
void remove_stale_staging(const fs::path& run_folder) {
  const auto prefix = staging_prefix(run_folder);
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(run_folder.parent_path(), error)) {
    const auto name = entry.path().filename().string();
    if (!name.starts_with(prefix)) continue;
    const auto pid_text = name.substr(prefix.size());
    char* end = nullptr;
    const long pid = std::strtol(pid_text.c_str(), &end, 10);
    const bool alive = end != pid_text.c_str() && *end == '\0' && pid > 0 &&
                       pid != static_cast<long>(::getpid()) &&
                       (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM);
    if (alive) continue;
    std::error_code ignored;
    fs::remove_all(entry.path(), ignored);
  }
}

// A fresh, empty staging folder beside the run folder.
fs::path make_staging_folder(const fs::path& run_folder) {
  fs::create_directories(run_folder.parent_path());
  remove_stale_staging(run_folder);
  const auto staging =
      run_folder.parent_path() / (staging_prefix(run_folder) + std::to_string(::getpid()));
  std::error_code ignored;
  fs::remove_all(staging, ignored);
  std::error_code error;
  fs::create_directory(staging, error);
  if (error)
    throw std::runtime_error(
        fmt::format("cannot create the staging folder {} beside the run "
                    "folder: {}",
                    staging.string(), error.message()));
  return staging;
}

// Makes the staging folder the run folder in one step (see above); the staging folder is gone
// afterwards, and so are the previous run's files.
void publish_staging_folder(const fs::path& staging, const fs::path& run_folder) {
  std::error_code error;
  const auto status = fs::symlink_status(run_folder, error);
  if (!fs::exists(status)) {
    if (::rename(staging.c_str(), run_folder.c_str()) != 0)
      throw std::runtime_error(
          fmt::format("cannot make {} the run folder {}: {}", staging.string(), run_folder.string(),
                      std::error_code(errno, std::generic_category()).message()));
    return;
  }
  if (!fs::is_directory(status))
    throw std::runtime_error(
        fmt::format("the run folder {} exists and is not a folder", run_folder.string()));
  // The user's files stay: linked into the new folder (a hard link shares the file, it copies
  // nothing), unless a new product takes the name.
  const auto previous = files_of_previous_run(run_folder);
  for (const auto& entry : fs::directory_iterator(run_folder)) {
    const auto name = entry.path().filename().string();
    if (previous.count(name) || is_partial_file(name) || fs::exists(staging / name)) continue;
    fs::copy(entry.path(), staging / name,
             fs::copy_options::recursive | fs::copy_options::create_hard_links |
                 fs::copy_options::copy_symlinks);
  }
  if (::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, run_folder.c_str(), RENAME_EXCHANGE) != 0)
    throw std::runtime_error(fmt::format(
        "cannot exchange the staging folder {} with the run folder {} (renameat2 "
        "RENAME_EXCHANGE; the run folder must be on the same file system as its parent folder, "
        "not a mount point of its own): {}",
        staging.string(), run_folder.string(),
        std::error_code(errno, std::generic_category()).message()));
  std::error_code ignored;
  fs::remove_all(staging, ignored);  // now the previous run's folder
}

// The files a product becomes: a table or other product is STAGE.OUTPUT.EXT; a document
// (document.hpp) is STAGE.EXT with its files beside it as STAGE.NAME.
struct PlannedFile {
  std::string stage;
  std::string name;
  std::function<void(std::ostream&)> writer;
  bool document = false;
};

std::vector<PlannedFile> files_of_product(const std::string& stage_id,
                                          const std::string& output_name,
                                          const std::shared_ptr<const Product>& product) {
  std::vector<PlannedFile> planned;
  if (const auto document = std::dynamic_pointer_cast<const Document>(product)) {
    planned.push_back({stage_id, fmt::format("{}.{}", stage_id, document->file_extension()),
                       [document](std::ostream& out) { document->write(out); }, true});
    for (const auto& attached : document->files())
      planned.push_back({stage_id, stage_id + "." + attached.name,
                         [document, &attached](std::ostream& out) { out << attached.content; }});
    return planned;
  }
  planned.push_back({stage_id,
                     fmt::format("{}.{}.{}", stage_id, output_name, product->file_extension()),
                     [product](std::ostream& out) { product->write(out); }});
  return planned;
}

// A write error names the file in the run folder, not its temporary place in the staging folder.
std::string in_run_folder(std::string message, const fs::path& staging, const fs::path& folder) {
  const auto from = staging.string();
  for (auto at = message.find(from); at != std::string::npos;
       at = message.find(from, at + folder.string().size()))
    message.replace(at, from.size(), folder.string());
  return message;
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
  const fs::path run_folder = real_run_folder(options.run_folder);
  std::map<std::pair<std::string, std::string>, std::shared_ptr<const Product>> store;
  const auto seconds_since = [](std::chrono::steady_clock::time_point begin) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  };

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
  std::vector<std::chrono::steady_clock::time_point> started_at(count);
  const auto stop_flags = std::make_unique<std::atomic<bool>[]>(count);
  std::mutex mutex;
  std::condition_variable changed;
  bool stopped = false;  // a stage failed without keep_going: start nothing more
  bool run_done = false;
  std::size_t running = 0;
  // A stage is done once it has run (or failed, or was skipped): provenance.json's
  // not_finished are the others. Set before its products are written (state[] just after).
  std::vector<char> done(count, 0);

  // Copies of what provenance.json says, taken with the lock held.
  const auto provenance_text = [&](const RunResult& state_of_run,
                                   const std::vector<std::string>& writing, bool in_progress) {
    std::vector<std::string> not_finished;
    for (std::size_t i = 0; i < count; ++i)
      if (!done[i]) not_finished.push_back(pipeline.stages[i].id);
    auto doc = provenance(pipeline, options, log.hashed_input_files(), started, state_of_run);
    if (in_progress) {
      if (state_of_run.failures.empty()) doc.erase("error");
      doc["status"] = "partial";
      doc["in_progress"] = true;
      doc["not_finished"] = not_finished;
      doc["writing"] = writing;
      if (!doc.contains("failures")) {
        doc["failures"] = nlohmann::json::array();
        for (const auto& failure : state_of_run.failures)
          doc["failures"].push_back({{"stage", failure.stage}, {"message", failure.message}});
      }
    }
    return doc.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  };

  // --keep-going: the run folder is live. It is first replaced (one exchange, as above) by a
  // folder holding only a provenance.json that says the run is partial and in progress; then
  // each stage's products are written as it finishes, and provenance.json is rewritten after
  // each stage, naming the failures and the stages not finished, until the end gives the final
  // status. A provenance.json names the files about to be written ("writing") before they are,
  // so the next run removes them as this run's, even if it was killed halfway.
  std::mutex write_mutex;  // one stage's files and provenance.json at a time
  std::set<std::string> names_written;
  const auto rewrite_provenance = [&](const std::vector<std::string>& writing, bool in_progress) {
    RunResult snapshot;
    std::string text;
    {
      const std::lock_guard lock(mutex);
      snapshot.failures = result.failures;
      snapshot.skipped = result.skipped;
      snapshot.written = result.written;
      snapshot.ok = false;
      for (auto& timing : timing_of)
        if (timing) snapshot.timings.push_back(*timing);
      if (!snapshot.failures.empty()) {
        snapshot.failed_stage = snapshot.failures.front().stage;
        snapshot.message = snapshot.failures.front().message;
      }
      text = provenance_text(snapshot, writing, in_progress);
    }
    write_file_atomically(run_folder / "provenance.json", text);
    write_file_atomically(run_folder / "larmor.log", log.text());
  };
  if (options.keep_going) {
    const auto staging = make_staging_folder(run_folder);
    {
      const std::lock_guard lock(mutex);
      write_file_atomically(staging / "provenance.json", provenance_text(result, {}, true));
    }
    write_file_atomically(staging / "larmor.log", log.text());
    publish_staging_folder(staging, run_folder);
  }
  const auto write_products_of = [&](std::size_t i) {
    const auto& stage_id = pipeline.stages[i].id;
    std::vector<PlannedFile> planned;
    {
      const std::lock_guard lock(mutex);
      for (const auto& [from_stage, output_name] : pipeline.outputs) {
        if (from_stage != stage_id) continue;
        const auto found = store.find({from_stage, output_name});
        if (found == store.end()) continue;
        for (auto& file : files_of_product(from_stage, output_name, found->second))
          planned.push_back(std::move(file));
      }
    }
    if (planned.empty()) return;
    const std::lock_guard writing_lock(write_mutex);
    std::vector<std::string> names;
    std::string clash;
    for (const auto& file : planned) {
      if (names_written.count(file.name) || std::count(names.begin(), names.end(), file.name))
        clash = file.name;
      names.push_back(file.name);
    }
    std::string failure;
    if (!clash.empty()) {
      failure = fmt::format(
          "its products would be written as {}, which another product of the "
          "run already is",
          clash);
    } else {
      rewrite_provenance(names, true);
      try {
        for (const auto& file : planned) {
          write_file_atomically(run_folder / file.name, file.writer);
          names_written.insert(file.name);
          const std::lock_guard lock(mutex);
          result.written.push_back(run_folder / file.name);
          if (file.document) result.documents.push_back(run_folder / file.name);
        }
      } catch (const std::exception& e) {
        failure = e.what();
      }
    }
    if (!failure.empty()) {
      log.write(LogLevel::error, stage_id, failure);
      const std::lock_guard lock(mutex);
      result.failures.push_back({stage_id, failure});
    }
  };
  const auto after_stage = [&](std::size_t i) {
    if (!options.keep_going) return;
    write_products_of(i);
    const std::lock_guard writing_lock(write_mutex);
    try {
      rewrite_provenance({}, true);
    } catch (const std::exception& e) {  // the next rewrite may succeed; the end says it
      log.write(LogLevel::error, "larmor", e.what());
    }
  };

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
    HostContext context(
        stage.id, log,
        [&] { return provenance_so_far(pipeline, options, pipeline_sha256, started, log); },
        stop_flags[i],
        fmt::format("stage '{}' stopped: it ran past its time limit of {} s (--stage-timeout)",
                    stage.id, options.stage_timeout_s));
    const auto begin = std::chrono::steady_clock::now();
    try {
      stage.instance->run(context);
      context.throw_if_stopped();  // a stage that returns after the request has not finished
      std::vector<std::pair<std::string, std::shared_ptr<const Product>>> produced;
      for (auto* output : stage.instance->outputs()) {
        auto product = output->take();
        if (!product)
          throw std::logic_error(fmt::format("stage type {} did not produce its output '{}'",
                                             stage.type, output->spec().name));
        check_output_schema(stage.type, *output, *product);
        produced.emplace_back(output->spec().name, std::move(product));
      }
      const double seconds = seconds_since(begin);
      log.clear_progress();
      log.write(LogLevel::debug, stage.id, fmt::format("done in {:.3f} s", seconds));
      const std::lock_guard lock(mutex);
      for (auto& [name, product] : produced) store[{stage.id, name}] = std::move(product);
      timing_of[i] = StageTiming{stage.id, stage.type, seconds};
      done[i] = 1;
    } catch (const std::exception& e) {
      log.clear_progress();
      log.write(LogLevel::error, stage.id, e.what());
      const std::lock_guard lock(mutex);
      result.failures.push_back({stage.id, e.what()});
      done[i] = 1;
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
        done[i] = 1;
        changed.notify_all();
        continue;
      }
      for (const auto& connection : stage.connections)
        stage.instance->find_input(connection.input)
            ->bind(store.at({connection.from_stage, connection.from_output}),
                   connection.from_stage + "." + connection.from_output);
      state[i] = State::running;
      started_at[i] = std::chrono::steady_clock::now();
      ++running;
      lock.unlock();
      run_stage(i);
      after_stage(i);
      lock.lock();
      state[i] = State::finished;
      --running;
      changed.notify_all();
    }
    changed.notify_all();
  };

  // The watchdog: a stage past its time limit is asked to stop (StageContext::stop_requested);
  // one that has not returned a grace period later cannot be waited for, so the run ends here:
  // its failure is recorded, the run folder is written as for any failed run (nothing of the
  // stuck stage, no half-written file), and larmor exits with kExitStageDidNotStop.
  const auto watchdog = [&] {
    if (options.stage_timeout_s <= 0) return;
    const auto limit = std::chrono::duration<double>(options.stage_timeout_s);
    const auto grace = std::chrono::duration<double>(std::max(0.0, options.stop_grace_s));
    std::unique_lock lock(mutex);
    while (!run_done) {
      changed.wait_for(lock, std::chrono::milliseconds(50));
      const auto now = std::chrono::steady_clock::now();
      for (std::size_t i = 0; i < count; ++i) {
        if (state[i] != State::running || now - started_at[i] < limit) continue;
        const auto& id = pipeline.stages[i].id;
        if (!stop_flags[i].exchange(true))
          log.write(LogLevel::warning, id,
                    fmt::format("ran past its time limit of {} s: asked to stop",
                                options.stage_timeout_s));
        if (now - started_at[i] < limit + grace) continue;
        const auto message = fmt::format(
            "stage '{}' ran past its time limit of {} s and did not stop within the grace "
            "period of {} s: larmor ended the run (exit code {})",
            id, options.stage_timeout_s, options.stop_grace_s, kExitStageDidNotStop);
        log.write(LogLevel::error, id, message);
        result.failures.push_back({id, message});
        stopped = true;
        RunResult snapshot;
        snapshot.failures = result.failures;
        snapshot.skipped = result.skipped;
        snapshot.written = result.written;
        for (auto& timing : timing_of)
          if (timing) snapshot.timings.push_back(*timing);
        snapshot.failed_stage = snapshot.failures.front().stage;
        snapshot.message = snapshot.failures.front().message;
        snapshot.total_seconds = seconds_since(run_begin);
        if (!options.keep_going) snapshot.written.clear();
        std::vector<std::string> not_finished;
        for (std::size_t j = 0; j < count; ++j)
          if (!done[j]) not_finished.push_back(pipeline.stages[j].id);
        auto doc = provenance(pipeline, options, log.hashed_input_files(), started, snapshot);
        doc["not_finished"] = not_finished;
        const auto text = doc.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
        lock.unlock();
        try {
          if (options.keep_going) {
            const std::lock_guard writing_lock(write_mutex);
            write_file_atomically(run_folder / "provenance.json", text);
            write_file_atomically(run_folder / "larmor.log", log.text());
          } else {
            const auto staging = make_staging_folder(run_folder);
            write_file_atomically(staging / "provenance.json", text);
            write_file_atomically(staging / "larmor.log", log.text());
            publish_staging_folder(staging, run_folder);
          }
        } catch (const std::exception& e) {
          std::cerr << "error: " << e.what() << '\n';
        }
        std::cerr << "error: " << message << '\n';
        std::cerr.flush();
        std::_Exit(kExitStageDidNotStop);
      }
    }
  };
  std::thread watchdog_thread(watchdog);

  const std::size_t jobs =
      std::clamp<std::size_t>(options.jobs, 1, std::max<std::size_t>(count, 1));
  std::vector<std::thread> helpers;
  for (std::size_t k = 1; k < jobs; ++k) helpers.emplace_back(worker);
  worker();
  for (auto& helper : helpers) helper.join();
  {
    const std::lock_guard lock(mutex);
    run_done = true;
  }
  changed.notify_all();
  watchdog_thread.join();
  for (auto& timing : timing_of)
    if (timing) result.timings.push_back(std::move(*timing));
  result.ok = result.failures.empty();
  if (!result.ok) {
    result.failed_stage = result.failures.front().stage;
    result.message = result.failures.front().message;
  }

  const auto write_begin = std::chrono::steady_clock::now();
  if (options.keep_going) {
    log.write(LogLevel::info, "larmor",
              fmt::format("wrote {} products to {}", result.written.size(), run_folder.string()));
    result.write_seconds = seconds_since(write_begin);
    if (!result.ok) {
      std::vector<std::string> failed;
      for (const auto& failure : result.failures) failed.push_back(failure.stage);
      log.write(LogLevel::error, "larmor",
                fmt::format("run partial: {} failed, {} skipped", fmt::join(failed, ", "),
                            result.skipped.size()));
    }
    result.total_seconds = seconds_since(run_begin);
    const std::lock_guard writing_lock(write_mutex);
    write_file_atomically(run_folder / "provenance.json",
                          provenance(pipeline, options, log.hashed_input_files(), started, result)
                                  .dump(2, ' ', false, nlohmann::json::error_handler_t::replace) +
                              "\n");
    write_file_atomically(run_folder / "larmor.log", log.text());
    return result;
  }

  const auto staging = make_staging_folder(run_folder);
  const auto fail_writing = [&](const std::string& stage, const std::string& message) {
    log.write(LogLevel::error, stage, message);
    result.failures.push_back({stage, message});
    result.ok = false;
    result.failed_stage = result.failures.front().stage;
    result.message = result.failures.front().message;
  };
  if (result.ok) {
    // Every file first, so that two products naming the same file stop the run before any
    // is written.
    std::vector<PlannedFile> planned;
    for (const auto& [stage_id, output_name] : pipeline.outputs)
      for (auto& file : files_of_product(stage_id, output_name, store.at({stage_id, output_name})))
        planned.push_back(std::move(file));
    std::map<std::string, std::string> writer_of;
    for (const auto& p : planned) {
      const auto [existing, inserted] = writer_of.emplace(p.name, p.stage);
      if (inserted) continue;
      fail_writing(p.stage, fmt::format("the products of stages '{}' and '{}' would both be "
                                        "written as {}",
                                        existing->second, p.stage, p.name));
      planned.clear();
      break;
    }
    try {
      for (const auto& p : planned) {
        write_file_atomically(staging / p.name, p.writer);
        result.written.push_back(run_folder / p.name);
        if (p.document) result.documents.push_back(run_folder / p.name);
      }
      if (!planned.empty())
        log.write(
            LogLevel::info, "larmor",
            fmt::format("wrote {} products to {}", result.written.size(), run_folder.string()));
    } catch (const std::exception& e) {
      // A full disk or a file size limit: none of this run's products is published.
      for (const auto& file : result.written) fs::remove(staging / file.filename());
      result.written.clear();
      result.documents.clear();
      fail_writing(kRunFolderStage, in_run_folder(e.what(), staging, run_folder));
    }
  }
  result.write_seconds = seconds_since(write_begin);
  if (!result.ok)
    log.write(
        LogLevel::error, "larmor",
        fmt::format("run stopped in stage '{}'; no product was written", result.failed_stage));
  result.total_seconds = seconds_since(run_begin);
  try {
    write_file_atomically(staging / "provenance.json",
                          provenance(pipeline, options, log.hashed_input_files(), started, result)
                                  .dump(2, ' ', false, nlohmann::json::error_handler_t::replace) +
                              "\n");
    write_file_atomically(staging / "larmor.log", log.text());
    publish_staging_folder(staging, run_folder);
  } catch (const std::exception& e) {
    // Not even provenance.json could be written: the run folder stays as it was, and nothing
    // claims the run succeeded.
    std::error_code ignored;
    fs::remove_all(staging, ignored);
    result.written.clear();
    result.documents.clear();
    fail_writing(kRunFolderStage, in_run_folder(e.what(), staging, run_folder) +
                                      "; the run folder was left as it was");
    result.failed_stage = result.failures.back().stage;
    result.message = result.failures.back().message;
  }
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
