include(GoogleTest)
add_subdirectory(sdk)
add_subdirectory(geo)
add_subdirectory(bench)
