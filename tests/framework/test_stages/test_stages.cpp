// Stages and commands for the host's own tests (never installed, built into a folder of their
// own): a table writer that can break its schema, fail, put no output or write many rows, a
// stage that runs for a given time (stopping when asked, or not), a reader whose inputs read
// columns that fit or do not fit the writer's schema, a command that runs a pipeline through the
// CommandHost, and a command that takes the name of one of the host's own.
#include <algorithm>
#include <chrono>
#include <thread>

#include "larmor/plugin_entry.hpp"
#include "larmor/sdk.hpp"

namespace {

using namespace larmor;

constexpr RealColumn time_s{"time_s", "s", "a time"};
constexpr RealColumn length_m{"length_m", "m", "a length, when known"};
constexpr RealColumn count_s{"count_s", "s", "a column nobody writes"};
constexpr RealColumn time_ms{"time_s", "ms", "the time in the wrong unit"};

const Schema written{
    .name = "TestTable",
    .doc = "a time and maybe a length",
    .columns = {time_s, length_m.optional()},
    .flags = {{.mask = 1, .name = "bad", .doc = "a bad row"}},
};

class Writer final : public Stage {
 public:
  Output<Table> table{this, "table", "the time and the length", written};
  Param<bool> fail{this, {.name = "fail", .doc = "throw a DataError", .default_value = false}};
  Param<bool> undeclared_column{
      this, {.name = "undeclared_column", .doc = "also write a column", .default_value = false}};
  Param<bool> undeclared_flag{
      this, {.name = "undeclared_flag", .doc = "also set flag bit 4", .default_value = false}};

  Param<bool> no_output{
      this,
      {.name = "no_output", .doc = "return without putting the table", .default_value = false}};
  Param<std::int64_t> rows{
      this,
      {.name = "rows", .doc = "rows to write (a large table fills a disk)", .default_value = 2}};

  void run(StageContext&) override {
    if (fail()) throw DataError("the writer was told to fail");
    if (no_output()) return;
    auto out = table.make();
    if (rows() != 2) {
      std::vector<double> times(static_cast<std::size_t>(std::max<std::int64_t>(rows(), 0)));
      for (std::size_t i = 0; i < times.size(); ++i) times[i] = 0.5 * static_cast<double>(i);
      out->set(time_s, std::move(times));
      table.put(out);
      return;
    }
    out->set(time_s, std::vector<double>{1.0, 2.0});
    if (undeclared_column()) out->add_column("extra", "", std::vector<double>{0.0, 0.0});
    if (undeclared_flag()) out->set_flags({0, 4});
    table.put(out);
  }
};
LARMOR_STAGE(Writer, "test.writer", "writes a TestTable of two rows");

class Reader final : public Stage {
 public:
  Input<Table> table{this, "table", "reads the time", {time_s}};
  OptionalInput<Table> needs_count{this, "needs_count", "reads a column not written", {count_s}};
  OptionalInput<Table> needs_ms{this, "needs_ms", "reads time_s in ms", {time_ms}};
  OptionalInput<Table> needs_length{this, "needs_length", "needs the length", {length_m}};
  Output<Table> copy{this, "copy", "the time it read", written};

  void run(StageContext&) override {
    auto out = copy.make();
    const auto times = table.get()[time_s];
    out->set(time_s, std::vector<double>(times.begin(), times.end()));
    copy.put(out);
  }
};
LARMOR_STAGE(Reader, "test.reader", "copies the time of a TestTable");

// A stage that takes `seconds` to run (sleeping in steps of 10 ms, so it uses no CPU) and then
// writes a table: with `cooperates` it checks the host's stop request every step, as the long
// loops of the real stages do; without, it ignores it (for the watchdog).
class Sleeper final : public Stage {
 public:
  Output<Table> table{this, "table", "the time it slept", written};
  Param<double> seconds{this, {.name = "seconds", .doc = "how long to run", .default_value = 0.0}};
  Param<bool> cooperates{
      this, {.name = "cooperates", .doc = "check the stop request", .default_value = true}};

  void run(StageContext& context) override {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds());
    while (std::chrono::steady_clock::now() < end) {
      if (cooperates()) context.throw_if_stopped();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    auto out = table.make();
    out->set(time_s, std::vector<double>{seconds()});
    table.put(out);
  }
};
LARMOR_STAGE(Sleeper, "test.sleeper", "runs for a while, checking the stop request or not");

// Two documents (document.hpp): a page with a file beside it, and notes whose extension is a
// parameter (set it to "html" and both name one file). The page's text is the run's pipeline
// name and its first stage, from the host's provenance.
class DocumentWriter final : public Stage {
 public:
  Output<Document> page{this, "page", "a page and one file"};
  Output<Document> notes{this, "notes", "a second document"};
  Param<std::string> notes_extension{
      this, {.name = "notes_extension", .doc = "extension of the notes", .default_value = "txt"}};

  void run(StageContext& context) override {
    const auto provenance = context.run_provenance();
    auto document = std::make_shared<Document>("html");
    document->text = provenance.known ? provenance.pipeline_name + " " + provenance.stages.at(0).id
                                      : std::string("no provenance");
    document->add_file("figure.svg", "<svg/>");
    page.put(document);
    auto second = std::make_shared<Document>(notes_extension());
    second->text = "notes";
    notes.put(second);
  }
};
LARMOR_STAGE(DocumentWriter, "test.documents", "writes two Document products");

// Runs a pipeline through CommandHost::run_pipeline and prints its exit code.
class RunThroughHost final : public Command {
 public:
  [[nodiscard]] std::vector<CommandOption> options() const override {
    return {{.name = "pipeline", .doc = "pipeline file", .required = true},
            {.name = "--out", .doc = "run folder", .required = true},
            {.name = "--set", .doc = "STAGE.PARAM=VALUE", .kind = OptionKind::list}};
  }
  int run(const CommandArguments& arguments, CommandHost& host) override {
    const int code = host.run_pipeline(arguments.value("pipeline"), arguments.list("--set"),
                                       arguments.value("--out"));
    host.out() << "run_pipeline returned " << code << '\n';
    return code;
  }
};
LARMOR_COMMAND(RunThroughHost, "test-run-through-host", "runs a pipeline through the host");

// The host keeps its own `run`: this one must be ignored with a warning.
class ClaimsRun final : public Command {
 public:
  [[nodiscard]] std::vector<CommandOption> options() const override { return {}; }
  int run(const CommandArguments&, CommandHost&) override { return 99; }
};
LARMOR_COMMAND(ClaimsRun, "run", "must not replace larmor run");

}  // namespace

LARMOR_PLUGIN("0.0.1")
