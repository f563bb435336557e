# Sources of the SDK's physics part (attitude, magnetometer model, RLCD, inversion).
set(LARMOR_SDK_PHYSICS_SOURCES
    src/physics/attitude.cpp
    src/physics/elliptic.cpp
    src/physics/magnetometer.cpp
    src/physics/rlcd.cpp
    src/physics/inversion.cpp
    src/physics/polynomial.cpp
    src/physics/sheet_current.cpp
    src/physics/version.cpp)
