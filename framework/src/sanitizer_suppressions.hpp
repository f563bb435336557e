#pragma once
// LeakSanitizer's suppressions for sanitizer builds (LARMOR_SANITIZE), included once by each
// executable that runs pipelines: the host (main.cpp) and the test harness. PLplot's drivers
// are loaded through libltdl and draw text through fontconfig; both keep process-lifetime
// caches that are never freed, which LeakSanitizer reports at exit. Nothing of ours is
// suppressed: a leak in Larmor's code still fails the run.

// gcc says __SANITIZE_ADDRESS__; clang says __has_feature(address_sanitizer).
#if defined(__SANITIZE_ADDRESS__)
#define LARMOR_ADDRESS_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define LARMOR_ADDRESS_SANITIZER 1
#endif
#endif

#if defined(LARMOR_ADDRESS_SANITIZER)
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libltdl.so\n"
         "leak:libfontconfig.so\n";
}
#endif
