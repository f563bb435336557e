# Sources of libLarmorGeo: geodesy (GeographicLib), time scales and Earth rotation (ERFA),
# equatorial directions, geomagnetic field models as products.
set(LARMOR_SDK_GEO_SOURCES
    src/geo/time.cpp
    src/geo/geodesy.cpp
    src/geo/celestial.cpp
    src/geo/sun.cpp
    src/geo/earth_rotation.cpp
    src/geo/fieldmodel.cpp
    src/geo/versions.cpp)
