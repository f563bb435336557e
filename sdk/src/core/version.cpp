#include "larmor/version.hpp"

namespace larmor {

const char* sdk_version() {
  return LARMOR_CORE_VERSION_STRING;
}

}  // namespace larmor
