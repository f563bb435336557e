set(LARMOR_SDK_CORE_SOURCES src/core/version.cpp)
