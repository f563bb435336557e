#pragma once
// Versions of the SDK and the ABI tag.
//
// The ABI tag names everything that must match between the host and a plugin: the hash of
// every public SDK header (abi_tag.hpp, generated at build time, so a changed boundary type
// cannot keep the old tag) and the compiler's C++ ABI and standard-library ABI, as seen by
// whoever compiles this header. The host refuses a plugin whose tag differs from its own.

#include "larmor/abi_tag.hpp"

#define LARMOR_DETAIL_TEXT2(x) #x
#define LARMOR_DETAIL_TEXT(x) LARMOR_DETAIL_TEXT2(x)

#if defined(__GXX_ABI_VERSION)
#define LARMOR_DETAIL_CXX_ABI "gxx-abi-" LARMOR_DETAIL_TEXT(__GXX_ABI_VERSION)
#else
#define LARMOR_DETAIL_CXX_ABI "unknown-cxx-abi"
#endif
#if defined(_GLIBCXX_USE_CXX11_ABI)
#define LARMOR_DETAIL_STDLIB_ABI "libstdcxx-cxx11-" LARMOR_DETAIL_TEXT(_GLIBCXX_USE_CXX11_ABI)
#else
#define LARMOR_DETAIL_STDLIB_ABI "other-stdlib"
#endif

// e.g. "sdk-3f2a9c0d1e4b5a67/gxx-abi-1017/libstdcxx-cxx11-1"
#define LARMOR_SDK_ABI_TAG \
  "sdk-" LARMOR_SDK_HEADERS_HASH "/" LARMOR_DETAIL_CXX_ABI "/" LARMOR_DETAIL_STDLIB_ABI

namespace larmor {

inline constexpr const char* sdk_abi_tag = LARMOR_SDK_ABI_TAG;

// The core library's release version ("2.0.0"), as built. The domain libraries report theirs
// through geo::library_version(), flight::library_version() and physics::library_version().
const char* sdk_version();

}  // namespace larmor
