// Wrist roll: a filleted drum turning about the forearm axis, with a fork
// for the wrist pitch joint. Link frame: joint 4 axis (z) at the drum's
// bottom face; joint 5 (axis y) at z = 62.
include <common.scad>

PIN_Z = 62;
GAP = 34;   // wrist pitch boss is 32 wide
CHEEK = 10;

difference() {
  union() {
    rdisc(24, 32, 3);
    translate([0, 0, 24]) rbox([44, GAP + 2 * CHEEK, 14], 3);
    translate([0, 0, PIN_Z]) ysym() cheek(GAP / 2, CHEEK, 22, 22, -PIN_Z + 24, -PIN_Z + 38, 3);
  }
  translate([0, 0, PIN_Z]) ybore(6, GAP + 2 * CHEEK, 1);
  mirror([0, 0, 1]) zhole(8, 14, 1);                          // cable bore (blind)
  for (i = [0:3]) rotate([0, 0, 45 + i * 90]) translate([16, 0, 0]) zbore(2.6, 0, 10, 0.6);
}
