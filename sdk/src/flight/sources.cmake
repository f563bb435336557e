# Sources of libLarmorFlight: the products of a flight (flight metadata, trajectory, spin counts,
# per-spin field, simulator truth) with their schemas, and the quantities table.
set(LARMOR_SDK_FLIGHT_SOURCES
    src/flight/flight.cpp
    src/flight/quantities.cpp
    src/flight/coning.cpp
    src/flight/spin.cpp
    src/flight/stars.cpp
    src/flight/star_attitude.cpp
    src/flight/light_time.cpp
    src/flight/currents.cpp
    src/flight/star_camera.cpp
    src/flight/satellite.cpp)
