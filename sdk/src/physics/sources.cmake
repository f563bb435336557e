# Sources of the SDK's physics part (attitude, magnetometer model, RLCD, inversion).
set(LARMOR_SDK_PHYSICS_SOURCES src/physics/attitude.cpp)
