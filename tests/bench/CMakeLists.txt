# Benchmarks (Google Benchmark); not part of ctest
add_executable(bench_inversion bench_inversion.cpp)
target_link_libraries(bench_inversion PRIVATE
  larmor_physics benchmark::benchmark benchmark::benchmark_main)

# Spherical-harmonic field models: the fieldmodels stages against GeographicLib; the
# composite model and the Earth rotation, old path against new path
add_executable(bench_fieldmodels bench_fieldmodels.cpp)
target_include_directories(bench_fieldmodels PRIVATE
  ${PROJECT_SOURCE_DIR}/tests/plugins/fieldmodels ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(bench_fieldmodels PRIVATE
  larmor_test_support larmor_geo PkgConfig::ERFA ${GeographicLib_LIBRARIES}
  benchmark::benchmark benchmark::benchmark_main)
add_dependencies(bench_fieldmodels fieldmodels)

# The simulation plugin's exact-count generator: simulated spins per second
add_executable(bench_simulation bench_simulation.cpp)
target_compile_definitions(bench_simulation PRIVATE LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_simulation PRIVATE
  larmor_test_support benchmark::benchmark benchmark::benchmark_main)
add_dependencies(bench_simulation simulation fieldmodels)

# magnetometer.spin_phase without a timing model: the stage against the stage plus the field
# rates the old code evaluated for every spin, in the same process
add_executable(bench_spin_phase bench_spin_phase.cpp)
target_compile_definitions(bench_spin_phase PRIVATE LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_spin_phase PRIVATE
  larmor_test_support benchmark::benchmark benchmark::benchmark_main)
add_dependencies(bench_spin_phase simulation fieldmodels magnetometer)

# The star simulation: slit transits of the 1978 sky (old search against new, same process)
# and simulation.flight with its star sensor on 1 and 2 threads
add_executable(bench_star_simulation bench_star_simulation.cpp)
target_compile_definitions(bench_star_simulation PRIVATE LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_star_simulation PRIVATE
  larmor_test_support benchmark::benchmark benchmark::benchmark_main)
add_dependencies(bench_star_simulation simulation fieldmodels starsensor)

# starsensor.detect_pulses over 450 s of a 50 kHz stream of the 1978 sky (22.5 M samples),
# beside a vectorised streaming sum of the same buffer; truth_stars.csv read (1.8 M rows)
add_executable(bench_detect_pulses bench_detect_pulses.cpp)
target_include_directories(bench_detect_pulses PRIVATE ${PROJECT_SOURCE_DIR}/tests/plugins/starsensor)
target_link_libraries(bench_detect_pulses PRIVATE
  larmor_test_support Larmor::physics benchmark::benchmark benchmark::benchmark_main)
add_dependencies(bench_detect_pulses starsensor telemetry)

# starsensor.identify lost in space over 20 windows of 10 s of star pulses (target: median
# under 1 s on one core)
add_executable(bench_identify bench_identify.cpp)
target_include_directories(bench_identify PRIVATE ${PROJECT_SOURCE_DIR}/tests/plugins/starsensor)
target_link_libraries(bench_identify PRIVATE
  larmor_test_support Larmor::physics benchmark::benchmark benchmark::benchmark_main)
add_dependencies(bench_identify starsensor)

# The report's figures through PLplot: one 1978-sized figure as SVG and as PDF
add_executable(bench_report bench_report.cpp ${PROJECT_SOURCE_DIR}/plugins/report/figures.cpp)
target_include_directories(bench_report PRIVATE ${PROJECT_SOURCE_DIR}/plugins/report)
target_link_libraries(bench_report PRIVATE
  PkgConfig::PLPLOT fmt::fmt benchmark::benchmark benchmark::benchmark_main)

# The star-camera frame simulator: one 1024x768 frame of BSC to V 6.5 with noise, false stars
# and smear (target: well under 50 ms)
add_executable(bench_camera_simulator bench_camera_simulator.cpp)
target_include_directories(bench_camera_simulator PRIVATE ${PROJECT_SOURCE_DIR}/plugins/starsensor)
target_link_libraries(bench_camera_simulator PRIVATE
  larmor_star_camera benchmark::benchmark benchmark::benchmark_main)

# Star extraction on the 8 real tetra3 frames, one core (target: median under 20 ms per frame)
add_executable(bench_camera_extraction bench_camera_extraction.cpp)
target_compile_definitions(bench_camera_extraction PRIVATE
  LARMOR_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(bench_camera_extraction PRIVATE
  larmor_star_camera benchmark::benchmark benchmark::benchmark_main)

# The star camera's identification on the stars extracted from the 8 real tetra3 frames: lost
# in space and tracking per frame, and the pattern database loaded from its cache
add_executable(bench_camera_solve bench_camera_solve.cpp)
target_compile_definitions(bench_camera_solve PRIVATE
  LARMOR_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(bench_camera_solve PRIVATE
  larmor_star_camera benchmark::benchmark benchmark::benchmark_main)
