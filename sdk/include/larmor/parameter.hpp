#pragma once
// Stage parameters, declared as members so the host can list, document and validate them
// without running the stage:
//
//   larmor::Param<double> B0{this, {.name = "B0_nT", .unit = "nT", .doc = "bias magnitude",
//                                    .default_value = 9957.0, .min = 0.0}};
//
// Parameter names carry their unit as file columns do. The host sets every value before
// run(); a stage reads it with `B0()`.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

namespace larmor {

class Stage;

// A file or folder parameter. Relative paths in a pipeline file are resolved against the
// pipeline file's folder before the stage sees them.
struct Path {
  std::filesystem::path value;
};

enum class ParamType { real, integer, boolean, text, path };
const char* to_string(ParamType type);

// What the host knows of a parameter without running anything.
struct ParamSpec {
  std::string name;
  ParamType type = ParamType::real;
  std::string unit;  // "" for dimensionless
  std::string doc;
  std::optional<std::string> default_text;  // the default, as it would be written in YAML
  bool optional = false;                    // may stay unset (no default, not required)
  std::optional<double> min, max;           // inclusive bounds for numbers
  std::vector<std::string> choices;         // allowed values for text parameters
  [[nodiscard]] bool required() const { return !default_text && !optional; }
};

class ParamBase {
 public:
  explicit ParamBase(Stage* owner, ParamSpec spec);
  virtual ~ParamBase() = default;
  ParamBase(const ParamBase&) = delete;
  ParamBase& operator=(const ParamBase&) = delete;

  [[nodiscard]] const ParamSpec& spec() const { return spec_; }
  // Parses and checks a YAML scalar; returns an error message ("" when accepted). The value
  // is kept only when accepted.
  virtual std::string assign(const std::string& text) = 0;
  [[nodiscard]] virtual bool has_value() const = 0;
  // The current value as it would be written in YAML.
  [[nodiscard]] virtual std::string text() const = 0;

 protected:
  [[nodiscard]] std::string check_range(double value) const;
  [[nodiscard]] std::string check_choice(const std::string& value) const;
  ParamSpec spec_;
};

// Declared with designated initializers; omitted fields are value-initialised (empty, unset,
// false). The SDK target turns off GCC 12's -Wmissing-field-initializers for its users,
// which fires on exactly this idiom (and default member initialisers here crash GCC 12).
template <class T>
struct ParamDecl {
  std::string name;
  std::string unit;
  std::string doc;
  std::optional<T> default_value;
  bool optional;
  std::optional<double> min, max;
  std::vector<std::string> choices;
};

namespace detail {
template <class T>
constexpr ParamType param_type_of();
template <>
constexpr ParamType param_type_of<double>() {
  return ParamType::real;
}
template <>
constexpr ParamType param_type_of<std::int64_t>() {
  return ParamType::integer;
}
template <>
constexpr ParamType param_type_of<bool>() {
  return ParamType::boolean;
}
template <>
constexpr ParamType param_type_of<std::string>() {
  return ParamType::text;
}
template <>
constexpr ParamType param_type_of<Path>() {
  return ParamType::path;
}

// Parsing and printing of the supported parameter types; defined in the SDK library.
std::optional<double> parse_real(const std::string& text);
std::optional<std::int64_t> parse_integer(const std::string& text);
std::optional<bool> parse_boolean(const std::string& text);
std::string format_value(double value);
std::string format_value(std::int64_t value);
std::string format_value(bool value);
std::string format_value(const std::string& value);
std::string format_value(const Path& value);
}  // namespace detail

// A set of parameters declared once and shared by several stages. Derive, declare the
// parameters with `owner()` in place of `this`, and make the group a member of each stage:
//
//   struct BiasParams : larmor::ParamGroup {
//     using ParamGroup::ParamGroup;
//     larmor::Param<double> B0{owner(), {.name = "B0_nT", .unit = "nT", .optional = true}};
//   };
//   class MyStage final : public larmor::Stage { BiasParams bias{this}; ... };
//
// The parameters belong to the stage like any other: the pipeline file sets them under
// `with:`, and `larmor describe` lists them.
class ParamGroup {
 public:
  explicit ParamGroup(Stage* owner) : owner_(owner) {}
  ParamGroup(const ParamGroup&) = delete;
  ParamGroup& operator=(const ParamGroup&) = delete;

 protected:
  ~ParamGroup() = default;
  [[nodiscard]] Stage* owner() const { return owner_; }

 private:
  Stage* owner_;
};

template <class T>
class Param final : public ParamBase {
 public:
  Param(Stage* owner, ParamDecl<T> decl)
      : ParamBase(owner, make_spec(decl)), value_(decl.default_value) {}

  [[nodiscard]] const T& operator()() const { return value_.value(); }
  [[nodiscard]] const std::optional<T>& get() const { return value_; }
  [[nodiscard]] bool has_value() const override { return value_.has_value(); }
  [[nodiscard]] std::string text() const override {
    return value_ ? detail::format_value(*value_) : std::string();
  }

  std::string assign(const std::string& text) override {
    if constexpr (std::is_same_v<T, double>) {
      auto v = detail::parse_real(text);
      if (!v) return "expected a number";
      if (auto e = check_range(*v); !e.empty()) return e;
      value_ = *v;
    } else if constexpr (std::is_same_v<T, std::int64_t>) {
      auto v = detail::parse_integer(text);
      if (!v) return "expected an integer";
      if (auto e = check_range(static_cast<double>(*v)); !e.empty()) return e;
      value_ = *v;
    } else if constexpr (std::is_same_v<T, bool>) {
      auto v = detail::parse_boolean(text);
      if (!v) return "expected true or false";
      value_ = *v;
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (auto e = check_choice(text); !e.empty()) return e;
      value_ = text;
    } else {
      if (text.empty()) return "expected a path";
      value_ = Path{text};
    }
    return {};
  }

 private:
  static ParamSpec make_spec(const ParamDecl<T>& decl) {
    ParamSpec spec;
    spec.name = decl.name;
    spec.type = detail::param_type_of<T>();
    spec.unit = decl.unit;
    spec.doc = decl.doc;
    if (decl.default_value) spec.default_text = detail::format_value(*decl.default_value);
    spec.optional = decl.optional;
    spec.min = decl.min;
    spec.max = decl.max;
    spec.choices = decl.choices;
    return spec;
  }
  std::optional<T> value_;
};

}  // namespace larmor
