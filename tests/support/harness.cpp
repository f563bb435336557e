#include "harness.hpp"

#include <fmt/format.h>

#include <stdexcept>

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
  auto stage = loaded->info.create();
  for (const auto& [name, value] : params) {
    auto* param = stage->find_param(name);
    if (param == nullptr) throw std::invalid_argument("no parameter " + name);
    if (auto error = param->assign(value); !error.empty())
      throw std::invalid_argument(fmt::format("parameter {}: {}", name, error));
  }
  for (const auto& [name, list] : inputs) {
    auto* input = stage->find_input(name);
    if (input == nullptr) throw std::invalid_argument("no input " + name);
    for (std::size_t i = 0; i < list.size(); ++i)
      input->bind(list[i], fmt::format("{}[{}]", name, i));
  }
  stage->run(context);
  Products outputs;
  for (auto* output : stage->outputs()) outputs[output->spec().name] = output->take();
  return outputs;
}

}  // namespace larmor::harness
