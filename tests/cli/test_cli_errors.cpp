// End to end: `safehull mesh` on bad input files and bad output paths fails with exit code 1,
// a one-line message naming the file, and no output file; usage errors exit with 2.
#include <catch2/catch.hpp>
#include <filesystem>
#include <iterator>
#include <string>
#include <vector>

#include "checkers.hpp"
#include "cli_run.hpp"
#include "safehull/io.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using safehull::test::safehull_binary;
using TempDir = safehull::test::TempDir;

namespace {

struct Run {
  int code = -1;
  std::string err;
};

// Runs `safehull ARGS` (ARGS already quoted), capturing stderr in a file it then removes: the
// tests below count what is left in the folder.
Run run(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / "stderr.txt";
  Run r;
  std::string out;
  r.code = safehull::test::run_safehull(args, out, err.string(), &r.err);
  fs::remove(err);
  return r;
}

std::string quote(const fs::path& p) {
  return "'" + p.string() + "'";
}

void write(const fs::path& p, const std::string& text) {
  safehull::test::write_text(p, text);
}

const char* cube_obj =
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n"
    "f 1 3 2\nf 2 3 4\nf 5 6 7\nf 6 8 7\nf 1 2 5\nf 2 6 5\n"
    "f 3 7 4\nf 4 7 8\nf 1 5 3\nf 3 5 7\nf 2 4 6\nf 4 8 6\n";

}  // namespace

TEST_CASE("safehull mesh: bad input files fail cleanly, naming the file", "[cli][errors]") {
  if (!fs::exists(safehull_binary())) {
    WARN("skipped: no safehull binary at " << safehull_binary());
    return;
  }
  TempDir dir("safehull_test_cli_errors");
  const fs::path out = dir.path / "out.obj";
  struct Case {
    std::string name, contents, words;
  };
  const Case cases[] = {
      {"empty.ply", "", "empty"},
      {"nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "non-finite"},
      {"lines.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\n", "no triangles"},
      {"truncated.ply", "ply\nformat ascii 1.0\nelement vertex 8\n", "end_header"},
      {"garbage.stl", "not a mesh at all\n", "not an STL"},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    const fs::path input = dir.path / c.name;
    write(input, c.contents);
    const Run r = run("mesh " + quote(input) + " " + quote(out) + " --ratio 0.5", dir.path);
    CHECK(r.code == 1);
    CHECK(r.err.find(input.string()) != std::string::npos);
    CHECK(r.err.find(c.words) != std::string::npos);
    CHECK(r.err.find("error") != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
  const fs::path missing = dir.path / "missing.stl";
  const Run r = run("mesh " + quote(missing) + " " + quote(out) + " --ratio 0.5", dir.path);
  CHECK(r.code == 1);
  CHECK(r.err.find(missing.string()) != std::string::npos);
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE("safehull mesh: bad output paths fail cleanly and leave nothing", "[cli][errors]") {
  if (!fs::exists(safehull_binary())) {
    WARN("skipped: no safehull binary at " << safehull_binary());
    return;
  }
  TempDir dir("safehull_test_cli_errors");
  const fs::path input = dir.path / "cube with space.obj";
  write(input, cube_obj);
  for (const fs::path& out : {dir.path / "out.xyz", dir.path / "no" / "dir" / "out.stl"}) {
    INFO(out.string());
    const Run r = run("mesh " + quote(input) + " " + quote(out) + " --ratio 0.5", dir.path);
    CHECK(r.code == 1);
    CHECK(r.err.find(out.string()) != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
  // Only the input is left in the folder: no temporary files.
  CHECK(std::distance(fs::directory_iterator(dir.path), {}) == 1);

  // Usage errors: exit code 2.
  CHECK(run("mesh", dir.path).code == 2);
  CHECK(run("mesh " + quote(input), dir.path).code == 2);

  // And the same input with a good output path works and encloses the cube.
  const fs::path good = dir.path / "good.stl";
  CHECK(run("mesh " + quote(input) + " " + quote(good) + " --ratio 0.5", dir.path).code == 0);
  REQUIRE(fs::exists(good));
  const safehull::Box box = safehull::bounding_box(safehull::load_mesh(good.string()));
  CHECK((box.min.array() <= 0.0).all());
  CHECK((box.max.array() >= 1.0).all());
}

TEST_CASE("safehull mesh: options that would drop the stop or the promise are usage errors",
          "[cli][errors]") {
  if (!fs::exists(safehull_binary())) {
    WARN("skipped: no safehull binary at " << safehull_binary());
    return;
  }
  TempDir dir("safehull_test_cli_errors");
  const fs::path input = dir.path / "cube.obj", out = dir.path / "out.obj";
  write(input, cube_obj);
  // --vertices 0 and --ratio 0 once passed as the only stop and simplified the part as far as
  // it goes; --weld 0.02 moved the bunny's vertices by up to 2% of the diagonal and the result
  // missed the file by 1.5% while reporting 0.15%; an overflowing count became LONG_MAX.
  for (const char* options : {"--vertices 0", "--ratio 0", "--epsilon 1% --weld 0.02",
                              "--vertices 99999999999999999999"}) {
    INFO(options);
    const Run r = run("mesh " + quote(input) + " " + quote(out) + " " + options, dir.path);
    CHECK(r.code == 2);
    CHECK(r.err.find("usage") != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
  // Welding less than the default (or not at all) still gives a result containing the file.
  for (const char* weld : {"0", "-1", "1e-6"}) {
    INFO(weld);
    const Run r =
        run("mesh " + quote(input) + " " + quote(out) + " --ratio 0.5 --weld " + weld, dir.path);
    CHECK(r.code == 0);
    REQUIRE(fs::exists(out));
    safehull::LoadOptions exact;
    exact.weld_tolerance = -1.0;
    const safehull::Mesh result = safehull::load_mesh(out.string(), exact);
    const safehull::Mesh file = safehull::load_mesh(input.string(), exact);
    std::vector<safehull::Vec3> points = safehull::test::sample_surface(file, 500, 1);
    points.insert(points.end(), file.vertices.begin(), file.vertices.end());
    CHECK(safehull::test::max_distance_outside(result, points) <= 1e-9);
    fs::remove(out);
  }
}

TEST_CASE("cli: every command's --help exits 0 and explains every option of its usage", "[cli]") {
  for (const char* command : {"mesh", "decompose", "urdf", "check"}) {
    INFO(command);
    std::string out;
    CHECK(safehull::test::run_safehull(std::string(command) + " --help", out) == 0);
    const std::string usage_line = out.substr(0, out.find('\n'));
    CHECK(usage_line.find(std::string("usage: safehull ") + command) == 0);
    const std::string body = out.substr(usage_line.size());
    // Every --option named in the usage line has a line of its own in the help.
    for (std::size_t at = usage_line.find("--"); at != std::string::npos;
         at = usage_line.find("--", at + 2)) {
      std::size_t end = usage_line.find_first_of(" ]|", at);
      const std::string option = usage_line.substr(at, end - at);
      INFO(option);
      CHECK(body.find("  " + option) != std::string::npos);
    }
  }
}
