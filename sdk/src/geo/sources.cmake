# Sources of the SDK's geodesy and time part (paths relative to sdk/).
set(LARMOR_SDK_GEO_SOURCES
    src/geo/time.cpp
    src/geo/geodesy.cpp
    src/geo/celestial.cpp
    src/geo/earth_rotation.cpp
    src/geo/fieldmodel.cpp)
