// Base: a foot plate with a bolt circle, a filleted column, and a bored top
// flange (centre bore plus a bolt circle of blind tapped holes) on which the
// shoulder turns. Link frame: z = 0 on the floor, joint 1 at z = 80.
include <common.scad>

module profile() {
  // Half cross-section (x = radius), revolved about z: outer edges rounded
  // with 2 mm (inner offset pair), the foot-column and column-flange corners
  // filleted with 8 mm (outer offset pair).
  offset(r = -8, $fn = FN_FILLET) offset(delta = 8)
  offset(r = 2, $fn = FN_FILLET) offset(delta = -2) union() {
    translate([0, 0]) square([80, 14]);
    translate([0, 0]) square([60, 72]);
    translate([0, 64]) square([70, 16]);
  }
  square([50, 80]); // keep the axis side square (the bore is cut later)
}

difference() {
  rotate_extrude($fn = FN) profile();
  zbore(22, 0, 80, 2);                                   // cable bore
  for (i = [0:7]) rotate([0, 0, 22.5 + i * 45])          // foot bolt circle
    translate([71, 0, 0]) zbore(4.5, 0, 14, 1);
  for (i = [0:5]) rotate([0, 0, i * 60])                 // flange bolt circle
    translate([48, 0, 80]) zhole(2.5, 12, 0.5);          // M6 tapped
  for (i = [0:1]) rotate([0, 0, 30 + i * 180])           // dowel holes
    translate([36, 0, 80]) zhole(2, 8, 0.3);
}
