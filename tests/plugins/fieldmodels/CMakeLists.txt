# Field-model plugin tests, one executable per group (see plugins/fieldmodels/CMakeLists.txt).
include(models.cmake OPTIONAL)
include(perturbations.cmake OPTIONAL)
