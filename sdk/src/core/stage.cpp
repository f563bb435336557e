#include "larmor/stage.hpp"

namespace larmor {

InputBase::InputBase(Stage* owner, PortSpec spec) : spec_(std::move(spec)) {
  owner->inputs_.push_back(this);
}
OutputBase::OutputBase(Stage* owner, PortSpec spec) : spec_(std::move(spec)) {
  owner->outputs_.push_back(this);
}
ParamBase::ParamBase(Stage* owner, ParamSpec spec) : spec_(std::move(spec)) {
  owner->params_.push_back(this);
}

namespace {
template <class T>
T* find_named(const std::vector<T*>& items, std::string_view name) {
  for (auto* item : items)
    if (item->spec().name == name) return item;
  return nullptr;
}
}  // namespace

InputBase* Stage::find_input(std::string_view name) const {
  return find_named(inputs_, name);
}
OutputBase* Stage::find_output(std::string_view name) const {
  return find_named(outputs_, name);
}
ParamBase* Stage::find_param(std::string_view name) const {
  return find_named(params_, name);
}

}  // namespace larmor
