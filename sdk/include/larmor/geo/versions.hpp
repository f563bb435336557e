#pragma once
// Versions of the libraries the SDK was built with and the time conventions it applies,
// for provenance records.

#include <map>
#include <string>

namespace larmor::geo {

// This library's release version ("1.0.0").
const char* library_version();
// The SDK's own libraries and the third-party libraries they were built with.
std::map<std::string, std::string> library_versions();
// How time scales are realised (leap seconds, UT1-UTC, polar motion).
std::map<std::string, std::string> time_conventions();

}  // namespace larmor::geo
