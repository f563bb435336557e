#pragma once
// Typed input and output ports, declared as members of a stage:
//
//   larmor::Input<larmor::TimedSpinCounts> spins{this, "spins", "per-spin RLCD counts"};
//   larmor::OptionalInput<larmor::Table> truth{this, "truth", "truth, when known", {truth_Bg}};
//   larmor::Output<larmor::Table> fit{this, "fit", "the fit, one row", fit_schema};
//
// Inputs are read-only views of products the host owns; outputs are handed to the host,
// which owns them, immutable, from then on.
//
// Table ports carry schemas (schema.hpp). An output declares what it writes: by default its
// kind's schema, or one given here. An input declares the columns it reads: by default the
// required columns of its kind's schema, or a list given here. Validation checks that every
// connection fits; after run() the host checks that each table follows its output's schema.

#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "larmor/product.hpp"
#include "larmor/schema.hpp"
#include "larmor/table.hpp"

namespace larmor {

class Stage;

struct PortSpec {
  std::string name;
  std::string doc;
  std::vector<std::string> kind_chain;  // the product kind, then its bases
  bool optional = false;                // inputs only: may stay unconnected
  bool list = false;                    // inputs only: takes a list of products
  // Table ports only (null otherwise). Output: the schema of what it writes. Input: its
  // `columns` are the ones it reads.
  std::shared_ptr<const Schema> schema;
};

namespace detail {
// A table port's schema: the given one, else the kind's; null for other products.
template <class T>
std::shared_ptr<const Schema> port_schema(const Schema* given) {
  if constexpr (std::is_base_of_v<Table, T>)
    return std::make_shared<Schema>(given ? *given : T::kind_schema());
  else
    return nullptr;
}
// What an input of kind T reads by default: the required columns of the kind's schema.
template <class T>
std::shared_ptr<const Schema> input_reads(std::vector<ColumnSpec> reads, bool given) {
  if constexpr (std::is_base_of_v<Table, T>) {
    Schema schema{.name = "reads", .doc = {}, .columns = {}, .flags = {}, .pass_through = true};
    if (given) {
      schema.columns = std::move(reads);
    } else {
      for (const auto& c : T::kind_schema().columns)
        if (c.required) schema.columns.push_back(c);
    }
    return std::make_shared<Schema>(std::move(schema));
  } else {
    return nullptr;
  }
}
}  // namespace detail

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

namespace detail {
template <class T>
PortSpec input_spec(std::string name,
                    std::string doc,
                    bool optional,
                    bool list,
                    std::vector<ColumnSpec> reads,
                    bool reads_given) {
  return {std::move(name), std::move(doc), product_kind_chain<T>(),
          optional,        list,           input_reads<T>(std::move(reads), reads_given)};
}
}  // namespace detail

// An input that must be connected.
template <class T>
class Input final : public InputBase {
 public:
  Input(Stage* owner, std::string name, std::string doc)
      : InputBase(owner,
                  detail::input_spec<T>(std::move(name), std::move(doc), false, false, {}, false)) {
  }
  // A table input that reads exactly these columns (required or optional).
  Input(Stage* owner, std::string name, std::string doc, std::vector<ColumnSpec> reads)
      : InputBase(owner,
                  detail::input_spec<T>(
                      std::move(name), std::move(doc), false, false, std::move(reads), true)) {}

  [[nodiscard]] const T& get() const { return typed<T>(0); }
  [[nodiscard]] const T* operator->() const { return &get(); }
  // Shared ownership of the product, for an output product that refers to it (e.g. a
  // composite field model holding its main field) and so must keep it alive.
  [[nodiscard]] std::shared_ptr<const T> shared() const { return typed_shared<T>(0); }
};

// An input that may stay unconnected: get() is null then.
template <class T>
class OptionalInput final : public InputBase {
 public:
  OptionalInput(Stage* owner, std::string name, std::string doc)
      : InputBase(owner,
                  detail::input_spec<T>(std::move(name), std::move(doc), true, false, {}, false)) {}
  OptionalInput(Stage* owner, std::string name, std::string doc, std::vector<ColumnSpec> reads)
      : InputBase(owner,
                  detail::input_spec<T>(
                      std::move(name), std::move(doc), true, false, std::move(reads), true)) {}

  [[nodiscard]] const T* get() const { return connected() ? &typed<T>(0) : nullptr; }
  [[nodiscard]] explicit operator bool() const { return connected(); }
};

// An input that takes a list of products of one kind, written in a pipeline file as
// `in: { models: [igrf.model, wmm.model] }`.
template <class T>
class InputList final : public InputBase {
 public:
  // An empty list is allowed when `optional`.
  InputList(Stage* owner, std::string name, std::string doc, bool optional = false)
      : InputBase(
            owner,
            detail::input_spec<T>(std::move(name), std::move(doc), optional, true, {}, false)) {}
  InputList(
      Stage* owner, std::string name, std::string doc, bool optional, std::vector<ColumnSpec> reads)
      : InputBase(owner,
                  detail::input_spec<T>(
                      std::move(name), std::move(doc), optional, true, std::move(reads), true)) {}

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
  // Writes its kind's schema.
  Output(Stage* owner, std::string name, std::string doc)
      : OutputBase(owner,
                   {std::move(name), std::move(doc), product_kind_chain<T>(), false, false,
                    detail::port_schema<T>(nullptr)}) {}
  // A table output that writes this schema.
  Output(Stage* owner, std::string name, std::string doc, const Schema& schema)
      : OutputBase(owner,
                   {std::move(name), std::move(doc), product_kind_chain<T>(), false, false,
                    detail::port_schema<T>(&schema)}) {}
  void put(std::shared_ptr<T> product) { product_ = std::move(product); }
  // A new, empty table that follows this output's schema, for the stage to fill.
  [[nodiscard]] std::shared_ptr<T> make() const requires std::is_base_of_v<Table, T> {
    return std::make_shared<T>(*spec_.schema);
  }
};

}  // namespace larmor
