# Sources of the SDK's physics part (attitude, magnetometer model, RLCD, inversion).
set(LARMOR_SDK_PHYSICS_SOURCES
    # larmor/flight/truth.hpp (the truth quantities of a simulated flight) fits with
    # physics/polynomial.hpp, so it is built here rather than in libLarmorFlight.
    src/flight/truth.cpp
    src/flight/star_attitude_model.cpp
    src/physics/attitude.cpp
    src/physics/elliptic.cpp
    src/physics/magnetometer.cpp
    src/physics/rlcd.cpp
    src/physics/inversion.cpp
    src/physics/polynomial.cpp
    src/physics/cone.cpp
    src/physics/sheet_current.cpp
    src/physics/star_sensor.cpp
    src/physics/version.cpp)
