#include "harness.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <sstream>
#include <stdexcept>

#include "commands.hpp"
#include "larmor/csv.hpp"
#include "pipeline.hpp"
#include "runner.hpp"
#include "sanitizer_suppressions.hpp"

namespace larmor::harness {

const host::StageRegistry& build_registry() {
  static const host::StageRegistry registry = [] {
    host::StageRegistry r;
    r.load_path({LARMOR_TEST_PLUGIN_DIR});
    return r;
  }();
  return registry;
}

std::string RecordingContext::text() const {
  std::string all;
  for (const auto& [level, message] : messages) all += message + "\n";
  return all;
}

Products run_stage(const std::string& type,
                   const std::map<std::string, std::string>& params,
                   const Products& inputs,
                   RecordingContext& context) {
  ProductLists lists;
  for (const auto& [name, value] : inputs) lists[name].push_back(value);
  return run_stage_with_lists(type, params, lists, context);
}

Products run_stage_with_lists(const std::string& type,
                              const std::map<std::string, std::string>& params,
                              const ProductLists& inputs,
                              RecordingContext& context) {
  const auto* loaded = build_registry().find(type);
  if (loaded == nullptr) throw std::invalid_argument("no stage type " + type);
  // Parameters are assigned as a pipeline file's are; relative paths are relative to the
  // current folder.
  std::vector<host::ParamSetting> settings;
  const host::Location where{"test", 0, 0};
  for (const auto& [name, value] : params) settings.push_back({name, {value, where}, where});
  host::Diagnostics problems;
  auto stage = host::configure_stage(*loaded, "stage 'test'", settings, where,
                                     std::filesystem::current_path(), problems)
                   .instance;
  if (!problems.empty()) {
    std::string text;
    for (const auto& problem : problems) text += problem.message + "\n";
    throw std::invalid_argument(text);
  }
  for (const auto& [name, list] : inputs) {
    auto* input = stage->find_input(name);
    if (input == nullptr) throw std::invalid_argument("no input " + name);
    for (std::size_t i = 0; i < list.size(); ++i)
      input->bind(list[i], fmt::format("{}[{}]", name, i));
  }
  stage->run(context);
  Products outputs;
  for (auto* output : stage->outputs()) {
    auto product = output->take();
    if (product) host::check_output_schema(type, *output, *product);  // as larmor run does
    outputs[output->spec().name] = std::move(product);
  }
  return outputs;
}

}  // namespace larmor::harness

namespace larmor::harness {

CommandResult run_command(const std::vector<std::string>& arguments, const std::string& input) {
  CLI::App app;
  app.require_subcommand(1);
  std::vector<std::unique_ptr<host::CommandLine>> commands;
  for (const auto& [name, loaded] : build_registry().commands())
    commands.push_back(std::make_unique<host::CommandLine>(app, loaded));
  std::vector<std::string> reversed(arguments.rbegin(), arguments.rend());
  CommandResult result;
  std::istringstream in(input);
  std::ostringstream out, errors;
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    result.code = app.exit(e, out, errors);
    result.errors = errors.str();
    return result;
  }
  for (auto& command : commands)
    if (command->app().parsed()) {
      host::HostServices host(command->app().get_name(), build_registry(), false, in, out, errors);
      result.code = command->run(host);
    }
  result.out = out.str();
  result.errors = errors.str();
  return result;
}

PipelineRun run_pipeline_file(const std::filesystem::path& pipeline,
                              const std::vector<std::string>& overrides,
                              const std::string& name,
                              std::size_t jobs) {
  host::Diagnostics problems;
  auto spec = host::parse_pipeline(pipeline, problems);
  host::apply_overrides(spec, overrides, problems);
  auto resolved = host::resolve_pipeline(std::move(spec), build_registry(), problems);
  if (!problems.empty() || !resolved) {
    std::string text = pipeline.string() + " does not resolve:";
    for (const auto& problem : problems) text += "\n" + problem.text();
    throw std::runtime_error(text);
  }
  host::RunOptions options;
  options.run_folder = std::filesystem::temp_directory_path() /
                       ("larmor-" + name + "-" + std::to_string(::getpid()));
  options.overrides = overrides;
  options.jobs = jobs;
  std::filesystem::remove_all(options.run_folder);
  auto result = host::run_pipeline(*resolved, options);
  return {options.run_folder, std::move(result)};
}

std::vector<std::map<std::string, std::string>> csv_rows(const std::filesystem::path& file) {
  const auto doc = read_csv(file);
  std::vector<std::map<std::string, std::string>> rows;
  for (const auto& row : doc.rows) {
    std::map<std::string, std::string> fields;
    for (std::size_t c = 0; c < doc.header.size() && c < row.fields.size(); ++c)
      fields[doc.header[c]] = row.fields[c];
    rows.push_back(std::move(fields));
  }
  return rows;
}

}  // namespace larmor::harness
