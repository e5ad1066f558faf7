// Forearm: a clevis (fork) around the upper arm's distal boss, a bridge, and
// a tapered hollow tube closed by an end cap with a cable bore.
// Link frame: joint 3 axis (y) at the origin, the tube along +z, joint 4 at
// z = 222 (the end face).
include <common.scad>

GAP = 42;   // upper arm distal boss is 40 wide
CHEEK = 14;
END = 222;

module tube_profile() {
  difference() {
    union() {
      offset(r = 3, $fn = FN_FILLET) offset(delta = -3)
        polygon([[0, 46], [26, 46], [26, 62], [21, 208], [21, END], [0, END]]);
      translate([0, 46]) square([10, END - 46]);
    }
    polygon([[-1, 58], [20.5, 62], [16, 206], [-1, 206]]); // the hollow
    translate([-1, 198]) square([9, END]);                 // cable bore
  }
}

difference() {
  union() {
    rotate_extrude($fn = FN) tube_profile();
    translate([0, 0, 34]) rbox([60, GAP + 2 * CHEEK, 20], 4);
    ysym() cheek(GAP / 2, CHEEK, 30, 30, 34, 50, 3);
  }
  ybore(8, GAP + 2 * CHEEK, 1.2);
  translate([0, 0, END]) zbore(8, -3, 0, 1);
}
