// safehull check: FCL evidence that a converted robot misses no contact of the original.
#include <cstdio>
#include <memory>
#include <string>

#include "cli.hpp"
#include "safehull/check.hpp"
#include "safehull/error.hpp"

namespace safehull {
namespace {

std::string micro(double seconds) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", seconds * 1e6);
  return buf;
}

std::string metres(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

void geometry_json(cli::Json& j, const char* key, const CheckGeometry& g) {
  j.begin_object(key)
      .value("elements", g.elements)
      .value("convex", g.convex)
      .value("bvh", g.bvh)
      .value("primitives", g.primitives)
      .value("solid", g.solid)
      .value("triangles", g.triangles)
      .value("vertices", g.vertices)
      .end_object();
}

std::string to_json(const CheckReport& r, bool times) {
  cli::Json j;
  j.begin_object()
      .value("original", r.original)
      .value("converted", r.converted)
      .value("reference", to_string(r.reference))
      .value("ok", r.ok())
      .value("probes", r.probes)
      .value("violations", r.violations)
      .value("query_errors", r.query_errors)
      .value("links_over_bound", r.links_over_bound)
      .value("max_lost", r.max_lost);
  if (times)
    j.value("t_original", r.t_original)
        .value("t_converted", r.t_converted)
        .value("speedup", r.speedup)
        .value("pair_t_original", r.pair_t_original)
        .value("pair_t_converted", r.pair_t_converted)
        .value("pair_speedup", r.pair_speedup);
  j.begin_array("links");
  for (const LinkCheck& l : r.links) {
    j.begin_object()
        .value("link", l.name)
        .value("status", l.status)
        .value("size", l.size)
        .value("probes", l.probes)
        .value("touching", l.touching)
        .value("separated", l.separated)
        .value("violations", l.violations)
        .value("contact_violations", l.contact_violations)
        .value("distance_violations", l.distance_violations)
        .value("pairs", l.pairs)
        .value("pair_violations", l.pair_violations)
        .value("worst_violation", l.worst_violation)
        .value("query_errors", l.query_errors)
        .value("max_lost", l.max_lost)
        .value("mean_lost", l.mean_lost);
    if (l.has_bound) j.value("bound", l.bound).value("within_bound", l.within_bound);
    if (times)
      j.value("t_original", l.t_original)
          .value("t_converted", l.t_converted)
          .value("speedup", l.speedup)
          .value("pair_t_original", l.pair_t_original)
          .value("pair_t_converted", l.pair_t_converted)
          .value("pair_speedup", l.pair_speedup);
    geometry_json(j, "original_geometry", l.original);
    geometry_json(j, "converted_geometry", l.converted);
    j.begin_array("notes");
    for (const std::string& n : l.notes) j.value("", n);
    j.end_array().end_object();
  }
  j.end_array().begin_array("extra_links");
  for (const std::string& n : r.extra_links) j.value("", n);
  j.end_array().end_object();
  return j.str();
}

void print_table(const CheckReport& r, bool times) {
  bool bounds = false;
  for (const LinkCheck& l : r.links) bounds = bounds || l.has_bound;
  std::printf("%-24s %7s %5s %10s %10s", "link", "probes", "viol", "max lost", "mean lost");
  if (bounds) std::printf(" %10s", "bound");
  if (times) std::printf(" %9s %9s %8s %8s", "t_orig us", "t_conv us", "speed-up", "pair x");
  std::printf("  geometry (original -> converted)\n");
  for (const LinkCheck& l : r.links) {
    std::string name = l.name.size() > 24 ? l.name.substr(0, 21) + "..." : l.name;
    std::printf("%-24s %7zu %5zu %10s %10s", name.c_str(), l.probes, l.violations,
                l.separated ? metres(l.max_lost).c_str() : "-",
                l.separated ? metres(l.mean_lost).c_str() : "-");
    if (bounds)
      std::printf(" %9s%s", l.has_bound ? metres(l.bound).c_str() : "-",
                  l.has_bound && !l.within_bound ? "!" : " ");
    if (times) {
      if (l.separated)
        std::printf(" %9s %9s %7.1fx", micro(l.t_original).c_str(), micro(l.t_converted).c_str(),
                    l.speedup);
      else
        std::printf(" %9s %9s %8s", "-", "-", "-");
      if (l.pairs)
        std::printf(" %7.1fx", l.pair_speedup);
      else
        std::printf(" %8s", "-");
    }
    if (l.status == "ok" || l.status == "violation")
      std::printf("  %zu mesh/%zu prim -> %zu convex/%zu bvh/%zu prim%s\n",
                  l.original.bvh + l.original.convex, l.original.primitives, l.converted.convex,
                  l.converted.bvh, l.converted.primitives,
                  l.status == "violation" ? "  VIOLATION" : "");
    else
      std::printf("  %s%s\n", l.status.c_str(),
                  l.status == "missing" || l.status == "empty" ? "  VIOLATION" : "");
    for (const std::string& n : l.notes) std::printf("    note: %s\n", n.c_str());
  }
  for (const std::string& n : r.extra_links)
    std::printf("note: converted link '%s' is not in the original\n", n.c_str());
}

int run_check(int argc, char** argv) {
  cli::Args args(argc, argv,
                 {"--reference", "--probes", "--pairs", "--package-path", "--seed",
                  "--bound-report", "--jobs"},
                 {"--json", "--quiet", "--no-times"});
  if (args.positional().size() != 2)
    throw cli::UsageError{"expected ORIGINAL.urdf and CONVERTED.urdf"};
  CheckOptions options;
  const std::string reference = args.get("--reference", "collision");
  if (reference == "collision")
    options.reference = CheckReference::collision;
  else if (reference == "visual")
    options.reference = CheckReference::visual;
  else
    throw cli::UsageError{"--reference must be collision or visual"};
  long probes = args.get_int("--probes", long(options.probes));
  if (probes < 1 || probes > 100000000) throw cli::UsageError{"--probes must be a positive count"};
  options.probes = std::size_t(probes);
  long pairs = args.get_int("--pairs", long(options.pairs));
  if (pairs < 0 || pairs > 100000000) throw cli::UsageError{"--pairs must be a count"};
  options.pairs = std::size_t(pairs);
  long seed = args.get_int("--seed", long(options.seed));
  options.seed = std::uint64_t(seed);
  long jobs = args.get_int("--jobs", 0);
  if (jobs < 0 || jobs > 1024) throw cli::UsageError{"--jobs must be 0 (all cores) or a count"};
  options.jobs = unsigned(jobs);
  for (const std::string& entry : args.all("--package-path")) {
    std::size_t eq = entry.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == entry.size())
      throw cli::UsageError{"--package-path takes NAME=DIR, got '" + entry + "'"};
    options.package_paths.emplace_back(entry.substr(0, eq), entry.substr(eq + 1));
  }
  options.bound_report = args.get("--bound-report");
  const bool quiet = args.flag("--quiet"), json = args.flag("--json");
  const bool times = !args.flag("--no-times");

  std::unique_ptr<cli::Progress> bar;
  options.progress = [&](std::size_t done, std::size_t n) {
    if (!bar) bar = std::make_unique<cli::Progress>("check", n, quiet || json);
    bar->update(done);
  };
  CheckReport report = check_robot(args.positional()[0], args.positional()[1], options);
  if (bar) bar->finish();

  if (json) {
    std::fputs(to_json(report, times).c_str(), stdout);
  } else {
    if (!quiet) print_table(report, times);
    std::printf("%s: %zu links, %zu probes, %zu violations, largest distance lost %s m",
                report.ok() ? "ok" : "FAILED", report.links.size(), report.probes,
                report.violations, metres(report.max_lost).c_str());
    if (times && report.speedup > 0)
      std::printf(", probe queries %.1fx faster (%s -> %s us)", report.speedup,
                  micro(report.t_original).c_str(), micro(report.t_converted).c_str());
    if (times && report.pair_speedup > 0)
      std::printf(", link-link queries %.1fx faster (%s -> %s us)", report.pair_speedup,
                  micro(report.pair_t_original).c_str(), micro(report.pair_t_converted).c_str());
    if (report.query_errors) std::printf(", %zu FCL query errors", report.query_errors);
    if (report.links_over_bound)
      std::printf(", %zu links over their bound", report.links_over_bound);
    std::printf("\n");
  }
  return report.ok() ? 0 : 1;
}

}  // namespace

SAFEHULL_COMMAND(
    registered_check, "check",
    "ORIGINAL.urdf CONVERTED.urdf [--reference collision|visual] [--probes N] [--pairs N] "
    "[--package-path NAME=DIR]... [--bound-report FILE] [--seed S] [--jobs N] [--json] "
    "[--no-times] [--quiet]",
    "prove with FCL that the converted robot misses no contact of the original", run_check,
    "Each link of ORIGINAL is matched by name in CONVERTED; probes (spheres and boxes in and\n"
    "around the link) and copies of the link are queried against both with FCL.\n\n"
    "  --reference collision|visual  measure against the original's collision (default) or\n"
    "                                visual elements\n"
    "  --probes N                    probes per link (default 1000)\n"
    "  --pairs N                     link-link queries per link (default 50)\n"
    "  --package-path NAME=DIR       resolve package://NAME here first (repeatable)\n"
    "  --bound-report FILE           `safehull urdf --report` file: compare the distance lost\n"
    "                                with each link's reported bound\n"
    "  --seed S                      probe seed (default 1); same seed, same probes\n"
    "  --jobs N                      threads over links (default: all cores)\n"
    "  --json                        machine-readable report on stdout\n"
    "  --no-times                    leave times out (byte-identical reports)\n"
    "  --quiet                       no table, no progress\n\n"
    "Exit status: 0 no violation, 1 a violation or an error, 2 a bad command line.\n");

}  // namespace safehull
