// Shared building blocks for the safehull demo arm. Units: millimetres
// (generate.sh scales to metres). Every part is modelled in its URDF link
// frame: the origin lies on the axis of the joint that drives the link.

// Facet resolution: high on purpose, the demo must look like dense CAD output.
FN = 128;      // large circles (bodies, flanges)
FN_FILLET = 32; // small fillet arcs
FN_HOLE = 48;  // bolt holes and pin bores

// Disc of radius r, z in [0, h], both rim edges filleted with radius f.
module rdisc(r, h, f) {
  rotate_extrude($fn = FN) hull() {
    square([r - f, h]);
    translate([r - f, f]) circle(f, $fn = FN_FILLET);
    translate([r - f, h - f]) circle(f, $fn = FN_FILLET);
  }
}

// Box centred in x and y, z in [0, s.z], every edge rounded with radius f.
module rbox(s, f) {
  hull() for (x = [-1, 1], y = [-1, 1], z = [0, 1])
    translate([x * (s[0] / 2 - f), y * (s[1] / 2 - f), f + z * (s[2] - 2 * f)])
      sphere(f, $fn = FN_FILLET);
}

// Cylinder along y, centred at the origin, width w, rims filleted with f.
module ycyl(r, w, f) {
  rotate([-90, 0, 0]) translate([0, 0, -w / 2]) rdisc(r, w, f);
}

// Through bore along y with 45-degree chamfers of size c at both ends;
// w is the width of the material it passes through.
module ybore(r, w, c) {
  rotate([-90, 0, 0]) {
    translate([0, 0, -w / 2 - 1]) cylinder(r = r, h = w + 2, $fn = FN_HOLE);
    translate([0, 0, w / 2 - c]) cylinder(r1 = r, r2 = r + c + 1, h = c + 1, $fn = FN_HOLE);
    translate([0, 0, -w / 2 - 1]) cylinder(r1 = r + c + 1, r2 = r, h = c + 1, $fn = FN_HOLE);
  }
}

// Through bore along z from z0 to z1 with a chamfer c at both ends.
module zbore(r, z0, z1, c) {
  translate([0, 0, z0 - 1]) cylinder(r = r, h = z1 - z0 + 2, $fn = FN_HOLE);
  translate([0, 0, z1 - c]) cylinder(r1 = r, r2 = r + c + 1, h = c + 1, $fn = FN_HOLE);
  translate([0, 0, z0 - 1]) cylinder(r1 = r + c + 1, r2 = r, h = c + 1, $fn = FN_HOLE);
}

// One cheek of a clevis: a plate in the xz-plane, y in [y0, y0 + t], running
// from a rounded base block (z in [zb0, zb1], x in [-a, a]) up to a boss of
// radius rp around the pin at the origin. Edges rounded with f.
module cheek(y0, t, rp, a, zb0, zb1, f) {
  hull() {
    translate([0, y0 + t / 2, 0]) ycyl(rp, t, f);
    translate([0, y0 + t / 2, 0]) translate([0, 0, zb0]) rbox([2 * a, t, zb1 - zb0], f);
  }
}

// The children and their mirror image in the plane y = 0.
module ysym() {
  children();
  mirror([0, 1, 0]) children();
}

// Blind hole drilled from the face z = 0 down into -z: depth d to the end of
// the cylindrical part, a 118-degree drill point below it, a chamfer c at the
// mouth.
module zhole(r, d, c) {
  translate([0, 0, -d]) cylinder(r = r, h = d + 1, $fn = FN_HOLE);
  translate([0, 0, -d - r / tan(59)]) cylinder(r1 = 0, r2 = r, h = r / tan(59), $fn = FN_HOLE);
  translate([0, 0, -c]) cylinder(r1 = r, r2 = r + c + 1, h = c + 1, $fn = FN_HOLE);
}
