# Field-model stages: spherical-harmonic models and their readers (IAGA, single epoch, COF,
# GeographicLib, Debian's IGRF-12 through casacore), the dipole, perturbations (sheet
# currents, uniform), their composition, and the comparison of models along a flight.

# casacore's headers do not compile as C++20, so its one translation unit is a C++17 object
# library whose header carries only std types.
add_library(fieldmodels_casacore_igrf OBJECT casacore_igrf_table.cpp)
set_target_properties(fieldmodels_casacore_igrf PROPERTIES
  CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF
  POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(fieldmodels_casacore_igrf PUBLIC casa_tables casa_casa)

larmor_add_plugin(fieldmodels
  SOURCES
    plugin.cpp
    spherical_harmonic_model.cpp
    coefficient_text.cpp
    iaga_table.cpp
    single_epoch_table.cpp
    cof.cpp
    geographiclib_model.cpp
    casacore_igrf.cpp
    model_file.cpp
    dipole.cpp
    sheet_current.cpp
    uniform_perturbation.cpp
    composite.cpp
    compare.cpp
    satellite_residual.cpp
    field_command.cpp
  LIBRARIES Larmor::physics Larmor::flight fieldmodels_casacore_igrf)
target_include_directories(fieldmodels PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(fieldmodels PRIVATE ${GeographicLib_LIBRARIES})
install(TARGETS fieldmodels LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
