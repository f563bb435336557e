#include "describe.hpp"

#include <fmt/format.h>
#include <fmt/ostream.h>

#include <algorithm>

namespace larmor::host {

namespace {
std::string column_line(const ColumnSpec& c, bool show_required, std::size_t name_width) {
  const std::string kind = std::string(to_string(c.type)) + (c.unit.empty() ? "" : ", " + c.unit);
  return fmt::format("        {:<{}} {:<14} {}{}\n", c.name, name_width, kind, c.doc,
                     show_required && !c.required ? " (optional)" : "");
}

// The columns a table output writes, or a table input reads.
void print_schema(const PortSpec& port, bool is_output, std::ostream& out) {
  if (!port.schema) return;
  const auto& schema = *port.schema;
  if (is_output) {
    fmt::print(out, "      schema {}{}\n", schema.name,
               schema.pass_through ? " (other columns pass through)" : "");
  } else if (schema.columns.empty()) {
    fmt::print(out, "      reads no column by name\n");
    return;
  } else {
    fmt::print(out, "      reads:\n");
  }
  // The names line up in one column, however long the longest is.
  std::size_t name_width = 20;
  for (const auto& c : schema.columns) name_width = std::max(name_width, c.name.size());
  for (const auto& c : schema.columns) out << column_line(c, true, name_width);
  std::size_t flag_width = 14;
  for (const auto& f : schema.flags) flag_width = std::max(flag_width, f.name.size());
  for (const auto& f : schema.flags)
    fmt::print(out, "        flag 0x{:<{}x} {:<{}} {}\n", f.mask, name_width - 5, f.name,
               flag_width, f.doc);
}

std::string param_line(const ParamSpec& p) {
  std::string kind = to_string(p.type);
  if (!p.unit.empty()) kind += ", " + p.unit;
  std::string value = p.default_text
                          ? "default " + (p.default_text->empty() ? "''" : *p.default_text)
                          : (p.required() ? "required" : "optional");
  std::string limits;
  if (p.min || p.max)
    limits = fmt::format(" [{} .. {}]", p.min ? fmt::format("{}", *p.min) : "",
                         p.max ? fmt::format("{}", *p.max) : "");
  if (!p.choices.empty()) limits = fmt::format(" one of {}", fmt::join(p.choices, "|"));
  return fmt::format("    {:<24} {:<16} {}{}\n      {}\n", p.name, kind, value, limits, p.doc);
}
}  // namespace

void print_stage(const LoadedStage& stage, std::ostream& out) {
  const auto instance = stage.info.create();
  fmt::print(out, "{}\n  {}\n  plugin: {} {} ({})\n", stage.info.type, stage.info.doc,
             stage.plugin_name, stage.plugin_version, stage.plugin_file.string());
  fmt::print(out, "  inputs:\n");
  if (instance->inputs().empty()) fmt::print(out, "    (none)\n");
  for (const auto* port : instance->inputs()) {
    fmt::print(out, "    {:<24} {:<16} {}{}\n", port->spec().name,
               port->spec().list ? "[" + port->spec().kind_chain.front() + ", ...]"
                                 : port->spec().kind_chain.front(),
               port->spec().doc, port->spec().optional ? " (optional)" : "");
    print_schema(port->spec(), false, out);
  }
  fmt::print(out, "  outputs:\n");
  for (const auto* port : instance->outputs()) {
    fmt::print(out, "    {:<24} {:<16} {}\n", port->spec().name, port->spec().kind_chain.front(),
               port->spec().doc);
    print_schema(port->spec(), true, out);
  }
  fmt::print(out, "  parameters:\n");
  if (instance->params().empty()) fmt::print(out, "    (none)\n");
  for (const auto* param : instance->params()) out << param_line(param->spec());
}

void print_stage_list(const StageRegistry& registry, std::ostream& out) {
  for (const auto& [name, stage] : registry.stages()) {
    print_stage(stage, out);
    out << '\n';
  }
}

void print_resolved(const ResolvedPipeline& pipeline, std::ostream& out) {
  fmt::print(out, "# resolved configuration of {}\nlarmor: {}\nname: {}\nstages:\n",
             pipeline.spec.file.string(), pipeline_format_version, pipeline.spec.name);
  for (const auto& stage : pipeline.stages) {
    fmt::print(out, "  {}:\n    use: {:<40} # {}\n", stage.id, stage.type, stage.type_source);
    if (!stage.params.empty()) fmt::print(out, "    with:\n");
    for (const auto& p : stage.params)
      fmt::print(out, "      {}: {:<36} # {}\n", p.name, p.value.empty() ? "''" : p.value,
                 p.source);
    if (!stage.connections.empty()) fmt::print(out, "    in:\n");
    for (const auto& c : stage.connections)
      fmt::print(out, "      {}: {}.{}\n", c.input, c.from_stage, c.from_output);
  }
  fmt::print(out, "outputs:\n");
  for (const auto& [stage, output] : pipeline.outputs)
    fmt::print(out, "  - {}.{}\n", stage, output);
}

void print_graph(const ResolvedPipeline& pipeline, std::ostream& out) {
  fmt::print(out, "digraph \"{}\" {{\n  rankdir=LR;\n  node [shape=box, fontname=\"Helvetica\"];\n",
             pipeline.spec.name);
  for (const auto& stage : pipeline.stages)
    fmt::print(out, "  \"{}\" [label=\"{}\\n{}\"];\n", stage.id, stage.id, stage.type);
  for (const auto& stage : pipeline.stages)
    for (const auto& c : stage.connections)
      fmt::print(out, "  \"{}\" -> \"{}\" [label=\"{} -> {}\"];\n", c.from_stage, stage.id,
                 c.from_output, c.input);
  fmt::print(out, "}}\n");
}

}  // namespace larmor::host
