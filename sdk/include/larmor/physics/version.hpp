#pragma once

namespace larmor::physics {

// libLarmorPhysics's release version ("1.0.0").
const char* library_version();

}  // namespace larmor::physics
