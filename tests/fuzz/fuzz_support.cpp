#include "fuzz_support.hpp"

#include <cxxabi.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <typeinfo>

namespace larmor::fuzz {

namespace fs = std::filesystem;

namespace {

std::string demangled(const char* name) {
  int status = 0;
  const std::unique_ptr<char, decltype(&std::free)> text(
      abi::__cxa_demangle(name, nullptr, nullptr, &status), &std::free);
  return status == 0 && text ? std::string(text.get()) : std::string(name);
}

void remove_scratch_folder() {
  std::error_code ignored;
  fs::remove_all(scratch_folder(), ignored);
}

}  // namespace

const fs::path& scratch_folder() {
  static const fs::path folder = [] {
    const fs::path base =
        fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    auto path = base / fmt::format("larmor-fuzz-{}", ::getpid());
    fs::create_directories(path);
    std::atexit(remove_scratch_folder);
    return path;
  }();
  return folder;
}

fs::path write_input(const std::uint8_t* data, std::size_t size, const std::string& name) {
  const auto path = scratch_folder() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) finding(fmt::format("cannot write the input to {}", path.string()));
  return path;
}

void finding(std::string_view what) {
  std::fprintf(stderr, "\n==== larmor fuzz finding: %.*s\n", static_cast<int>(what.size()),
               what.data());
  std::fflush(stderr);
  std::abort();
}

std::string expected_failure(const fs::path& file) {
  try {
    throw;
  } catch (const std::runtime_error& error) {
    const auto type = demangled(typeid(error).name());
    const std::string message = error.what();
    if (type.starts_with("YAML::"))
      finding(fmt::format("yaml-cpp's {} escaped the reader: {}", type, message));
    if (message.empty()) finding(fmt::format("a {} without a message", type));
    if (!file.empty() && message.find(file.filename().string()) == std::string::npos)
      finding(fmt::format("a {} that does not name the file {}: {}", type, file.string(), message));
    return message;
  } catch (const std::exception& error) {
    finding(fmt::format("undocumented exception {}: {}", demangled(typeid(error).name()),
                        error.what()));
  } catch (...) {
    finding("an exception that is not a std::exception");
  }
}

}  // namespace larmor::fuzz
