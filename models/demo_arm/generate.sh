#!/bin/sh
# Regenerates every mesh of the demo arm from scad/*.scad and then
# demo_arm.urdf from demo_arm.urdf.in. Needs openscad (Debian `openscad`,
# made with 2021.01) and python3; deterministic: the same OpenSCAD version
# gives byte-identical files.
#   ./generate.sh            all parts
#   ./generate.sh finger     only the named parts (the URDF is always refilled)
set -eu
cd "$(dirname "$0")"

ALL="base_link shoulder_link upper_arm forearm wrist_roll wrist_pitch tool_flange gripper_palm finger"
PARTS=${*:-$ALL}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM
mkdir -p meshes

for part in $PARTS; do
  [ -f "scad/$part.scad" ] || { echo "generate.sh: no scad/$part.scad" >&2; exit 1; }
  echo "openscad: $part"
  if ! openscad -o "$tmp/$part.stl" "scad/$part.scad" >"$tmp/$part.log" 2>&1; then
    cat "$tmp/$part.log" >&2
    exit 1
  fi
  if grep -q -E "WARNING|ERROR" "$tmp/$part.log"; then
    grep -E "WARNING|ERROR" "$tmp/$part.log" >&2
    exit 1
  fi
  python3 stl_tool.py convert "$tmp/$part.stl" "meshes/$part.stl" "$part"
done

python3 stl_tool.py check meshes/*.stl
python3 stl_tool.py urdf demo_arm.urdf.in demo_arm.urdf
if command -v check_urdf >/dev/null 2>&1; then
  check_urdf demo_arm.urdf >"$tmp/check_urdf.log" || { cat "$tmp/check_urdf.log" >&2; exit 1; }
  echo "check_urdf: demo_arm.urdf OK"
fi
