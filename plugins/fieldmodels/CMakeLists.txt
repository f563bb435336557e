# Field-model stages, in two groups with their own source lists:
#   models.cmake        - spherical-harmonic models and their readers (IAGA, single epoch, COF,
#                         GeographicLib, casacore IGRF-12)
#   perturbations.cmake - dipole, sheet currents, composition, model comparison
set(FIELDMODELS_MODEL_SOURCES)
set(FIELDMODELS_MODEL_LIBRARIES)
set(FIELDMODELS_PERTURBATION_SOURCES)
set(FIELDMODELS_PERTURBATION_LIBRARIES)
include(models.cmake OPTIONAL)
include(perturbations.cmake OPTIONAL)
larmor_add_plugin(fieldmodels
  SOURCES plugin.cpp ${FIELDMODELS_MODEL_SOURCES} ${FIELDMODELS_PERTURBATION_SOURCES}
  LIBRARIES ${FIELDMODELS_MODEL_LIBRARIES} ${FIELDMODELS_PERTURBATION_LIBRARIES})
target_include_directories(fieldmodels PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(fieldmodels PRIVATE ${GeographicLib_LIBRARIES})
install(TARGETS fieldmodels LIBRARY DESTINATION ${LARMOR_INSTALL_PLUGIN_DIR})
