#pragma once
// Typed input and output ports, declared as members of a stage:
//
//   larmor::Input<larmor::SpinCounts> spins{this, "spins", "per-spin RLCD counts"};
//   larmor::Output<larmor::PerSpinField> per_spin{this, "per_spin", "field per spin"};
//
// Inputs are read-only views of products the host owns; outputs are handed to the host,
// which owns them, immutable, from then on.

#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "larmor/product.hpp"

namespace larmor {

class Stage;

struct PortSpec {
  std::string name;
  std::string doc;
  std::vector<std::string> kind_chain;  // the product kind, then its bases
  bool optional = false;                // inputs only: may stay unconnected
  bool list = false;                    // inputs only: takes a list of products
};

class InputBase {
 public:
  InputBase(Stage* owner, PortSpec spec);
  virtual ~InputBase() = default;
  InputBase(const InputBase&) = delete;
  InputBase& operator=(const InputBase&) = delete;

  [[nodiscard]] const PortSpec& spec() const { return spec_; }
  [[nodiscard]] bool connected() const { return !products_.empty(); }
  // Called by the host; the kind was checked during validation. `source` names where the
  // product came from ("stage.output"). A single input keeps the last product bound; a list
  // input appends, in the pipeline file's order.
  void bind(std::shared_ptr<const Product> product, std::string source = {});

 protected:
  // Product `index` as a T; throws std::logic_error if it is missing or of another kind.
  template <class T>
  [[nodiscard]] const T& typed(std::size_t index) const {
    const auto* product = dynamic_cast<const T*>(&product_at(index));
    if (product == nullptr) throw_wrong_kind(index, T::kind);
    return *product;
  }
  // The same, sharing ownership: for an output that keeps referring to its input.
  template <class T>
  [[nodiscard]] std::shared_ptr<const T> typed_shared(std::size_t index) const {
    (void)typed<T>(index);
    return std::static_pointer_cast<const T>(products_[index]);
  }
  [[nodiscard]] const Product& product_at(std::size_t index) const;
  [[noreturn]] void throw_wrong_kind(std::size_t index, std::string_view kind) const;

  PortSpec spec_;
  std::vector<std::shared_ptr<const Product>> products_;
  std::vector<std::string> sources_;
};

template <class T>
class Input final : public InputBase {
 public:
  Input(Stage* owner, std::string name, std::string doc, bool optional = false)
      : InputBase(owner, {std::move(name), std::move(doc), product_kind_chain<T>(), optional}) {}

  // The product; throws std::logic_error if an optional input is not connected.
  [[nodiscard]] const T& get() const { return typed<T>(0); }
  [[nodiscard]] const T* operator->() const { return &get(); }
  // Shared ownership of the product, for an output product that refers to it (e.g. a
  // composite field model holding its main field) and so must keep it alive.
  [[nodiscard]] std::shared_ptr<const T> shared() const { return typed_shared<T>(0); }
};

// An input that takes a list of products of one kind, written in a pipeline file as
// `in: { models: [igrf.model, wmm.model] }`.
template <class T>
class InputList final : public InputBase {
 public:
  InputList(Stage* owner, std::string name, std::string doc, bool optional = false)
      : InputBase(owner,
                  {std::move(name), std::move(doc), product_kind_chain<T>(), optional, true}) {}

  [[nodiscard]] std::size_t size() const { return products_.size(); }
  [[nodiscard]] const T& operator[](std::size_t index) const { return typed<T>(index); }
  // Where product `index` came from, "stage.output" (as the pipeline file names it).
  [[nodiscard]] const std::string& source(std::size_t index) const { return sources_.at(index); }
  [[nodiscard]] std::shared_ptr<const T> shared(std::size_t index) const {
    return typed_shared<T>(index);
  }
};

class OutputBase {
 public:
  OutputBase(Stage* owner, PortSpec spec);
  virtual ~OutputBase() = default;
  OutputBase(const OutputBase&) = delete;
  OutputBase& operator=(const OutputBase&) = delete;
  [[nodiscard]] const PortSpec& spec() const { return spec_; }
  // Called by the host after run(): takes the product out of the port.
  std::shared_ptr<const Product> take() { return std::move(product_); }

 protected:
  PortSpec spec_;
  std::shared_ptr<const Product> product_;
};

template <class T>
class Output final : public OutputBase {
 public:
  Output(Stage* owner, std::string name, std::string doc)
      : OutputBase(owner, {std::move(name), std::move(doc), product_kind_chain<T>(), false}) {}
  void put(std::shared_ptr<T> product) { product_ = std::move(product); }
};

}  // namespace larmor
