# Finds every third-party dependency from Debian 12 packages. A missing one stops the
# configure step with the Debian package that provides it.
include_guard(GLOBAL)

function(larmor_require found_var package what)
  if(NOT ${found_var})
    message(FATAL_ERROR
      "Larmor needs ${what}. Install it with:\n    apt-get install ${package}\n"
      "(or run scripts/setup.sh, which installs every dependency).")
  endif()
endfunction()

find_package(Eigen3 3.4 QUIET NO_MODULE)
larmor_require(Eigen3_FOUND libeigen3-dev "Eigen 3.4 (linear algebra, rotations)")

list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib QUIET)
larmor_require(GeographicLib_FOUND libgeographiclib-dev "GeographicLib (geodesy, magnetic models)")

find_package(PkgConfig QUIET)
larmor_require(PKG_CONFIG_FOUND pkg-config "pkg-config")
pkg_check_modules(ERFA QUIET IMPORTED_TARGET erfa)
larmor_require(ERFA_FOUND liberfa-dev "ERFA (time scales, Earth rotation)")

# casacore's table library reads Debian's IGRF-12 table (casacore-data-igrf).
pkg_check_modules(CASA QUIET IMPORTED_TARGET casacore)
larmor_require(CASA_FOUND casacore-dev "casacore tables (Debian's IGRF-12 field-model table)")

find_package(Boost 1.74 QUIET)
larmor_require(Boost_FOUND libboost-dev "Boost.Math (quadrature, root finding)")

find_package(fmt QUIET)
larmor_require(fmt_FOUND libfmt-dev "fmt (formatting)")

find_package(yaml-cpp QUIET)
larmor_require(yaml-cpp_FOUND libyaml-cpp-dev "yaml-cpp (pipeline and flight files)")

find_package(nlohmann_json 3 QUIET)
larmor_require(nlohmann_json_FOUND nlohmann-json3-dev "nlohmann-json (provenance.json)")

find_package(CLI11 QUIET)
larmor_require(CLI11_FOUND libcli11-dev "CLI11 (command line)")

find_package(OpenSSL QUIET COMPONENTS Crypto)
larmor_require(OPENSSL_FOUND libssl-dev "OpenSSL libcrypto (SHA-256 file hashes in provenance)")

find_package(Ceres QUIET)
larmor_require(Ceres_FOUND libceres-dev "Ceres Solver (nonlinear least squares)")

find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs)
larmor_require(OpenCV_FOUND libopencv-dev "OpenCV (star-camera image processing)")

# FITS frames for the star camera (OpenCV reads TIFF, PNG and JPEG, not FITS).
pkg_check_modules(CFITSIO QUIET IMPORTED_TARGET cfitsio)
larmor_require(CFITSIO_FOUND libcfitsio-dev "CFITSIO (star-camera frames in FITS)")

# The report's figures (plugins/report); its PDFs need the pdfcairo driver at run time
# (plplot-driver-cairo), checked when a figure is drawn.
pkg_check_modules(PLPLOT QUIET IMPORTED_TARGET plplot-c++ plplot)
larmor_require(PLPLOT_FOUND libplplot-dev "PLplot (the report's figures, C++ binding)")

if(LARMOR_BUILD_TESTS)
  find_package(GTest QUIET)
  larmor_require(GTest_FOUND libgtest-dev "GoogleTest")
  find_package(benchmark QUIET)
  larmor_require(benchmark_FOUND libbenchmark-dev "Google Benchmark")
endif()
