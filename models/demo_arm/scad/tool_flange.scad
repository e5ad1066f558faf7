// Tool flange: a bored flange in the style of ISO 9409 (a disc with a centre
// bore, a bolt circle of six holes, a dowel hole and a centring pilot).
// Link frame: joint 6 axis (z) at the disc's bottom face; the pilot's top is
// at z = 14, the palm sits on the disc's top face z = 10.
include <common.scad>

module profile() {
  difference() {
    union() {
      offset(r = 1, $fn = FN_FILLET) offset(delta = -1) polygon([[0, 0], [36, 0], [36, 10], [0, 10]]);
      offset(r = 0.6, $fn = FN_FILLET) offset(delta = -0.6) polygon([[0, 8], [16, 8], [16, 14], [0, 14]]);
      square([10, 14]);
    }
    translate([-1, -1]) square([9, 16]); // centre bore
  }
}

difference() {
  rotate_extrude($fn = FN) profile();
  for (i = [0:5]) rotate([0, 0, 30 + i * 60]) translate([26, 0, 0]) zbore(3.2, 0, 10, 0.6);
  translate([21, 0, 10]) zhole(2, 6, 0.3); // dowel hole
}
