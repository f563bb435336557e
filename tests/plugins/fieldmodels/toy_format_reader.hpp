#pragma once
// A test-only field-model format (toy_format_reader.cpp registers its reader).
#include <string_view>

namespace larmor::test_fixtures {
inline constexpr std::string_view toy_format_name = "toy";
inline constexpr std::string_view toy_format_signature = "# toy field model";
}  // namespace larmor::test_fixtures
