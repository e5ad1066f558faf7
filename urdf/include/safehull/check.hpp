// safehull check: shows with FCL, the collision library planners use, that a converted robot
// misses no contact its original geometry has, how tight the new geometry is, and how much faster
// it is to query.
//
// Per link (matched by name), random sphere and box probes are placed in and around the link's
// reference geometry (its original collision elements, or its visual ones). Each probe is queried
// against the reference, built as FCL sees the original (meshes as BVHModel<OBBRSS>, primitives as
// FCL shapes), and against the converted link's collision elements (closed convex meshes as
// fcl::Convex, other meshes as BVHModel, primitives as shapes). Geometry is treated as solid: a
// probe inside a closed mesh touches it even when it meets no triangle (decided by the generalised
// winding number), as for fcl::Convex and the primitives.
//
// A probe is a violation when it touches the reference but not the converted geometry, or when
// its distance to the converted geometry exceeds its distance to the reference by more than
// `tolerance` times the link's size. A link missing from the converted robot, or left without
// collision geometry while the original has some, is a violation too.
//
// Precision: sphere probes are evaluated as the distance of their centre minus the radius. FCL's
// GJK on curved shapes converges to about 1e-8 only, above the tolerance; polytope pairs (boxes,
// convex meshes, triangles) and point queries are exact to rounding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace safehull {

enum class CheckReference {
  collision,  ///< the original robot's <collision> elements
  visual      ///< the original robot's <visual> elements: what the robot looks like
};

struct CheckOptions {
  CheckReference reference = CheckReference::collision;
  std::size_t probes = 1000;  ///< per link: half spheres, half boxes
  std::uint64_t seed = 1;     ///< probes depend on the seed and the link name only
  /// Mesh resolution for both files (package://NAME through these first, then the environment and
  /// an upward search, as `safehull urdf` resolves them).
  std::vector<std::pair<std::string, std::string>> package_paths;
  bool use_environment = true;
  /// Optional JSON report of the conversion (`safehull urdf --report`): per-link distance bounds
  /// that the largest distance lost is compared with. Empty: no bounds.
  std::string bound_report;
  double margin = 0.1;       ///< probe region: reference bounding box grown by this x diagonal
  double min_probe = 0.005;  ///< probe size range (sphere diameter, box's longest side) as a
  double max_probe = 0.2;    ///< fraction of the link's diagonal, log-uniform
  /// Per link: copies of the link at random poses near it, queried link against link (the
  /// planner's query: BVH-BVH against Convex-Convex). Timed, and checked: the converted pair
  /// must not be farther apart than the original pair.
  std::size_t pairs = 50;
  double tolerance = 1e-9;  ///< distance slack, relative to the link's diagonal
  unsigned jobs = 0;        ///< threads over links; 0: std::thread::hardware_concurrency
  /// Called with (links done, links total), serialised under a lock, from worker threads.
  std::function<void(std::size_t, std::size_t)> progress;
};

/// How the checked geometry of one link was built in FCL.
struct CheckGeometry {
  std::size_t elements = 0;    ///< FCL objects
  std::size_t convex = 0;      ///< meshes as fcl::Convex
  std::size_t bvh = 0;         ///< meshes as BVHModel<OBBRSS>
  std::size_t primitives = 0;  ///< boxes, spheres, cylinders
  std::size_t solid = 0;       ///< BVH meshes closed enough for the inside test
  std::size_t triangles = 0;   ///< of all meshes
  std::size_t vertices = 0;
};

struct LinkCheck {
  std::string name;
  /// "ok", "violation", "missing" (not in the converted robot), "empty" (converted link has no
  /// collision geometry while the reference has some), "no geometry" (nothing to check).
  std::string status = "ok";
  double size = 0;  ///< diagonal of the reference bounding box (metres)
  CheckGeometry original, converted;
  std::size_t probes = 0;
  std::size_t touching = 0;             ///< probes touching the reference
  std::size_t separated = 0;            ///< probes touching neither geometry
  std::size_t violations = 0;           ///< probes; +1 when missing or empty
  std::size_t contact_violations = 0;   ///< touching the reference, clear of the converted
  std::size_t distance_violations = 0;  ///< clear of both, converted farther than reference
  std::size_t pair_violations = 0;      ///< converted pair farther apart than original pair
  double worst_violation = 0;           ///< largest converted minus reference distance (metres)
  std::size_t query_errors = 0;         ///< FCL queries that threw (probe skipped, counted)
  double max_lost = 0;   ///< largest reference minus converted distance, separated probes
  double mean_lost = 0;  ///< mean of the same
  bool has_bound = false;
  double bound = 0;          ///< the conversion's distance bound for this link
  bool within_bound = true;  ///< max_lost <= bound (+ tolerance), or no bound
  /// Mean FCL time per probe (seconds) over the separated probes: the queries against every
  /// element of the link's geometry (boxes: collide, then distance; spheres: distance of the
  /// centre), each probe timed twice and the faster kept. speedup = original / converted.
  double t_original = 0, t_converted = 0, speedup = 0;
  /// Link-against-link distance queries (separated pairs): mean seconds per query, ratio.
  std::size_t pairs = 0;
  double pair_t_original = 0, pair_t_converted = 0, pair_speedup = 0;
  std::vector<std::string> notes;  ///< meshes not used as Convex and why, open meshes, ...
};

struct CheckReport {
  std::string original, converted;  ///< the URDF files
  CheckReference reference = CheckReference::collision;
  std::vector<LinkCheck> links;          ///< the original's links, in document order
  std::vector<std::string> extra_links;  ///< converted links the original does not have
  std::size_t probes = 0, violations = 0, query_errors = 0;
  std::size_t links_over_bound = 0;
  double max_lost = 0;  ///< over all links, metres
  /// Robot-wide mean times per probe (seconds) and their ratio.
  double t_original = 0, t_converted = 0, speedup = 0;
  double pair_t_original = 0, pair_t_converted = 0, pair_speedup = 0;
  bool ok() const { return violations == 0; }
};

/// Check `converted_urdf` against `original_urdf`. Throws Error naming the file for an unreadable
/// URDF, a mesh that does not resolve or load, or an unreadable bound report. Deterministic: the
/// same files and options give the same results (times aside), whatever `jobs`.
CheckReport check_robot(const std::string& original_urdf, const std::string& converted_urdf,
                        const CheckOptions& options = {});

const char* to_string(CheckReference reference);

}  // namespace safehull
