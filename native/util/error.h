// Error types shared by every module.
//
// Invalid input (a file, camera, frame or field that is wrong) throws std::invalid_argument with
// a message that names it. Algorithmic failure throws meshcap::Error. A progress callback that
// returns false ends the work with meshcap::Cancelled. Library code never calls exit/abort.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace meshcap {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled") {}
  explicit Cancelled(const std::string& what) : Error(what) {}
};

// Builds a message from streamable parts: Concat("camera ", name, ": frame ", i).
template <typename... Parts>
std::string Concat(Parts&&... parts) {
  std::ostringstream out;
  (out << ... << std::forward<Parts>(parts));
  return out.str();
}

template <typename... Parts>
[[noreturn]] void ThrowInvalid(Parts&&... parts) {
  throw std::invalid_argument(Concat(std::forward<Parts>(parts)...));
}

}  // namespace meshcap
