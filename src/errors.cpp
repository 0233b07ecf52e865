#include "meshmorph/errors.h"

namespace meshmorph {

namespace {
std::string format_location(const std::string& file, long line, const std::string& message) {
  std::string s;
  if (!file.empty()) s += file + ":";
  if (line > 0) s += std::to_string(line) + ":";
  if (!s.empty()) s += " ";
  return s + message;
}
}  // namespace

InputError::InputError(std::string file, long line, std::string message)
    : Error(format_location(file, line, message)), file_(std::move(file)), line_(line), message_(std::move(message)) {}

void throw_invariant(const char* condition, const char* file, int line, const std::string& msg) {
  throw InvariantError(std::string("internal error at ") + file + ":" + std::to_string(line) + ": " + msg + " (" +
                       condition + ")");
}

}  // namespace meshmorph
