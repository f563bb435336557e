#pragma once
// Self-description of plugins and pipelines: `larmor plugins`, `describe`, `graph`,
// `validate --resolved`. Nothing here runs a stage.

#include <ostream>

#include "pipeline.hpp"
#include "plugin_loader.hpp"

namespace larmor::host {

void print_stage_list(const StageRegistry& registry, std::ostream& out);
void print_stage(const LoadedStage& stage, std::ostream& out);
void print_resolved(const ResolvedPipeline& pipeline, std::ostream& out);
void print_graph(const ResolvedPipeline& pipeline, std::ostream& out);

}  // namespace larmor::host
