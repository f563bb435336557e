# Sources of the SDK's core part (stages, ports, parameters, products, CSV).
set(LARMOR_SDK_CORE_SOURCES
  src/core/csv.cpp
  src/core/flight.cpp
  src/core/parameter.cpp
  src/core/stage.cpp
  src/core/table.cpp
  src/core/version.cpp
  src/core/versions.cpp)
