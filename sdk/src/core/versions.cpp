#include "larmor/versions.hpp"

#include <erfa.h>
#include <erfaextra.h>

#include <Eigen/Core>
#include <GeographicLib/Config.h>
#include <boost/version.hpp>
#include <fmt/format.h>

namespace larmor {

std::map<std::string, std::string> library_versions() {
  return {
      {"Eigen", fmt::format("{}.{}.{}", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION,
                            EIGEN_MINOR_VERSION)},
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

}  // namespace larmor
