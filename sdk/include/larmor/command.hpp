#pragma once
// Subcommands of `larmor` that plugins provide, such as `larmor field` (fieldmodels) and
// `larmor simulate` (simulation). The host knows no physics: a command declares its arguments
// as data, the host parses them with the rest of the command line (so they show in
// `larmor --help` and `larmor NAME --help`), then calls run() with the services of a
// CommandHost. Register it with LARMOR_COMMAND (plugin.hpp) in the command's file:
//
//   class Greet final : public larmor::Command {
//    public:
//     [[nodiscard]] std::vector<larmor::CommandOption> options() const override {
//       return {{.name = "--name", .doc = "who to greet", .default_value = "world"}};
//     }
//     int run(const larmor::CommandArguments& arguments, larmor::CommandHost& host) override {
//       host.out() << "hello " << arguments.value("--name") << '\n';
//       return 0;
//     }
//   };
//   LARMOR_COMMAND(Greet, "greet", "prints a greeting");

#include <filesystem>
#include <iosfwd>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "larmor/context.hpp"
#include "larmor/stage.hpp"

namespace larmor {

enum class OptionKind {
  value,  // --name VALUE, or a positional argument when the name has no leading '-'
  list,   // --name VALUE, repeatable
  flag,   // --name
};

struct CommandOption {
  std::string name;  // "--model", "-r,--rates" (CLI11 spelling), or "input" (positional)
  std::string doc;
  OptionKind kind = OptionKind::value;
  std::optional<std::string> default_value;  // shown in the help; the value when not given
  bool required = false;
};

// The parsed arguments of one command, by the name of their option ("--model", "input"; for
// "-r,--rates" the last name, "--rates"). Asking for a name the command did not declare, or
// with the wrong accessor, is a logic_error.
class CommandArguments {
 public:
  // A value option or positional: what was given, else its default, else "".
  [[nodiscard]] const std::string& value(std::string_view name) const;
  [[nodiscard]] const std::vector<std::string>& list(std::string_view name) const;
  [[nodiscard]] bool flag(std::string_view name) const;
  // Whether the option was on the command line (a default does not count).
  [[nodiscard]] bool given(std::string_view name) const;

  // Filled by the host.
  void set_value(std::string name, std::string value, bool given);
  void set_list(std::string name, std::vector<std::string> values);
  void set_flag(std::string name, bool on);

 private:
  std::map<std::string, std::string, std::less<>> values_;
  std::map<std::string, std::vector<std::string>, std::less<>> lists_;
  std::map<std::string, bool, std::less<>> flags_;
  std::map<std::string, bool, std::less<>> given_;
};

// A bad use of a command (unknown stage type or parameter, unreadable input): the host prints
// "error: MESSAGE" and exits with 2.
class CommandError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What the host does for a command: the same stage configuration and pipeline runs as
// `larmor run`, and the process's streams.
class CommandHost {
 public:
  virtual ~CommandHost() = default;

  // A new stage of `type` with `settings` ("PARAM=VALUE", as `--set` gives them) assigned the
  // way a pipeline's parameters are: a relative path is relative to the current folder, a bad
  // value says what was expected and what was given, a required parameter must be set. Its
  // inputs are not bound. Throws CommandError with every problem (with the closest names).
  virtual std::unique_ptr<Stage> configured_stage(const std::string& type,
                                                  const std::vector<std::string>& settings) = 0;
  // Runs a stage's run() with a context whose messages go to err(): info as written,
  // warnings and errors after "warning: " / "error: ", debug with `-v` only.
  virtual void run_stage(Stage& stage) = 0;
  // Validates and runs a pipeline file with `overrides` (STAGE.PARAM=VALUE, STAGE.use=TYPE;
  // relative paths relative to the current folder) into `run_folder`, exactly as `larmor run`
  // does; every problem and failure goes to err(). Returns the exit code `larmor run` would:
  // 0 done, 1 a stage failed (nothing written), 2 the pipeline has problems (nothing run).
  virtual int run_pipeline(const std::filesystem::path& file,
                           const std::vector<std::string>& overrides,
                           const std::filesystem::path& run_folder) = 0;
  // The project's pipeline folder: share/larmor/pipelines of an installation, else the source
  // tree's pipelines/. Empty when neither exists.
  [[nodiscard]] virtual std::filesystem::path pipeline_folder() const = 0;

  virtual std::istream& in() = 0;
  virtual std::ostream& out() = 0;
  virtual std::ostream& err() = 0;
};

class Command {
 public:
  Command() = default;
  virtual ~Command() = default;
  Command(const Command&) = delete;
  Command& operator=(const Command&) = delete;

  [[nodiscard]] virtual std::vector<CommandOption> options() const = 0;
  // Returns the process's exit code; a CommandError is printed by the host (exit code 2).
  virtual int run(const CommandArguments& arguments, CommandHost& host) = 0;
};

}  // namespace larmor
