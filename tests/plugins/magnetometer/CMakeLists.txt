# Magnetometer reduction tests, one fragment per group while they are written concurrently.
include(coning.cmake OPTIONAL)
include(spin.cmake OPTIONAL)
include(center.cmake OPTIONAL)
include(analysis.cmake OPTIONAL)
