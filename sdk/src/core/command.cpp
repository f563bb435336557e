#include "larmor/command.hpp"

namespace larmor {

namespace {
template <class Map>
const auto& declared(const Map& map, std::string_view name, std::string_view what) {
  const auto found = map.find(name);
  if (found == map.end())
    throw std::logic_error("the command has no " + std::string(what) + " '" + std::string(name) +
                           "'");
  return found->second;
}
}  // namespace

const std::string& CommandArguments::value(std::string_view name) const {
  return declared(values_, name, "value option");
}
const std::vector<std::string>& CommandArguments::list(std::string_view name) const {
  return declared(lists_, name, "list option");
}
bool CommandArguments::flag(std::string_view name) const {
  return declared(flags_, name, "flag");
}
bool CommandArguments::given(std::string_view name) const {
  return declared(given_, name, "option");
}

void CommandArguments::set_value(std::string name, std::string value, bool given) {
  given_[name] = given;
  values_[std::move(name)] = std::move(value);
}
void CommandArguments::set_list(std::string name, std::vector<std::string> values) {
  given_[name] = !values.empty();
  lists_[std::move(name)] = std::move(values);
}
void CommandArguments::set_flag(std::string name, bool on) {
  given_[name] = on;
  flags_[std::move(name)] = on;
}

}  // namespace larmor
