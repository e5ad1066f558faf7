// The distance bound a decomposition is reported with: how far a hull surface point can lie from
// the input as loaded (see certified_loss in decompose.hpp).
#include "safehull/decompose.hpp"
#include "safehull/distance.hpp"

namespace safehull {

// Only the hull surfaces count: a query from outside meets a hull's surface before its inside,
// so the distance it loses is at most the surfaces' largest distance from the input.
static Mesh hull_surfaces(const std::vector<ConvexHull>& hulls) {
  Mesh surfaces;
  for (const ConvexHull& hull : hulls) append_mesh(surfaces, hull.mesh);
  return surfaces;
}

double certified_loss(const std::vector<ConvexHull>& hulls, const RepairResult& repaired,
                      const Mesh& original) {
  if (repaired.report.components_wrapped == 0 && repaired.report.components_capped == 0) {
    // A closed input: its parts are its own surfaces, welded (within extra_distance), and a
    // hull point inside them is inside the input, so only the bulge beyond the solid counts.
    Mesh solid;
    for (const Mesh& part : repaired.parts) append_mesh(solid, part);
    return repaired.report.extra_distance + certified_bulge(hulls, solid);
  }
  // An open input has no inside: the thin shell (or cap) the hulls were built around is not the
  // input, so each hull point counts its distance to the input's triangles, shell thickness
  // included. Also far quicker than the bulge beyond the shell: proving a hull face inside a
  // shell that thin took pieces smaller than its thickness, while the distance to the input's
  // flat triangles is bounded exactly by interpolation over whole faces.
  return one_sided_distance(hull_surfaces(hulls), original).upper;
}

}  // namespace safehull
