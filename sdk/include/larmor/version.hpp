#pragma once
// Versions of the SDK. The ABI version changes whenever a type that crosses the
// host/plugin boundary changes layout or meaning; the host refuses plugins built
// against another one.

#define LARMOR_SDK_ABI_VERSION 1

namespace larmor {

inline constexpr int sdk_abi_version = LARMOR_SDK_ABI_VERSION;

// The SDK library's release version ("0.1.0"), as built.
const char* sdk_version();

}  // namespace larmor
