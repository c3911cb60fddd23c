// What every armeye fuzz target shares: the contract it checks and a scratch directory.
//
// The contract for bytes from outside (frames, responses, buffers, requests, files): a decoder
// returns or throws a std::exception whose what() is one non-empty line; anything else (a crash,
// a sanitizer report, another exception type, a multi-line or empty message) is a finding.
// libFuzzer runs one input at a time in one thread, so the scratch directory needs no locking.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace armeye::fuzz {

/// Aborts (a libFuzzer finding) when `message` is not one non-empty line.
inline void RequireOneLine(std::string_view where, std::string_view message) {
  if (message.empty() || message.find('\n') != std::string_view::npos) {
    std::fprintf(stderr, "%.*s: error message is not one line: '%.*s'\n",
                 static_cast<int>(where.size()), where.data(), static_cast<int>(message.size()),
                 message.data());
    std::abort();
  }
}

/// Runs `f`; a std::exception must carry a one-line message, any other exception aborts.
template <typename F>
void ExpectOneLineErrors(std::string_view where, F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    RequireOneLine(where, e.what());
  }
}

/// A per-process directory under the system temp directory, removed at exit.
inline const std::filesystem::path& ScratchDir() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path d =
        std::filesystem::temp_directory_path() / ("armeye-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(ScratchDir(), ec);
    });
    return d;
  }();
  return dir;
}

inline void WriteBytes(const std::filesystem::path& path, const std::uint8_t* data,
                       std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

}  // namespace armeye::fuzz
