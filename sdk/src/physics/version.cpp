#include "larmor/physics/version.hpp"

namespace larmor::physics {

const char* library_version() {
  return LARMOR_PHYSICS_VERSION_STRING;
}

}  // namespace larmor::physics
