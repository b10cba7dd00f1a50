// Error conventions (docs/architecture.md "three kinds of failure"):
//  - a broken invariant is a bug: ADVSHIELD_CHECK aborts with file:line;
//  - bad input (config, spec text, file, flag) throws InputError with a message that
//    names the value and the fix; the CLI turns it into exit code 2;
//  - expected outcomes (an unsafe or diverged rollout) are data, never exceptions.
#pragma once

#include <fmt/format.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace advshield {

/// Bad user input. what() is one line naming the offending value and the accepted ones.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

/// Throws InputError with a fmt-formatted message.
template <typename... Args>
[[noreturn]] void ThrowInput(fmt::format_string<Args...> format, Args&&... args) {
  throw InputError(fmt::format(format, std::forward<Args>(args)...));
}

[[noreturn]] inline void AbortInvariant(const char* expr, const char* file, int line, const std::string& detail) {
  std::fprintf(stderr, "advshield: internal error: %s failed at %s:%d %s\n", expr, file, line, detail.c_str());
  std::abort();
}

}  // namespace advshield

/// Aborts (a bug, not bad input) when `cond` is false.
#define ADVSHIELD_CHECK(cond, ...)                                                       \
  do {                                                                                   \
    if (!(cond)) ::advshield::AbortInvariant(#cond, __FILE__, __LINE__, "" __VA_ARGS__); \
  } while (0)
