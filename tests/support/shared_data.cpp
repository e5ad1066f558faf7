#include "shared_data.hpp"

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>

namespace safehull::test {

std::string shared_data() {
  const char* env = std::getenv("SAFEHULL_SHARED_DATA");
  std::filesystem::path p = env && *env ? env : SAFEHULL_SHARED_DATA_DEFAULT;
  std::error_code ec;
  return std::filesystem::is_directory(p, ec) ? std::filesystem::canonical(p).string() : "";
}

std::string shared_path(const std::string& relative) {
  std::string root = shared_data();
  if (root.empty()) {
    WARN("skipped: ../shared/data is absent (set SAFEHULL_SHARED_DATA)");
    return "";
  }
  std::filesystem::path p = std::filesystem::path(root) / relative;
  if (!std::filesystem::exists(p)) {
    WARN("skipped: " << p.string() << " is absent");
    return "";
  }
  return p.string();
}

}  // namespace safehull::test
