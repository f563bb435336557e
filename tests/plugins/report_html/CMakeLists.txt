# The reduction report (plugins/report: report.html, its figures and its digits rule).

# The digits rule and the figure module, compiled in; the Document product of the SDK core.
add_executable(test_report_units test_report_units.cpp
               ${PROJECT_SOURCE_DIR}/plugins/report/digits.cpp
               ${PROJECT_SOURCE_DIR}/plugins/report/figures.cpp)
target_include_directories(test_report_units PRIVATE ${PROJECT_SOURCE_DIR}/plugins/report)
target_link_libraries(test_report_units PRIVATE larmor_test_support PkgConfig::PLPLOT
                      GTest::gtest_main)
gtest_discover_tests(test_report_units)

# The stage through the host (left-out lines), and the main job's page in headless Chromium.
find_program(LARMOR_CHROMIUM NAMES chromium chromium-browser)
find_package(OpenCV QUIET COMPONENTS core imgcodecs)
add_executable(test_report_html test_report_html.cpp)
target_link_libraries(test_report_html PRIVATE larmor_test_support ${OpenCV_LIBS} GTest::gtest_main)
target_include_directories(test_report_html PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(test_report_html PRIVATE LARMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           LARMOR_CHROMIUM="${LARMOR_CHROMIUM}")
add_dependencies(test_report_html telemetry magnetometer fieldmodels simulation starsensor report)
gtest_discover_tests(test_report_html DISCOVERY_TIMEOUT 60)
