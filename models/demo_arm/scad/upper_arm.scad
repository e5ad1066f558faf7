// Upper arm: a hollow box-section beam with three lightening windows in each
// side wall (the wall between them acts as ribs), a wide boss with a pin bore
// at each end. Link frame: joint 2 axis (y) at the origin, the beam along +z,
// joint 3 at z = 220.
include <common.scad>

L = 220;

module rrect(x, y, r) offset(r = r, $fn = FN_FILLET) square([x - 2 * r, y - 2 * r], center = true);

module stadium(len, wid) hull() for (s = [-1, 1])
  translate([0, s * (len - wid) / 2]) circle(wid / 2, $fn = FN_HOLE);

difference() {
  union() {
    ycyl(32, 48, 3);
    translate([0, 0, L]) ycyl(27, 40, 3);
    translate([0, 0, 10]) linear_extrude(L - 20) rrect(44, 36, 6);
    // tapered transitions from each boss into the beam (cast-in fillets)
    hull() {
      ycyl(32, 36, 3);
      translate([0, 0, 56]) linear_extrude(1) rrect(44, 36, 6);
    }
    hull() {
      translate([0, 0, L]) ycyl(27, 36, 3);
      translate([0, 0, L - 50]) linear_extrude(1) rrect(44, 36, 6);
    }
  }
  ybore(10, 48, 1.5);
  translate([0, 0, L]) ybore(8, 40, 1.5);
  translate([0, 0, 36]) linear_extrude(L - 72) rrect(34, 26, 3);  // the hollow
  for (z = [64, 110, 156]) translate([0, 0, z]) rotate([90, 0, 0])  // windows
    linear_extrude(60, center = true) stadium(36, 20);
}
