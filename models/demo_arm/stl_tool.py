#!/usr/bin/env python3
"""Post-processing for the demo arm's meshes (standard library only).

  stl_tool.py convert IN.stl OUT.stl NAME   OpenSCAD's ASCII STL (mm) -> binary STL (m)
  stl_tool.py check FILE.stl...             closed, manifold, outward, no degenerate faces
  stl_tool.py urdf TEMPLATE OUT.urdf        fill the template's @INERTIAL ...@ lines

The output depends only on the set of triangles, so generate.sh is deterministic.
"""
import struct
import sys

SCALE = 0.001  # OpenSCAD sources are in millimetres, URDF wants metres


def read_ascii(path):
    tris, cur = [], []
    with open(path) as f:
        for line in f:
            w = line.split()
            if w and w[0] == "vertex":
                cur.append(tuple(float(v) for v in w[1:4]))
                if len(cur) == 3:
                    tris.append(cur)
                    cur = []
    return tris


def read_binary(path):
    data = open(path, "rb").read()
    n = struct.unpack_from("<I", data, 80)[0]
    if len(data) != 84 + 50 * n:
        sys.exit(f"{path}: not a binary STL")
    tris = []
    for i in range(n):
        v = struct.unpack_from("<9f", data, 84 + 50 * i + 12)
        tris.append([v[0:3], v[3:6], v[6:9]])
    return tris


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def convert(src, dst, name):
    tris = [[tuple(f32(c * SCALE) for c in p) for p in t] for t in read_ascii(src)]
    # OpenSCAD (CGAL) writes the same triangles in a different order from run
    # to run: start each triangle at its smallest vertex (keeping the
    # orientation) and sort them, so the file depends only on the solid.
    tris = [t[t.index(min(t)):] + t[:t.index(min(t))] for t in tris]
    tris.sort()
    # The header must not start with "solid": readers would take it for ASCII.
    header = f"binary STL, safehull demo_arm {name}, metres, CC0".encode()[:80].ljust(80, b" ")
    out = [header, struct.pack("<I", len(tris))]
    for v in tris:
        n = cross(sub(v[1], v[0]), sub(v[2], v[0]))
        ln = (n[0] ** 2 + n[1] ** 2 + n[2] ** 2) ** 0.5 or 1.0
        out.append(struct.pack("<12fH", *(c / ln for c in n), *v[0], *v[1], *v[2], 0))
    with open(dst, "wb") as f:
        f.write(b"".join(out))


def check(path):
    tris = read_binary(path)
    index, faces = {}, []
    for t in tris:  # weld bit-identical vertices
        faces.append(tuple(index.setdefault(p, len(index)) for p in t))
    problems = []
    directed = {}
    for fi, (a, b, c) in enumerate(faces):
        if a == b or b == c or a == c:
            problems.append(f"face {fi} repeats a vertex")
        for e in ((a, b), (b, c), (c, a)):
            directed[e] = directed.get(e, 0) + 1
    for (a, b), k in directed.items():
        if k != 1:
            problems.append(f"directed edge {a}-{b} used {k} times")
        elif directed.get((b, a), 0) != 1:
            problems.append(f"edge {a}-{b} has no opposite half-edge")
    # Manifold vertices: the faces around each vertex form one single fan.
    nxt = {}
    for a, b, c in faces:
        for u, v, w in ((a, b, c), (b, c, a), (c, a, b)):
            nxt.setdefault(u, {})[v] = w
    for u, ring in nxt.items():
        start = next(iter(ring))
        v, steps = start, 0
        while True:
            v = ring.get(v)
            steps += 1
            if v is None or v == start or steps > len(ring):
                break
        if v != start or steps != len(ring):
            problems.append(f"vertex {u} is not manifold")
    verts = list(index)
    area_min = min(
        (sum(x * x for x in cross(sub(verts[b], verts[a]), sub(verts[c], verts[a]))) ** 0.5 / 2
         for a, b, c in faces), default=0.0)
    if area_min <= 0:
        problems.append("zero-area face")
    vol = mass_properties(tris)[0]
    if vol <= 0:
        problems.append(f"volume {vol} is not positive (inside out?)")
    shells = count_shells(faces)
    euler = len(verts) - len(directed) // 2 + len(faces)
    status = "OK" if not problems else "FAIL"
    print(f"{path}: {status} {len(faces)} triangles, {len(verts)} vertices, {shells} shell(s), "
          f"genus {(2 * shells - euler) // 2}, volume {vol * 1e6:.2f} cm^3, smallest face {area_min:.3g} m^2")
    for p in problems[:10]:
        print("  " + p)
    return not problems


def count_shells(faces):
    parent = {}

    def find(x):
        while parent.setdefault(x, x) != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b, c in faces:
        parent[find(b)] = find(a)
        parent[find(c)] = find(a)
    return len({find(a) for a, _, _ in faces})


def mass_properties(tris):
    """Volume, centroid and second moments of the enclosed solid (divergence theorem)."""
    s = [0.0] * 10  # 1, x, y, z, x2, y2, z2, xy, yz, zx
    for t in tris:
        (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = t
        d = cross(sub(t[1], t[0]), sub(t[2], t[0]))

        def sums(w0, w1, w2):
            f1 = w0 + w1 + w2
            f2 = w0 * w0 + w1 * (w0 + w1) + w2 * f1
            f3 = w0 * w0 * w0 + w1 * (w0 * w0 + w0 * w1 + w1 * w1) + w2 * f2
            g0 = f2 + w0 * (f1 + w0)
            g1 = f2 + w1 * (f1 + w1)
            g2 = f2 + w2 * (f1 + w2)
            return f1, f2, f3, g0, g1, g2

        fx, f2x, f3x, g0x, g1x, g2x = sums(x0, x1, x2)
        fy, f2y, f3y, g0y, g1y, g2y = sums(y0, y1, y2)
        fz, f2z, f3z, g0z, g1z, g2z = sums(z0, z1, z2)
        s[0] += d[0] * fx
        s[1] += d[0] * f2x
        s[2] += d[1] * f2y
        s[3] += d[2] * f2z
        s[4] += d[0] * f3x
        s[5] += d[1] * f3y
        s[6] += d[2] * f3z
        s[7] += d[0] * (y0 * g0x + y1 * g1x + y2 * g2x)
        s[8] += d[1] * (z0 * g0y + z1 * g1y + z2 * g2y)
        s[9] += d[2] * (x0 * g0z + x1 * g1z + x2 * g2z)
    k = [1 / 6, 1 / 24, 1 / 24, 1 / 24, 1 / 60, 1 / 60, 1 / 60, 1 / 120, 1 / 120, 1 / 120]
    s = [a * b for a, b in zip(s, k)]
    vol = s[0]
    if vol == 0:
        return 0.0, (0, 0, 0), (0,) * 6
    c = (s[1] / vol, s[2] / vol, s[3] / vol)
    ixx = s[5] + s[6] - vol * (c[1] ** 2 + c[2] ** 2)
    iyy = s[4] + s[6] - vol * (c[2] ** 2 + c[0] ** 2)
    izz = s[4] + s[5] - vol * (c[0] ** 2 + c[1] ** 2)
    ixy = -(s[7] - vol * c[0] * c[1])
    iyz = -(s[8] - vol * c[1] * c[2])
    ixz = -(s[9] - vol * c[2] * c[0])
    return vol, c, (ixx, ixy, ixz, iyy, iyz, izz)


def box_properties(sx, sy, sz, center):
    vol = sx * sy * sz
    return vol, center, (vol * (sy * sy + sz * sz) / 12, 0.0, 0.0,
                         vol * (sx * sx + sz * sz) / 12, 0.0, vol * (sx * sx + sy * sy) / 12)


def combine(parts):
    """Mass, centre and inertia tensor about the centre of (mass, centre, tensor) parts."""
    m = sum(p[0] for p in parts)
    c = tuple(sum(p[0] * p[1][k] for p in parts) / m for k in range(3))
    t = [0.0] * 6
    for pm, pc, (ixx, ixy, ixz, iyy, iyz, izz) in parts:
        d = sub(pc, c)  # parallel axis theorem
        t[0] += ixx + pm * (d[1] ** 2 + d[2] ** 2)
        t[1] += ixy - pm * d[0] * d[1]
        t[2] += ixz - pm * d[0] * d[2]
        t[3] += iyy + pm * (d[0] ** 2 + d[2] ** 2)
        t[4] += iyz - pm * d[1] * d[2]
        t[5] += izz + pm * (d[0] ** 2 + d[1] ** 2)
    return m, c, t


def rotate(c, t, roll, pitch, yaw):
    """Centre and inertia tensor of a body turned by URDF rpy (R = Rz Ry Rx)."""
    import math
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    r = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
         [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
         [-sp, cp * sr, cp * cr]]
    ixx, ixy, ixz, iyy, iyz, izz = t
    m = [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
    rm = [[sum(r[a][k] * m[k][b] for k in range(3)) for b in range(3)] for a in range(3)]
    o = [[sum(rm[a][k] * r[b][k] for k in range(3)) for b in range(3)] for a in range(3)]
    c = tuple(sum(r[a][k] * c[k] for k in range(3)) for a in range(3))
    return c, (o[0][0], o[0][1], o[0][2], o[1][1], o[1][2], o[2][2])


def inertial_block(words, folder, indent):
    """@INERTIAL mesh.stl DENSITY [rpy R P Y] [box SX SY SZ X Y Z DENSITY]...@ -> <inertial>."""
    parts, i = [], 0
    while i < len(words):
        if words[i] == "box":
            sx, sy, sz, x, y, z, rho = (float(w) for w in words[i + 1:i + 8])
            vol, c, t = box_properties(sx, sy, sz, (x, y, z))
            i += 8
        else:
            vol, c, t = mass_properties(read_binary(folder + "/" + words[i]))
            rho = float(words[i + 1])
            i += 2
            if i < len(words) and words[i] == "rpy":  # the mesh's <origin rpy>
                c, t = rotate(c, t, *(float(w) for w in words[i + 1:i + 4]))
                i += 4
        parts.append((vol * rho, c, tuple(x * rho for x in t)))
    m, c, t = combine(parts)
    # Round to 4 significant digits; tiny off-diagonal terms from facet noise become 0.
    scale = max(abs(x) for x in t)
    t = [0.0 if abs(x) < 1e-6 * scale else x for x in t]
    c = [0.0 if abs(x) < 1e-9 else x for x in c]
    g = lambda x: f"{x:.4g}" if x != 0 else "0"
    p = " " * indent
    return (f'{p}<inertial>\n'
            f'{p}  <origin xyz="{g(c[0])} {g(c[1])} {g(c[2])}" rpy="0 0 0"/>\n'
            f'{p}  <mass value="{g(m)}"/>\n'
            f'{p}  <inertia ixx="{g(t[0])}" ixy="{g(t[1])}" ixz="{g(t[2])}" '
            f'iyy="{g(t[3])}" iyz="{g(t[4])}" izz="{g(t[5])}"/>\n'
            f'{p}</inertial>\n')


def fill_urdf(template, out):
    import os
    folder = os.path.dirname(os.path.abspath(template))  # mesh paths are relative to it
    lines = []
    for line in open(template):
        s = line.strip()
        if s.startswith("@INERTIAL") and s.endswith("@"):
            line = inertial_block(s[len("@INERTIAL"):-1].split(), folder, len(line) - len(line.lstrip()))
        lines.append(line)
    with open(out, "w") as f:
        f.write("".join(lines))


if __name__ == "__main__":
    cmd = sys.argv[1:2]
    if cmd == ["convert"] and len(sys.argv) == 5:
        convert(*sys.argv[2:5])
    elif cmd == ["check"]:
        sys.exit(0 if all([check(p) for p in sys.argv[2:]]) else 1)
    elif cmd == ["urdf"] and len(sys.argv) == 4:
        fill_urdf(sys.argv[2], sys.argv[3])
    else:
        sys.exit(__doc__)
