# The star camera's algorithms as a static library, linked into the starsensor and simulation
# plugins and into the tests and benchmarks: camera model, frame reading, extraction (OpenCV),
# pattern identification and attitude (Ceres), and the frame simulator.
add_library(larmor_star_camera STATIC
  camera_model.cpp
  frame_simulator.cpp
  pattern_database.cpp
  pattern_solver.cpp
  camera_attitude_fit.cpp
  image_io.cpp
  extraction.cpp)
set_target_properties(larmor_star_camera PROPERTIES
  POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(larmor_star_camera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(larmor_star_camera PUBLIC Larmor::flight Larmor::geo Eigen3::Eigen
  opencv_core opencv_imgproc opencv_imgcodecs PkgConfig::CFITSIO Ceres::ceres
  OpenSSL::Crypto)
