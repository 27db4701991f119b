#pragma once
// Errors of the non-real-time API. Every message says what was wrong and where (file, line,
// field, value); programs catch aldmp::Error at main and exit non-zero with what().
#include <stdexcept>
#include <string>

namespace aldmp {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace aldmp
