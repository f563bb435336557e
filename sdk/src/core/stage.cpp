#include "larmor/stage.hpp"

#include <stdexcept>
#include <string>

namespace larmor {

InputBase::InputBase(Stage* owner, PortSpec spec) : spec_(std::move(spec)) {
  owner->inputs_.push_back(this);
}
void InputBase::bind(std::shared_ptr<const Product> product, std::string source) {
  if (!spec_.list) {
    products_.clear();
    sources_.clear();
  }
  products_.push_back(std::move(product));
  sources_.push_back(std::move(source));
}

const Product& InputBase::product_at(std::size_t index) const {
  if (index >= products_.size() || !products_[index]) {
    if (products_.empty()) throw std::logic_error("input '" + spec_.name + "' is not connected");
    throw std::logic_error("input '" + spec_.name + "' has " + std::to_string(products_.size()) +
                           " products; asked for number " + std::to_string(index + 1));
  }
  return *products_[index];
}

void InputBase::throw_wrong_kind(std::size_t index, std::string_view kind) const {
  throw std::logic_error("input '" + spec_.name + "' holds a " +
                         std::string(products_[index]->product_kind()) + ", not a " +
                         std::string(kind));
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
