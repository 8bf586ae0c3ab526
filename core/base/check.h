#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace evb {

/// Bad user input or a broken precondition of a public API: the message names the problem.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A model file or byte buffer that is truncated, corrupted or of the wrong version.
class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace internal {
[[noreturn]] void AbortOnBrokenInvariant(const char* condition, const char* file, int line);
}  // namespace internal

}  // namespace evb

/// Internal invariant: always checked, aborts with the condition text (a bug, never user input).
#define EVB_DEMAND(condition)                                              \
  do {                                                                     \
    if (!(condition)) {                                                    \
      ::evb::internal::AbortOnBrokenInvariant(#condition, __FILE__, __LINE__); \
    }                                                                      \
  } while (0)

/// API precondition: throws evb::InputError with the streamed message when the condition fails.
#define EVB_THROW_UNLESS(condition, message)  \
  do {                                        \
    if (!(condition)) {                       \
      std::ostringstream evb_msg_;            \
      evb_msg_ << message;                    \
      throw ::evb::InputError(evb_msg_.str()); \
    }                                         \
  } while (0)
