#include "larmor/geo/versions.hpp"

#include <GeographicLib/Config.h>
#include <erfa.h>
#include <erfaextra.h>
#include <fmt/format.h>

#include <Eigen/Core>
#include <boost/version.hpp>

namespace larmor::geo {

const char* library_version() {
  return LARMOR_GEO_VERSION_STRING;
}

std::map<std::string, std::string> library_versions() {
  return {
      {"LarmorGeo", library_version()},
      {"Eigen",
       fmt::format("{}.{}.{}", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
      {"GeographicLib", GEOGRAPHICLIB_VERSION_STRING},
      {"ERFA", eraVersion()},
      {"Boost", BOOST_LIB_VERSION},
      {"fmt", fmt::format("{}", FMT_VERSION)},
  };
}

std::map<std::string, std::string> time_conventions() {
  return {{"leap_seconds", fmt::format("ERFA {} table (eraDat)", eraVersion())},
          {"UT1_minus_UTC", "0 s (assumed)"},
          {"polar_motion", "ignored"},
          {"inertial_frame", "J2000 mean equator and equinox (GCRS-aligned), aberration ignored"}};
}

}  // namespace larmor::geo
