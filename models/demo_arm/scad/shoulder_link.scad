// Shoulder turret: a filleted drum with a cable bore, carrying a clevis
// (U-shaped yoke of two cheeks) whose pin bore is joint 2 (axis y).
// Link frame: joint 1 axis (z) at the drum's bottom face; joint 2 at z = 100.
include <common.scad>

PIN_Z = 100;
GAP = 50;   // clear width between the cheeks (upper arm boss is 48)
CHEEK = 18; // cheek thickness

difference() {
  union() {
    rdisc(62, 34, 4);
    translate([0, 0, PIN_Z]) ysym() cheek(GAP / 2, CHEEK, 36, 42, -PIN_Z + 20, -PIN_Z + 40, 4);
  }
  mirror([0, 0, 1]) zhole(14, 20, 1.5);                    // cable bore (blind)
  translate([0, 0, PIN_Z]) ybore(10, GAP + 2 * CHEEK, 1.5); // pin bore
  for (s = [-1, 1]) translate([0, s * (GAP / 2 + CHEEK - 3 + 5), PIN_Z])
    rotate([90, 0, 0]) cylinder(r = 17, h = 10, center = true, $fn = FN); // bearing seats
  for (i = [0:5]) rotate([0, 0, i * 60])                   // bolts into the base flange
    translate([48, 0, 0]) zbore(3.2, 0, 12, 0.8);
}
