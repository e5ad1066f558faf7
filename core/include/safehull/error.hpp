// safehull::Error — the one exception type the library throws at its boundary.
#pragma once

#include <stdexcept>
#include <string>

namespace safehull {

/// Thrown for bad input and failed output: `file` names the file (may be empty), `what()` reads
/// "FILE: PROBLEM" so the CLI can print it as one line.
class Error : public std::runtime_error {
 public:
  Error(const std::string& file, const std::string& problem)
      : std::runtime_error(file.empty() ? problem : file + ": " + problem),
        file_(file),
        problem_(problem) {}
  const std::string& file() const { return file_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  std::string problem_;
};

}  // namespace safehull
