#pragma once
// Typed input and output ports, declared as members of a stage:
//
//   larmor::Input<larmor::SpinCounts> spins{this, "spins", "per-spin RLCD counts"};
//   larmor::Output<larmor::PerSpinField> per_spin{this, "per_spin", "field per spin"};
//
// Inputs are read-only views of products the host owns; outputs are handed to the host,
// which owns them, immutable, from then on.

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "larmor/product.hpp"

namespace larmor {

class Stage;

struct PortSpec {
  std::string name;
  std::string doc;
  std::vector<std::string> kind_chain;  // the product kind, then its bases
  bool optional = false;                // inputs only: may stay unconnected
};

class InputBase {
 public:
  InputBase(Stage* owner, PortSpec spec);
  virtual ~InputBase() = default;
  InputBase(const InputBase&) = delete;
  InputBase& operator=(const InputBase&) = delete;
  [[nodiscard]] const PortSpec& spec() const { return spec_; }
  [[nodiscard]] bool connected() const { return product_ != nullptr; }
  // Called by the host; the kind was checked during validation.
  void bind(std::shared_ptr<const Product> product) { product_ = std::move(product); }

 protected:
  PortSpec spec_;
  std::shared_ptr<const Product> product_;
};

template <class T>
class Input final : public InputBase {
 public:
  Input(Stage* owner, std::string name, std::string doc, bool optional = false)
      : InputBase(owner, {std::move(name), std::move(doc), product_kind_chain<T>(), optional}) {}

  // The product; throws std::logic_error if an optional input is not connected.
  [[nodiscard]] const T& get() const {
    if (!product_) throw std::logic_error("input '" + spec_.name + "' is not connected");
    const auto* typed = dynamic_cast<const T*>(product_.get());
    if (typed == nullptr)
      throw std::logic_error("input '" + spec_.name + "' holds a " +
                             std::string(product_->product_kind()) + ", not a " +
                             std::string(T::kind));
    return *typed;
  }
  [[nodiscard]] const T* operator->() const { return &get(); }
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
