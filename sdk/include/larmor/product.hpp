#pragma once
// Products: the immutable data that stages exchange. The host owns every product; a stage
// receives its inputs as `const T&` and hands its outputs over as shared pointers.
//
// Each product class names its kind and its base kind, so the host can check that an
// output may feed an input before anything runs (a `Trajectory` may feed a `Table` input,
// not the other way round).

#include <cstdint>
#include <iosfwd>
#include <map>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace larmor {

class Product {
 public:
  using Base = void;
  static constexpr std::string_view kind = "Product";

  virtual ~Product();
  // Most-derived kind, for messages and provenance.
  [[nodiscard]] virtual std::string_view product_kind() const = 0;
  // Serialises the product for a run folder.
  virtual void write(std::ostream& out) const = 0;
  [[nodiscard]] virtual std::string_view file_extension() const = 0;

  // Free-form key/value metadata (written as `# key: value` header lines).
  std::map<std::string, std::string> metadata;
};

// The chain of kinds of a product class, most derived first (e.g. Trajectory, Table, Product).
template <class T>
std::vector<std::string> product_kind_chain() {
  std::vector<std::string> chain{std::string(T::kind)};
  if constexpr (!std::is_void_v<typename T::Base>) {
    auto rest = product_kind_chain<typename T::Base>();
    chain.insert(chain.end(), rest.begin(), rest.end());
  }
  return chain;
}

}  // namespace larmor
