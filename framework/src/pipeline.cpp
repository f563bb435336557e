#include "pipeline.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <functional>
#include <set>
#include <system_error>

#include "larmor/text_file.hpp"

namespace larmor::host {

namespace fs = std::filesystem;

namespace {

Location where_of(const fs::path& file, const YAML::Node& node) {
  const auto mark = node.Mark();
  if (mark.line < 0) return {file.string(), 0, 0};
  return {file.string(), mark.line + 1, mark.column + 1};
}

void complain(Diagnostics& problems, Location where, std::string message) {
  problems.push_back({std::move(where), std::move(message)});
}

const std::vector<std::string> top_level_keys{"larmor", "name", "description", "stages", "outputs"};
const std::vector<std::string> stage_keys{"use", "with", "in", "doc"};

// Calls visit(key, key_location, value) for each entry of a YAML map in file order; a
// duplicated or non-text key is reported instead of visited.
template <class Visit>
void for_each_entry(const fs::path& file,
                    const YAML::Node& map,
                    const std::string& what,
                    Diagnostics& problems,
                    Visit visit) {
  std::set<std::string> seen;
  for (const auto& item : map) {
    const auto where = where_of(file, item.first);
    if (!item.first.IsScalar()) {
      complain(problems, where, fmt::format("each {} must be a plain name", what));
      continue;
    }
    const auto& key = item.first.Scalar();
    if (!seen.insert(key).second) {
      complain(problems, where, fmt::format("duplicate {} '{}'", what, key));
      continue;
    }
    visit(key, where, item.second);
  }
}

// Reads a `name: scalar` map (with:, in:) in file order; under in:, a value may also be a
// list of `stage.output` (recorded in `listed`), each becoming an entry of its own.
void read_scalar_map(const fs::path& file,
                     const YAML::Node& map,
                     const std::string& stage_id,
                     const std::string& what,
                     std::vector<std::pair<std::string, Sourced>>& out,
                     std::map<std::string, Location>& name_where,
                     Diagnostics& problems,
                     std::set<std::string>* listed = nullptr) {
  if (!map.IsMap()) {
    complain(problems, where_of(file, map),
             fmt::format("stage '{}': '{}' must be a map of name: value", stage_id, what));
    return;
  }
  for_each_entry(file, map, fmt::format("key in stage '{}' {}:", stage_id, what), problems,
                 [&](const std::string& key, const Location& key_where, const YAML::Node& value) {
                   if (what == "in" && value.IsSequence()) {
                     for (const auto& item : value) {
                       if (!item.IsScalar()) {
                         complain(problems, where_of(file, item),
                                  fmt::format("stage '{}': each item of input '{}' must be one "
                                              "'stage.output'",
                                              stage_id, key));
                         continue;
                       }
                       out.emplace_back(key, Sourced{item.Scalar(), where_of(file, item)});
                     }
                     listed->insert(key);
                     name_where[key] = key_where;
                     return;
                   }
                   if (!value.IsScalar()) {
                     complain(problems, where_of(file, value),
                              fmt::format("stage '{}': {} '{}' must be a single value", stage_id,
                                          what == "with" ? "parameter" : "input", key));
                     return;
                   }
                   out.emplace_back(key, Sourced{value.Scalar(), where_of(file, value)});
                   name_where[key] = key_where;
                 });
}

StageSpec parse_stage(const fs::path& file,
                      const std::string& id,
                      const Location& where,
                      const YAML::Node& body,
                      Diagnostics& problems) {
  StageSpec stage;
  stage.id = id;
  stage.where = where;
  if (id.find('.') != std::string::npos || id.empty())
    complain(problems, where,
             fmt::format("stage id '{}' must be a non-empty name without '.'", id));
  if (!body.IsMap()) {
    complain(problems, where_of(file, body),
             fmt::format("stage '{}' must be a map with 'use:' (and 'with:', 'in:')", id));
    return stage;
  }
  for_each_entry(
      file, body, fmt::format("key in stage '{}':", id), problems,
      [&](const std::string& key, const Location& key_where, const YAML::Node& value) {
        if (key == "use") {
          if (value.IsScalar())
            stage.use = Sourced{value.Scalar(), where_of(file, value)};
          else
            complain(problems, where_of(file, value),
                     fmt::format("stage '{}': 'use' must be a stage type name", id));
        } else if (key == "with") {
          read_scalar_map(file, value, id, "with", stage.params, stage.param_name_where, problems);
        } else if (key == "in") {
          read_scalar_map(file, value, id, "in", stage.inputs, stage.input_name_where, problems,
                          &stage.listed_inputs);
        } else if (key != "doc") {
          complain(problems, key_where,
                   fmt::format("stage '{}': unknown key '{}' (expected use, with, in, doc){}", id,
                               key, closest_hint(key, stage_keys)));
        }
      });
  if (!stage.use)
    complain(problems, where, fmt::format("stage '{}' has no 'use:' naming its stage type", id));
  return stage;
}

}  // namespace

StageSpec* PipelineSpec::find(const std::string& id) {
  for (auto& stage : stages)
    if (stage.id == id) return &stage;
  return nullptr;
}

PipelineSpec parse_pipeline(const fs::path& file, Diagnostics& problems) {
  PipelineSpec spec;
  spec.file = file;
  const Location file_start{file.string(), 1, 1};
  YAML::Node root;
  std::error_code not_a_file;
  if (!fs::is_regular_file(file, not_a_file)) {
    complain(problems, {file.string(), 0, 0},
             not_a_file ? fmt::format("cannot open pipeline file ({})", not_a_file.message())
                        : std::string("cannot open pipeline file"));
    return spec;
  }
  try {
    // Checked as UTF-8 text first: binary garbage or UTF-16 gets its line and what was found,
    // not a parser's or the JSON writer's message about bytes.
    root = YAML::Load(read_text_file(file, "a pipeline: UTF-8 text holding a YAML map"));
  } catch (const TextFileError& e) {
    complain(problems,
             {file.string(), static_cast<int>(e.line),
              e.line > 0 ? std::max(1, static_cast<int>(e.column)) : 0},
             e.detail);
    return spec;
  } catch (const YAML::ParserException& e) {
    complain(problems, {file.string(), e.mark.line + 1, e.mark.column + 1},
             "YAML syntax: " + e.msg);
    return spec;
  }
  if (!root.IsMap()) {
    complain(problems, file_start, "a pipeline file must be a map with 'larmor:' and 'stages:'");
    return spec;
  }
  for_each_entry(
      file, root, "top-level key", problems,
      [&](const std::string& key, const Location& where, const YAML::Node&) {
        if (std::find(top_level_keys.begin(), top_level_keys.end(), key) == top_level_keys.end())
          complain(
              problems, where,
              fmt::format("unknown top-level key '{}'{}", key, closest_hint(key, top_level_keys)));
      });

  if (const auto version = root["larmor"]; !version) {
    complain(problems, file_start,
             fmt::format("missing format version: start the file with 'larmor: {}'",
                         pipeline_format_version));
  } else if (!version.IsScalar() || version.Scalar() != std::to_string(pipeline_format_version)) {
    complain(problems, where_of(file, version),
             fmt::format("format version '{}' is not supported (this larmor reads version {})",
                         version.IsScalar() ? version.Scalar() : "?", pipeline_format_version));
  }
  if (const auto name = root["name"]; name && name.IsScalar()) spec.name = name.Scalar();
  if (spec.name.empty()) spec.name = file.stem().string();

  const auto stages = root["stages"];
  if (!stages) {
    complain(problems, file_start, "missing 'stages:' (a map of stage id to stage)");
  } else if (!stages.IsMap()) {
    complain(problems, where_of(file, stages), "'stages' must be a map of stage id to stage");
  } else {
    for_each_entry(file, stages, "stage id", problems,
                   [&](const std::string& id, const Location& where, const YAML::Node& body) {
                     spec.stages.push_back(parse_stage(file, id, where, body, problems));
                   });
  }

  if (const auto outputs = root["outputs"]) {
    if (!outputs.IsSequence()) {
      complain(problems, where_of(file, outputs), "'outputs' must be a list of stage.output names");
    } else {
      spec.outputs.emplace();
      for (const auto& item : outputs) {
        if (item.IsScalar())
          spec.outputs->push_back({item.Scalar(), where_of(file, item)});
        else
          complain(problems, where_of(file, item), "each output must be a 'stage.output' name");
      }
    }
  }
  return spec;
}

void apply_overrides(PipelineSpec& spec,
                     const std::vector<std::string>& overrides,
                     Diagnostics& problems) {
  const Location set_where{"--set", 0, 0};
  for (const auto& text : overrides) {
    const auto equals = text.find('=');
    const auto dot = text.find('.');
    if (equals == std::string::npos || dot == std::string::npos || dot > equals) {
      complain(problems, set_where,
               fmt::format("'{}': expected STAGE.PARAM=VALUE or STAGE.use=TYPE", text));
      continue;
    }
    const auto stage_id = text.substr(0, dot);
    const auto name = text.substr(dot + 1, equals - dot - 1);
    const auto value = text.substr(equals + 1);
    StageSpec* stage = spec.find(stage_id);
    if (stage == nullptr) {
      std::vector<std::string> ids;
      for (const auto& s : spec.stages) ids.push_back(s.id);
      complain(problems, set_where,
               fmt::format("'{}': the pipeline has no stage '{}'{}", text, stage_id,
                           closest_hint(stage_id, ids)));
      continue;
    }
    const Location where{"--set " + text, 0, 0};
    if (name == "use") {
      stage->use = Sourced{value, where};
      continue;
    }
    auto existing = std::find_if(stage->params.begin(), stage->params.end(),
                                 [&](const auto& p) { return p.first == name; });
    if (existing != stage->params.end()) {
      existing->second = Sourced{value, where};
    } else {
      stage->params.emplace_back(name, Sourced{value, where});
      stage->param_name_where[name] = where;
    }
  }
}

namespace {

bool kind_accepts(const std::vector<std::string>& input_chain,
                  const std::vector<std::string>& output_chain) {
  return std::find(output_chain.begin(), output_chain.end(), input_chain.front()) !=
         output_chain.end();
}

std::vector<std::string> names_of_inputs(const Stage& stage) {
  std::vector<std::string> names;
  for (const auto* port : stage.inputs()) names.push_back(port->spec().name);
  return names;
}
std::vector<std::string> names_of_outputs(const Stage& stage) {
  std::vector<std::string> names;
  for (const auto* port : stage.outputs()) names.push_back(port->spec().name);
  return names;
}
std::vector<std::string> names_of_params(const Stage& stage) {
  std::vector<std::string> names;
  for (const auto* param : stage.params()) names.push_back(param->spec().name);
  return names;
}

std::string resolve_path_value(const std::string& value,
                               const Location& where,
                               const fs::path& pipeline_folder) {
  fs::path path(value);
  if (path.is_absolute()) return path.lexically_normal().string();
  // Paths given on the command line are relative to where the user stands.
  const fs::path base = where.file.starts_with("--set") ? fs::current_path() : pipeline_folder;
  return fs::absolute(base / path).lexically_normal().string();
}

// Orders the stages so each runs after those it reads; reports each cycle once.
std::vector<std::size_t> dependency_order(const std::vector<ResolvedStage>& stages,
                                          const std::map<std::string, std::size_t>& index_of,
                                          const std::vector<StageSpec>& specs,
                                          Diagnostics& problems) {
  const std::size_t n = stages.size();
  std::vector<int> state(n, 0);  // 0 new, 1 on the stack, 2 done
  std::vector<std::size_t> order, stack;
  bool cycle_found = false;
  std::function<void(std::size_t)> visit = [&](std::size_t i) {
    state[i] = 1;
    stack.push_back(i);
    for (const auto& connection : stages[i].connections) {
      auto it = index_of.find(connection.from_stage);
      if (it == index_of.end()) continue;
      const std::size_t j = it->second;
      if (state[j] == 1 && !cycle_found) {
        cycle_found = true;
        std::vector<std::string> ring;
        auto start = std::find(stack.begin(), stack.end(), j);
        for (auto k = start; k != stack.end(); ++k) ring.push_back(stages[*k].id);
        ring.push_back(stages[j].id);
        complain(problems, specs[j].where,
                 fmt::format("the stages form a cycle: {}", fmt::join(ring, " -> ")));
      } else if (state[j] == 0) {
        visit(j);
      }
    }
    stack.pop_back();
    state[i] = 2;
    order.push_back(i);
  };
  for (std::size_t i = 0; i < n; ++i)
    if (state[i] == 0) visit(i);
  return order;
}

}  // namespace

ConfiguredStage configure_stage(const LoadedStage& loaded,
                                const std::string& subject,
                                const std::vector<ParamSetting>& settings,
                                const Location& stage_where,
                                const fs::path& relative_to,
                                Diagnostics& problems) {
  ConfiguredStage stage;
  stage.instance = loaded.info.create();
  auto& instance = *stage.instance;
  const std::string type = loaded.info.type;
  for (const auto& [name, value, name_where] : settings) {
    ParamBase* param = instance.find_param(name);
    if (param == nullptr) {
      complain(problems, name_where,
               fmt::format("{}: unknown parameter '{}' for {}{}", subject, name, type,
                           closest_hint(name, names_of_params(instance))));
      continue;
    }
    std::string text = value.value;
    if (param->spec().type == ParamType::path && !text.empty())
      text = resolve_path_value(text, value.where, relative_to);
    if (auto error = param->assign(text); !error.empty()) {
      // Type errors say what was expected; show what was given.
      if (error.starts_with("expected")) error += fmt::format(", got '{}'", value.value);
      complain(
          problems, value.where,
          fmt::format("{}: parameter '{}' ({}{}): {}", subject, name, to_string(param->spec().type),
                      param->spec().unit.empty() ? "" : ", " + param->spec().unit, error));
      continue;
    }
    stage.params.push_back({name, param->text(), value.where.text()});
  }
  for (const auto* param : instance.params()) {
    const auto& p = param->spec();
    const bool given = std::any_of(stage.params.begin(), stage.params.end(),
                                   [&](const auto& r) { return r.name == p.name; });
    if (given) continue;
    if (p.required()) {
      complain(problems, stage_where,
               fmt::format("{}: missing required parameter '{}' ({}{}: {})", subject, p.name,
                           to_string(p.type), p.unit.empty() ? "" : ", " + p.unit, p.doc));
    } else if (param->has_value()) {
      stage.params.push_back({p.name, param->text(), "default"});
    }
  }
  return stage;
}

std::optional<ResolvedPipeline> load_pipeline(const fs::path& file,
                                              const std::vector<std::string>& overrides,
                                              const StageRegistry& registry,
                                              Diagnostics& problems) {
  const std::size_t problems_before = problems.size();
  auto spec = parse_pipeline(file, problems);
  if (problems.size() == problems_before) apply_overrides(spec, overrides, problems);
  if (problems.size() != problems_before) return std::nullopt;
  return resolve_pipeline(std::move(spec), registry, problems);
}

std::optional<ResolvedPipeline> resolve_pipeline(PipelineSpec spec,
                                                 const StageRegistry& registry,
                                                 Diagnostics& problems) {
  const std::size_t problems_before = problems.size();
  std::vector<ResolvedStage> stages;
  std::map<std::string, std::size_t> index_of;

  // Stage types and parameters.
  for (const auto& stage_spec : spec.stages) {
    ResolvedStage stage;
    stage.id = stage_spec.id;
    index_of[stage.id] = stages.size();
    if (stage_spec.use) {
      stage.type = stage_spec.use->value;
      stage.type_source = stage_spec.use->where.text();
      stage.loaded = registry.find(stage.type);
      if (stage.loaded == nullptr) {
        const std::string message =
            fmt::format("stage '{}': unknown stage type '{}'{}", stage.id, stage.type,
                        closest_hint(stage.type, registry.type_names()));
        complain(problems, stage_spec.use->where, message);
      }
    }
    if (stage.loaded) {
      std::vector<ParamSetting> settings;
      for (const auto& [name, value] : stage_spec.params)
        settings.push_back({name, value, stage_spec.param_name_where.at(name)});
      auto configured = configure_stage(*stage.loaded, fmt::format("stage '{}'", stage.id),
                                        settings, stage_spec.where, spec.folder(), problems);
      stage.instance = std::move(configured.instance);
      stage.params = std::move(configured.params);
    }
    stages.push_back(std::move(stage));
  }

  // Connections.
  std::vector<std::string> stage_ids;
  for (const auto& s : spec.stages) stage_ids.push_back(s.id);
  for (std::size_t i = 0; i < stages.size(); ++i) {
    auto& stage = stages[i];
    const auto& stage_spec = spec.stages[i];
    if (!stage.instance) continue;
    std::set<std::string> not_lists;  // single inputs written as lists, reported once each
    for (const auto& [port_name, reference] : stage_spec.inputs) {
      const auto name_where = stage_spec.input_name_where.at(port_name);
      InputBase* port = stage.instance->find_input(port_name);
      if (port == nullptr) {
        complain(
            problems, name_where,
            fmt::format("stage '{}': unknown input '{}' for {}{}", stage.id, port_name, stage.type,
                        closest_hint(port_name, names_of_inputs(*stage.instance))));
        continue;
      }
      if (stage_spec.listed_inputs.count(port_name) > 0 && !port->spec().list) {
        if (not_lists.insert(port_name).second)
          complain(problems, name_where,
                   fmt::format("stage '{}': input '{}' takes one {}, not a list: write a single "
                               "'stage.output'",
                               stage.id, port_name, port->spec().kind_chain.front()));
        continue;
      }
      const auto dot = reference.value.find('.');
      if (dot == std::string::npos) {
        complain(problems, reference.where,
                 fmt::format("stage '{}': input '{}' must name 'stage.output', got '{}'", stage.id,
                             port_name, reference.value));
        continue;
      }
      const auto from_stage = reference.value.substr(0, dot);
      const auto from_output = reference.value.substr(dot + 1);
      auto from = index_of.find(from_stage);
      if (from == index_of.end()) {
        complain(problems, reference.where,
                 fmt::format("stage '{}': input '{}' reads '{}', but there is no stage '{}'{}",
                             stage.id, port_name, reference.value, from_stage,
                             closest_hint(from_stage, stage_ids)));
        continue;
      }
      const auto& source = stages[from->second];
      if (!source.instance) continue;  // its own problem is reported already
      const OutputBase* output = source.instance->find_output(from_output);
      if (output == nullptr) {
        complain(
            problems, reference.where,
            fmt::format("stage '{}': input '{}' reads '{}', but stage '{}' ({}) has no "
                        "output '{}'{}",
                        stage.id, port_name, reference.value, from_stage, source.type, from_output,
                        closest_hint(from_output, names_of_outputs(*source.instance))));
        continue;
      }
      if (!kind_accepts(port->spec().kind_chain, output->spec().kind_chain)) {
        complain(problems, reference.where,
                 fmt::format("stage '{}': input '{}' takes a {}, but '{}' is a {}", stage.id,
                             port_name, port->spec().kind_chain.front(), reference.value,
                             output->spec().kind_chain.front()));
        continue;
      }
      if (port->spec().schema && output->spec().schema) {
        const auto mismatches =
            schema_mismatches(port->spec().schema->columns, *output->spec().schema);
        for (const auto& mismatch : mismatches)
          complain(problems, reference.where,
                   fmt::format("stage '{}': input '{}' {} (it reads '{}')", stage.id, port_name,
                               mismatch, reference.value));
        if (!mismatches.empty()) continue;
      }
      stage.connections.push_back({port_name, from_stage, from_output});
    }
    for (const auto* port : stage.instance->inputs()) {
      const bool connected =
          std::any_of(stage.connections.begin(), stage.connections.end(),
                      [&](const auto& c) { return c.input == port->spec().name; });
      const bool mentioned =
          std::any_of(stage_spec.inputs.begin(), stage_spec.inputs.end(),
                      [&](const auto& c) { return c.first == port->spec().name; });
      if (!connected && !mentioned && !port->spec().optional)
        complain(problems, stage_spec.where,
                 fmt::format("stage '{}': input '{}' ({}) is not connected: add 'in: {{ {}: "
                             "STAGE.OUTPUT }}'",
                             stage.id, port->spec().name, port->spec().kind_chain.front(),
                             port->spec().name));
    }
  }

  // Dependency order.
  const auto order = dependency_order(stages, index_of, spec.stages, problems);

  // Outputs to write.
  std::vector<std::pair<std::string, std::string>> outputs;
  if (spec.outputs) {
    std::vector<std::string> all;
    for (const auto& s : stages)
      if (s.instance)
        for (const auto& o : names_of_outputs(*s.instance)) all.push_back(s.id + "." + o);
    for (const auto& item : *spec.outputs) {
      const auto dot = item.value.find('.');
      const bool known = std::find(all.begin(), all.end(), item.value) != all.end();
      if (dot == std::string::npos || !known) {
        const auto stage_id = item.value.substr(0, dot);
        const bool stage_broken = index_of.count(stage_id) && !stages[index_of[stage_id]].instance;
        if (!stage_broken)
          complain(
              problems, item.where,
              fmt::format("outputs: no product '{}'{}", item.value, closest_hint(item.value, all)));
        continue;
      }
      outputs.emplace_back(item.value.substr(0, dot), item.value.substr(dot + 1));
    }
  } else {
    for (const auto& s : stages)
      if (s.instance)
        for (const auto& o : names_of_outputs(*s.instance)) outputs.emplace_back(s.id, o);
  }

  if (problems.size() != problems_before) return std::nullopt;
  ResolvedPipeline resolved;
  resolved.spec = std::move(spec);
  for (auto i : order) resolved.stages.push_back(std::move(stages[i]));
  resolved.outputs = std::move(outputs);
  return resolved;
}

}  // namespace larmor::host
