#pragma once
// The build tree's plugins plus the host's test stages (test_stages/), loaded once.
#include "plugin_loader.hpp"

namespace larmor::test {

inline const host::StageRegistry& registry_with_test_stages() {
  static const host::StageRegistry registry = [] {
    host::StageRegistry r;
    r.load_path({LARMOR_TEST_PLUGIN_DIR, LARMOR_TEST_STAGE_DIR});
    return r;
  }();
  return registry;
}

}  // namespace larmor::test
