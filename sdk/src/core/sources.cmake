# Sources of the SDK's core, libLarmorCore: the plugin ABI (stages, ports, parameters, products,
# tables with schemas, registration of stages and commands, logging) and CSV reading and
# atomic file writing.
set(LARMOR_SDK_CORE_SOURCES
  src/core/atomic_file.cpp
  src/core/command.cpp
  src/core/csv.cpp
  src/core/document.cpp
  src/core/parameter.cpp
  src/core/schema.cpp
  src/core/stage.cpp
  src/core/stats.cpp
  src/core/table.cpp
  src/core/text_file.cpp
  src/core/version.cpp)
