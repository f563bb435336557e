#pragma once
// A Ceres iteration callback that ends a solve once the host asks the stage to stop (its time
// limit, StageContext::stop_requested): the fit's outer loop is Ceres's own. After Solve, call
// context.throw_if_stopped() before reading the summary, so an aborted solve is reported as
// the stop it was, not as a failed fit. Header-only; a plugin that uses Ceres includes it.

#include <ceres/iteration_callback.h>

#include "larmor/context.hpp"

namespace larmor::plugin {

class StopCallback final : public ceres::IterationCallback {
 public:
  explicit StopCallback(const StageContext& context) : context_(context) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return context_.stop_requested() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  const StageContext& context_;
};

}  // namespace larmor::plugin
