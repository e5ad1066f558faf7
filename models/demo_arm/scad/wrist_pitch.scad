// Wrist pitch: a boss with a pin bore between the wrist roll's cheeks, and a
// flared neck carrying the last roll joint. Link frame: joint 5 axis (y) at
// the origin; joint 6 (axis z) at z = 48.
include <common.scad>

TOP = 48;

module neck_profile() {
  offset(r = -4, $fn = FN_FILLET) offset(delta = 4)       // fillet under the flare
  offset(r = 1.5, $fn = FN_FILLET) offset(delta = -1.5)   // rounded outer edges
    polygon([[0, 0], [15, 0], [15, 36], [22, 38.5], [22, TOP], [0, TOP]]);
  square([8, TOP]);
}

difference() {
  union() {
    ycyl(20, 32, 2.5);
    rotate_extrude($fn = FN) neck_profile();
  }
  ybore(6, 32, 1);
  for (i = [0:3]) rotate([0, 0, i * 90]) translate([19, 0, TOP]) zhole(1.25, 6, 0.4); // M3 tapped
}
