#pragma once
// What every fuzz target shares: a scratch folder of the process's own for the readers that
// take a path, the rule for what counts as an expected outcome, and how a finding is raised.
//
// A reader's documented failure is a DataError, or a std::runtime_error with a message (the
// libraries' errors the readers let through with their own text). Anything else, an exception
// of another type, one without a message, or a broken promise the target checks (a NaN where
// the reader promises finite values, times that do not increase, a row excluded without its
// flag), is a finding: the target aborts, so libFuzzer saves the input as a crash.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace larmor::fuzz {

// A folder of this process's own, on /dev/shm when there is one (no disk write per input),
// created on first use and removed at exit.
const std::filesystem::path& scratch_folder();

// Writes the input to scratch_folder() / name and returns that path.
std::filesystem::path write_input(const std::uint8_t* data,
                                  std::size_t size,
                                  const std::string& name);

// Prints what broke and aborts.
[[noreturn]] void finding(std::string_view what);

// The message of the exception being handled when it is a documented failure; aborts with a
// finding otherwise (yaml-cpp's own exceptions too: their messages name no file). With `file`,
// the message must name it as well. Call it inside a catch (...) block.
std::string expected_failure(const std::filesystem::path& file = {});

// Aborts with a finding when the condition does not hold.
inline void require(bool condition, std::string_view what) {
  if (!condition) finding(what);
}

}  // namespace larmor::fuzz

// Runs `statement`; a documented failure naming `file` is an expected outcome, anything else
// a finding.
#define LARMOR_FUZZ_EXPECTING_DOCUMENTED_ERRORS(file, statement) \
  try {                                                          \
    statement;                                                   \
  } catch (...) {                                                \
    (void)::larmor::fuzz::expected_failure(file);                \
  }
