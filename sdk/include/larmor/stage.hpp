#pragma once
// The Stage interface. A stage declares its ports and parameters as members (see port.hpp
// and parameter.hpp); the host sets parameters, binds inputs, calls run() once, and takes
// the outputs. run() reads only its inputs and parameters and puts every output.

#include <string>
#include <vector>

#include "larmor/context.hpp"
#include "larmor/parameter.hpp"
#include "larmor/port.hpp"

namespace larmor {

class Stage {
 public:
  Stage() = default;
  virtual ~Stage() = default;
  Stage(const Stage&) = delete;
  Stage& operator=(const Stage&) = delete;

  virtual void run(StageContext& context) = 0;

  [[nodiscard]] const std::vector<InputBase*>& inputs() const { return inputs_; }
  [[nodiscard]] const std::vector<OutputBase*>& outputs() const { return outputs_; }
  [[nodiscard]] const std::vector<ParamBase*>& params() const { return params_; }
  [[nodiscard]] InputBase* find_input(std::string_view name) const;
  [[nodiscard]] OutputBase* find_output(std::string_view name) const;
  [[nodiscard]] ParamBase* find_param(std::string_view name) const;

 private:
  friend class InputBase;
  friend class OutputBase;
  friend class ParamBase;
  std::vector<InputBase*> inputs_;
  std::vector<OutputBase*> outputs_;
  std::vector<ParamBase*> params_;
};

}  // namespace larmor
