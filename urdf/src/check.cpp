// safehull check: random probes against a link's original and converted geometry in FCL.
#include "safehull/check.hpp"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <thread>

#include "check_detail.hpp"
#include "safehull/error.hpp"

namespace safehull {

using namespace check_detail;

const char* to_string(CheckReference reference) {
  return reference == CheckReference::visual ? "visual" : "collision";
}

namespace {

struct Probe {
  bool box = false;
  double radius = 0;                                       ///< sphere
  Vec3 half = Vec3::Zero();                                ///< box half extents
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< in the link frame
};

struct Outcome {
  bool touched = false;
  double distance = std::numeric_limits<double>::infinity();  ///< 0 when touched
  bool error = false;
  double seconds = 0;  ///< FCL time; complete only when not touched (no early exit)
};

std::uint64_t mix(std::uint64_t x) {  // splitmix64 finaliser
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ull;
  return h;
}

// Shoemake: a uniformly random rotation from three uniform numbers.
Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  double u1 = uniform(rng), u2 = uniform(rng), u3 = uniform(rng);
  const double two_pi = 6.283185307179586;
  Eigen::Quaterniond q(
      std::sqrt(u1) * std::cos(two_pi * u3), std::sqrt(1 - u1) * std::sin(two_pi * u2),
      std::sqrt(1 - u1) * std::cos(two_pi * u2), std::sqrt(u1) * std::sin(two_pi * u3));
  return q.normalized().toRotationMatrix();
}

// Sizes log-uniform over [min_probe, max_probe] x diagonal; half the probes anywhere in the grown
// box, half straddling the surface (inside, touching, just clear) where a shrunk hull shows.
Probe make_probe(std::mt19937_64& rng, const LinkGeometry& reference, const Box& region,
                 double diag, const CheckOptions& options) {
  Probe p;
  p.box = uniform(rng) < 0.5;
  double lo = std::max(options.min_probe, 1e-6), hi = std::max(options.max_probe, lo);
  double s = diag * lo * std::pow(hi / lo, uniform(rng));
  if (p.box) {
    for (int k = 0; k < 3; ++k) p.half[k] = 0.5 * s * (0.25 + 0.75 * uniform(rng));
  } else {
    p.radius = 0.5 * s;
  }
  p.pose.linear() = random_rotation(rng);
  if (uniform(rng) < 0.5) {
    Vec3 u(uniform(rng), uniform(rng), uniform(rng));
    p.pose.translation() = region.min + u.cwiseProduct(region.size());
  } else {
    double a = uniform(rng), b = uniform(rng), c = uniform(rng);
    SurfaceSample at = sample_surface(reference, a, b, c);
    double offset = (2 * uniform(rng) - 1) * (s + 0.02 * diag);
    p.pose.translation() = at.point + offset * at.normal;
  }
  return p;
}

bool inside_solid(const Element& e, const Vec3& link_point) {
  if (!e.solid) return false;
  Vec3 p = e.pose.inverse() * link_point;
  const Box& b = e.solid->box();
  if ((p.array() < b.min.array()).any() || (p.array() > b.max.array()).any()) return false;
  return std::abs(e.solid->winding_number(p)) >= 0.5;
}

// Gap between two boxes (0 when they overlap): a lower bound of the distance of what they hold.
double box_gap(const Box& a, const Vec3& lo, const Vec3& hi) {
  Vec3 gap = (lo - a.max).cwiseMax(a.min - hi).cwiseMax(Vec3::Zero());
  return gap.norm();
}

// Lower bound of the distance between an element and a probe: the gap between their extents
// along the line of their centres (see axis_gap).
double probe_gap(const Element& e, const Probe& probe) {
  Vec3 u = probe.pose.translation() - e.centre;
  double length = u.norm();
  if (!(length > 0)) return 0;
  u /= length;
  Vec3 local = probe.pose.linear().transpose() * u;
  double reach = local.cwiseAbs().dot(probe.half) + probe.radius;
  return u.dot(probe.pose.translation()) - reach - element_support(e, u);
}

// Solid distance from the probe to a link's geometry. Spheres are queried as their centre (a
// zero-radius FCL sphere) minus the radius: exact, where GJK on a sphere is not. Elements are
// visited nearest box first and skipped when their box is no nearer than the best distance so
// far, as a planner's broad phase would: the result is the same, the hull sets pay less.
Outcome evaluate(const LinkGeometry& geometry, const Probe& probe, double gjk_tolerance,
                 bool inside_tests = true) {
  Outcome out;
  fcl::Box<double> box(2 * probe.half.x(), 2 * probe.half.y(), 2 * probe.half.z());
  fcl::Sphere<double> point(0.0);
  box.computeLocalAABB();
  point.computeLocalAABB();
  const fcl::CollisionGeometry<double>* shape =
      probe.box ? static_cast<const fcl::CollisionGeometry<double>*>(&box) : &point;
  using clock = std::chrono::steady_clock;
  auto start = clock::now();

  Vec3 centre = probe.pose.translation();
  Vec3 extent = probe.pose.linear().cwiseAbs() * probe.half;
  Vec3 lo = centre - extent, hi = centre + extent;
  std::vector<std::pair<double, std::size_t>> order;
  order.reserve(geometry.elements.size());
  const double probe_reach = probe.half.norm() + probe.radius;
  for (std::size_t k = 0; k < geometry.elements.size(); ++k) {
    const Element& e = geometry.elements[k];
    double sphere_gap = (centre - e.centre).norm() - e.radius - probe_reach;
    double gap = std::max(box_gap(e.box, lo, hi) - probe.radius, sphere_gap);
    // A hull's own extent orders the hulls well, so the nearest usually comes first.
    if (e.type == Element::Type::convex) gap = std::max(gap, probe_gap(e, probe));
    order.emplace_back(gap, k);
  }
  std::sort(order.begin(), order.end());

  for (const auto& [bound, k] : order) {
    if (bound >= out.distance) break;
    const Element& e = geometry.elements[k];
    double d = 0;
    try {
      bool hit = false;
      if (probe.box && bound <= 0) {
        fcl::CollisionRequest<double> request(1, false, 1, false, true, fcl::GST_LIBCCD);
        fcl::CollisionResult<double> result;
        hit = fcl::collide(e.geometry.get(), e.pose, shape, probe.pose, request, result) > 0;
      }
      if (!hit) {
        fcl::DistanceRequest<double> request(false, false, 0.0, 0.0, gjk_tolerance,
                                             fcl::GST_LIBCCD);
        fcl::DistanceResult<double> result;
        d = fcl::distance(e.geometry.get(), e.pose, shape, probe.pose, request, result);
        if (!std::isfinite(d) || d >= std::numeric_limits<double>::max() * 0.5) {
          out.error = true;  // an unsupported pair answers DBL_MAX
          return out;
        }
      }
      d = hit ? 0.0 : std::max(d - probe.radius, 0.0);
    } catch (const std::exception&) {
      out.error = true;  // libccd can throw on degenerate pairs: counted, never fatal
      return out;
    }
    if (d <= 0) {
      out.touched = true;
      out.distance = 0;
      return out;
    }
    out.distance = std::min(out.distance, d);
  }
  out.seconds = std::chrono::duration<double>(clock::now() - start).count();
  // Clear of every surface: inside a closed mesh then means the probe lies wholly within it.
  if (!inside_tests) return out;
  for (const Element& e : geometry.elements)
    if (inside_solid(e, centre)) {
      out.touched = true;
      out.distance = 0;
      return out;
    }
  return out;
}

Box transformed(const Box& b, const Eigen::Isometry3d& t) {
  Box out{t * b.min, t * b.min};
  for (int k = 1; k < 8; ++k) {
    Vec3 c((k & 1) ? b.max.x() : b.min.x(), (k & 2) ? b.max.y() : b.min.y(),
           (k & 4) ? b.max.z() : b.min.z());
    out.min = out.min.cwiseMin(t * c);
    out.max = out.max.cwiseMax(t * c);
  }
  return out;
}

// Distance between the link and a copy of itself placed at `pose`, the query a planner makes
// between two links: every element pair, nearest boxes first, as in evaluate(). 0 on contact.
double pair_distance(const LinkGeometry& g, const Eigen::Isometry3d& pose, double gjk_tolerance,
                     double& seconds, bool& error) {
  auto start = std::chrono::steady_clock::now();
  std::vector<std::pair<double, std::pair<std::size_t, std::size_t>>> order;
  std::vector<Box> moved;
  std::vector<Vec3> centres;
  // Extents along the line between the two links' centres: one pass per element bounds every
  // pair (the copy's element b starts at low[b], the link's element a ends at high[a]).
  Vec3 centre = 0.5 * (g.box.min + g.box.max);
  Vec3 axis = pose * centre - centre;
  if (axis.norm() > 0) axis.normalize();
  Vec3 local_axis = pose.linear().transpose() * axis;
  std::vector<double> high, low;
  for (const Element& e : g.elements) {
    moved.push_back(transformed(e.box, pose));
    centres.push_back(pose * e.centre);
    high.push_back(element_support(e, axis));
    low.push_back(axis.dot(pose.translation()) - element_support(e, -local_axis));
  }
  for (std::size_t a = 0; a < g.elements.size(); ++a)
    for (std::size_t b = 0; b < g.elements.size(); ++b) {
      const Element& ea = g.elements[a];
      const Element& eb = g.elements[b];
      double sphere_gap = (ea.centre - centres[b]).norm() - ea.radius - eb.radius;
      double box = box_gap(ea.box, moved[b].min, moved[b].max);
      order.push_back({std::max({box, sphere_gap, low[b] - high[a]}), {a, b}});
    }
  std::sort(order.begin(), order.end());
  double best = std::numeric_limits<double>::infinity();
  for (const auto& [bound, ab] : order) {
    if (bound >= best) break;
    const Element& ea = g.elements[ab.first];
    const Element& eb = g.elements[ab.second];
    if (ea.type == Element::Type::convex && eb.type == Element::Type::convex) {
      Vec3 axis = centres[ab.second] - ea.centre;
      if (axis.norm() > 0 && axis_gap(ea, eb, pose, axis.normalized()) >= best) continue;
    }
    try {
      // Contact first: BVH-BVH distance on overlapping meshes explores every overlapping pair
      // of boxes, and a planner asks "in collision?" before "how far?".
      if (bound <= 0) {
        fcl::CollisionRequest<double> request(1, false, 1, false, true, fcl::GST_LIBCCD);
        fcl::CollisionResult<double> result;
        if (fcl::collide(ea.geometry.get(), ea.pose, eb.geometry.get(), pose * eb.pose, request,
                         result) > 0) {
          best = 0;
          break;
        }
      }
      fcl::DistanceRequest<double> request(false, false, 0.0, 0.0, gjk_tolerance, fcl::GST_LIBCCD);
      fcl::DistanceResult<double> result;
      double d = fcl::distance(ea.geometry.get(), ea.pose, eb.geometry.get(), pose * eb.pose,
                               request, result);
      if (!std::isfinite(d) || d >= std::numeric_limits<double>::max() * 0.5) {
        error = true;
        return 0;
      }
      best = std::min(best, std::max(d, 0.0));
    } catch (const std::exception&) {
      error = true;
      return 0;
    }
    if (best <= 0) break;
  }
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return best;
}

struct LinkWork {
  const Link* original = nullptr;
  const Link* converted = nullptr;  ///< null when missing
};

LinkCheck check_link(const LinkWork& work, const CheckOptions& options) {
  LinkCheck lc;
  lc.name = work.original->name;
  const auto& reference_elements = options.reference == CheckReference::visual
                                       ? work.original->visuals
                                       : work.original->collisions;
  LinkGeometry reference = build_link_geometry(reference_elements, false);
  lc.original = reference.summary;
  for (const std::string& n : reference.notes) lc.notes.push_back("original " + n);
  if (reference.empty) {
    lc.status = "no geometry";
    return lc;
  }
  lc.size = reference.box.diagonal();
  if (!work.converted) {
    lc.status = "missing";
    lc.violations = 1;
    return lc;
  }
  LinkGeometry converted = build_link_geometry(work.converted->collisions, true);
  lc.converted = converted.summary;
  for (const std::string& n : converted.notes) lc.notes.push_back("converted " + n);
  if (converted.empty) {
    lc.status = "empty";
    lc.violations = 1;
    return lc;
  }
  if (!(lc.size > 0)) {
    lc.notes.push_back("reference geometry has zero size, no probes");
    return lc;
  }

  double diag = lc.size, tolerance = options.tolerance * diag;
  double gjk_tolerance = 1e-12 * diag;
  Box region = reference.box;
  region.min -= Vec3::Constant(options.margin * diag);
  region.max += Vec3::Constant(options.margin * diag);
  std::mt19937_64 rng(mix(options.seed ^ fnv1a(lc.name)));
  double sum_lost = 0, t_original = 0, t_converted = 0;
  for (std::size_t i = 0; i < options.probes; ++i) {
    Probe probe = make_probe(rng, reference, region, diag, options);
    // Alternate which side goes first: the second query of a probe runs on warmer caches.
    Outcome o, c;
    if (i % 2) {
      c = evaluate(converted, probe, gjk_tolerance);
      o = evaluate(reference, probe, gjk_tolerance);
    } else {
      o = evaluate(reference, probe, gjk_tolerance);
      c = evaluate(converted, probe, gjk_tolerance);
    }
    ++lc.probes;
    if (o.error || c.error) {
      ++lc.query_errors;
      continue;
    }
    if (o.touched) {
      ++lc.touching;
      if (!c.touched && c.distance > tolerance) {
        ++lc.contact_violations;
        lc.worst_violation = std::max(lc.worst_violation, c.distance);
      }
    } else if (!c.touched) {
      ++lc.separated;
      double lost = o.distance - c.distance;
      if (-lost > tolerance) {
        ++lc.distance_violations;
        lc.worst_violation = std::max(lc.worst_violation, -lost);
      }
      lc.max_lost = lc.separated == 1 ? lost : std::max(lc.max_lost, lost);
      sum_lost += lost;
      // Timed twice, the second time in the other order, keeping the faster: on a shared machine
      // a query that was preempted would otherwise dominate the mean.
      Outcome o2, c2;
      if (i % 2) {
        o2 = evaluate(reference, probe, gjk_tolerance, false);
        c2 = evaluate(converted, probe, gjk_tolerance, false);
      } else {
        c2 = evaluate(converted, probe, gjk_tolerance, false);
        o2 = evaluate(reference, probe, gjk_tolerance, false);
      }
      t_original += std::min(o.seconds, o2.seconds);
      t_converted += std::min(c.seconds, c2.seconds);
    }
  }
  // Link against link: a copy at a random pose near the original, timed both ways. The
  // converted pair can only be nearer than the original pair if it holds the original.
  std::mt19937_64 pair_rng(mix(options.seed ^ fnv1a(lc.name) ^ 0x7061697273ull));
  double pair_original = 0, pair_converted = 0;
  for (std::size_t i = 0; i < options.pairs; ++i) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = random_rotation(pair_rng);
    Vec3 centre = 0.5 * (reference.box.min + reference.box.max);
    Vec3 direction = random_rotation(pair_rng).col(0);
    double reach = diag * (0.6 + 0.8 * uniform(pair_rng));
    pose.translation() = centre + reach * direction - pose.linear() * centre;
    bool error = false;
    double to1 = 0, to2 = 0, tc1 = 0, tc2 = 0;
    double o = pair_distance(reference, pose, gjk_tolerance, to1, error);
    double c = pair_distance(converted, pose, gjk_tolerance, tc1, error);
    pair_distance(converted, pose, gjk_tolerance, tc2, error);
    pair_distance(reference, pose, gjk_tolerance, to2, error);
    if (error) {
      ++lc.query_errors;
      continue;
    }
    if (!(o > 0) || !(c > 0)) continue;
    ++lc.pairs;
    if (c - o > tolerance) {
      ++lc.pair_violations;
      lc.worst_violation = std::max(lc.worst_violation, c - o);
    }
    pair_original += std::min(to1, to2);
    pair_converted += std::min(tc1, tc2);
  }
  if (lc.pairs) {
    lc.pair_t_original = pair_original / double(lc.pairs);
    lc.pair_t_converted = pair_converted / double(lc.pairs);
    lc.pair_speedup = pair_converted > 0 ? pair_original / pair_converted : 0;
  }
  lc.violations = lc.contact_violations + lc.distance_violations + lc.pair_violations;
  if (lc.violations) lc.status = "violation";
  if (lc.separated) {
    lc.mean_lost = sum_lost / double(lc.separated);
    lc.t_original = t_original / double(lc.separated);
    lc.t_converted = t_converted / double(lc.separated);
    lc.speedup = lc.t_converted > 0 ? lc.t_original / lc.t_converted : 0;
  }
  return lc;
}

// A report of another robot (or of an older conversion with other link names) would match no
// link, compare nothing and let the check pass as if every bound held: that is an error, named
// after the report, before any probing.
void require_bound_match(const std::vector<std::pair<std::string, double>>& bounds,
                         const Robot& original, const std::string& report) {
  std::map<std::string, bool> links;
  for (const Link& link : original.links) links[link.name] = true;
  for (const auto& entry : bounds)
    if (links.count(entry.first)) return;
  std::string names;
  for (std::size_t i = 0; i < bounds.size() && i < 3; ++i)
    names += (i ? ", '" : "'") + bounds[i].first + "'";
  if (bounds.size() > 3) names += ", ...";
  throw Error(report, "none of the report's " + std::to_string(bounds.size()) + " link bounds (" +
                          names + ") names a link of " + original.path +
                          ": nothing would be compared; pass the report `safehull urdf --report` "
                          "wrote for this robot");
}

}  // namespace

CheckReport check_robot(const std::string& original_urdf, const std::string& converted_urdf,
                        const CheckOptions& options) {
  ResolveOptions resolve;
  resolve.package_paths = options.package_paths;
  resolve.use_environment = options.use_environment;
  // Only the elements checked must resolve: the original's reference elements and the
  // converted collisions. The rest may point at files that were never shipped (stale visuals are
  // common) or at packages that do not resolve from where the conversion was written.
  Robot original = read_robot(original_urdf, resolve, true);
  Robot converted = read_robot(converted_urdf, resolve, true);
  auto require = [](const Robot& robot, bool visual) {
    for (const Link& link : robot.links)
      for (const GeometryElement& e : visual ? link.visuals : link.collisions)
        if (e.geometry.kind == Geometry::Kind::mesh && e.geometry.path.empty())
          throw Error(robot.path, "link '" + link.name + "': " + (visual ? "visual" : "collision") +
                                      " mesh '" + e.geometry.filename + "' not found");
  };
  require(original, options.reference == CheckReference::visual);
  require(converted, false);
  std::vector<std::pair<std::string, double>> bounds;
  if (!options.bound_report.empty()) {
    bounds = read_bound_report(options.bound_report);
    require_bound_match(bounds, original, options.bound_report);
  }

  CheckReport report;
  report.original = original_urdf;
  report.converted = converted_urdf;
  report.reference = options.reference;
  std::map<std::string, const Link*> by_name;
  for (const Link& link : converted.links) by_name.emplace(link.name, &link);
  std::map<std::string, bool> in_original;
  std::vector<LinkWork> work;
  for (const Link& link : original.links) {
    if (in_original.count(link.name)) continue;  // a duplicate name is the parser's business
    in_original[link.name] = true;
    auto it = by_name.find(link.name);
    work.push_back({&link, it == by_name.end() ? nullptr : it->second});
  }
  for (const Link& link : converted.links)
    if (!in_original.count(link.name)) report.extra_links.push_back(link.name);

  // Links in parallel; each link's probes come from its own seeded generator, so the results do
  // not depend on the thread count or the order the threads finish in.
  std::vector<LinkCheck> results(work.size());
  std::vector<std::exception_ptr> errors(work.size());
  std::atomic<std::size_t> next{0};
  std::mutex progress_lock;
  std::size_t done = 0;
  auto worker = [&] {
    for (std::size_t i; (i = next++) < work.size();) {
      try {
        results[i] = check_link(work[i], options);
      } catch (...) {
        errors[i] = std::current_exception();
      }
      if (options.progress) {
        std::lock_guard<std::mutex> lock(progress_lock);
        options.progress(++done, work.size());
      }
    }
  };
  unsigned jobs = options.jobs ? options.jobs : std::max(1u, std::thread::hardware_concurrency());
  jobs = unsigned(std::min<std::size_t>(jobs, std::max<std::size_t>(work.size(), 1)));
  std::vector<std::thread> threads;
  for (unsigned t = 1; t < jobs; ++t) threads.emplace_back(worker);
  worker();
  for (std::thread& t : threads) t.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);

  double t_original = 0, t_converted = 0, pair_original = 0, pair_converted = 0;
  std::size_t separated = 0, pairs = 0;
  for (LinkCheck& lc : results) {
    for (const auto& [name, bound] : bounds)
      if (name == lc.name) {
        lc.has_bound = true;
        lc.bound = bound;
        lc.within_bound = lc.max_lost <= bound + options.tolerance * lc.size;
        if (!lc.within_bound) ++report.links_over_bound;
      }
    report.probes += lc.probes;
    report.violations += lc.violations;
    report.query_errors += lc.query_errors;
    if (lc.separated) report.max_lost = std::max(report.max_lost, lc.max_lost);
    t_original += lc.t_original * double(lc.separated);
    t_converted += lc.t_converted * double(lc.separated);
    separated += lc.separated;
    pair_original += lc.pair_t_original * double(lc.pairs);
    pair_converted += lc.pair_t_converted * double(lc.pairs);
    pairs += lc.pairs;
  }
  if (separated) {
    report.t_original = t_original / double(separated);
    report.t_converted = t_converted / double(separated);
    report.speedup = t_converted > 0 ? t_original / t_converted : 0;
  }
  if (pairs) {
    report.pair_t_original = pair_original / double(pairs);
    report.pair_t_converted = pair_converted / double(pairs);
    report.pair_speedup = pair_converted > 0 ? pair_original / pair_converted : 0;
  }
  report.links = std::move(results);
  return report;
}

}  // namespace safehull
