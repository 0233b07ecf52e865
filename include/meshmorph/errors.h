// The exception hierarchy of meshmorph (model: pmp's exceptions.h).
// The CLI maps InputError and TopologyError to exit code 2 (bad input / not morphable), SolverError
// to 3 (these features are not enough to map the pair) and every other exception to 1.
#pragma once

#include <stdexcept>
#include <string>

namespace meshmorph {

/// Base of all meshmorph errors.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file or argument the user gave is wrong: unreadable, malformed, out of range.
/// what() is one line: "FILE:LINE: MESSAGE" (LINE omitted when 0, FILE when empty).
class InputError : public Error {
 public:
  InputError(std::string file, long line, std::string message);
  explicit InputError(std::string message) : InputError({}, 0, std::move(message)) {}
  const std::string& file() const { return file_; }
  long line() const { return line_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  long line_;
  std::string message_;
};

/// The input is well formed but its topology does not allow the operation (e.g. not morphable).
class TopologyError : public Error {
 public:
  using Error::Error;
};

/// A numerical stage failed (a solver did not converge, a map folded).
class SolverError : public Error {
 public:
  using Error::Error;
};

/// Writing an output failed (disk full, permission, missing directory).
class IoError : public Error {
 public:
  using Error::Error;
};

/// An internal invariant was violated: a bug in meshmorph, never the user's fault.
class InvariantError : public Error {
 public:
  using Error::Error;
};

[[noreturn]] void throw_invariant(const char* condition, const char* file, int line, const std::string& msg);

}  // namespace meshmorph

/// Checks an invariant in all build types; throws InvariantError naming file and line.
#define MM_ASSERT(cond, msg)                                                      \
  do {                                                                            \
    if (!(cond)) ::meshmorph::throw_invariant(#cond, __FILE__, __LINE__, (msg)); \
  } while (false)
