// Running the safehull binary from a CLI test, and reading its --json output. Header-only: the
// binary's path is the SAFEHULL_BINARY definition of the test target including it (or the
// SAFEHULL_BINARY environment variable, which ctest sets).
#pragma once

#include <sys/wait.h>
#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

#include "safehull/mesh.hpp"

namespace safehull::test {

inline std::string safehull_binary() {
  const char* env = std::getenv("SAFEHULL_BINARY");
  return env && *env ? env : SAFEHULL_BINARY;
}

/// Runs `safehull ARGS` (a shell word list), returns the exit code; stdout goes to `out`, and
/// stderr to `err` when `err_path` names a file for it.
inline int run_safehull(const std::string& args, std::string& out, const std::string& err_path = "",
                        std::string* err = nullptr) {
  std::string command = "'" + safehull_binary() + "' " + args;
  if (!err_path.empty()) command += " 2>'" + err_path + "'";
  FILE* pipe = ::popen(command.c_str(), "r");
  REQUIRE(pipe != nullptr);
  char buffer[4096];
  out.clear();
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  const int status = ::pclose(pipe);
  if (err && !err_path.empty()) {
    std::ifstream in(err_path);
    err->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// The number after `"key":` in a JSON text (fails the test when absent).
inline double json_number(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\":");
  REQUIRE(at != std::string::npos);
  return std::strtod(json.c_str() + at + key.size() + 3, nullptr);
}

/// An OBJ file of `m` at full double precision.
inline void write_obj(const std::string& path, const Mesh& m) {
  std::ofstream f(path);
  f.precision(17);
  for (const Vec3& v : m.vertices) f << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const Triangle& t : m.triangles)
    f << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
}

}  // namespace safehull::test
