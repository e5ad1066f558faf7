// Gripper palm: a rounded block with a T-slot along y in which the two
// fingers slide, a recess for the flange pilot, a cable bore and four
// counterbored bolt holes. Link frame: z = 0 on the tool flange's face; the
// fingers' joints lie on the top face z = 34.
include <common.scad>

H = 34;

difference() {
  rbox([60, 100, H], 4);
  translate([0, 0, -1]) cylinder(r = 16.5, h = 5.5, $fn = FN);    // pilot recess
  zbore(8, 0, 22, 0.8);                                           // cable bore
  translate([-8, -60, H - 6]) cube([16, 120, 10]);   // slot
  translate([-12, -60, H - 12]) cube([24, 120, 6]);  // undercut
  for (x = [-1, 1], y = [-1, 1]) translate([20 * x, 38 * y, 0]) {
    zbore(3.2, 0, H, 0.6);
    translate([0, 0, H - 5]) cylinder(r = 5.5, h = 10, $fn = FN_HOLE);          // counterbore
  }
}
