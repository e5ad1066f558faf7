// Gripper finger: a T-shaped slider for the palm's slot and a tapered
// finger whose gripping face (the plane y = 0, facing -y) carries
// serrations; a window lightens it. Both fingers use this mesh, the right
// one turned half a turn about z. Link frame: on the palm's top face, at the
// gripping face.
include <common.scad>

LIFT = 0.5; // the finger clears the palm's top face; only the slider is in the slot

difference() {
  union() {
    hull() {
      translate([0, 7, LIFT]) rbox([22, 14, 22], 3);
      translate([0, 4.5, 78]) ycyl(8, 9, 2.5);
    }
    translate([0, 9, -7]) rbox([15, 18, 8], 1);     // slider stem
    translate([0, 9, -11.5]) rbox([23, 18, 5], 1);  // slider foot
  }
  translate([0, 0, 26]) rotate([90, 0, 0])           // lightening window
    linear_extrude(40, center = true) hull() for (z = [-5, 5]) translate([0, z]) circle(5, $fn = FN_HOLE);
  for (z = [42:4:74]) translate([0, 0, z]) rotate([0, 90, 0])  // serrations
    linear_extrude(40, center = true) polygon([[-1.5, -1], [1.5, -1], [0, 1.2]]);
}
