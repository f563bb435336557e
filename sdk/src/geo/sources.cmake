# Sources of the SDK's geodesy and time part.
set(LARMOR_SDK_GEO_SOURCES src/geo/time.cpp)
