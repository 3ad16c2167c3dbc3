#!/usr/bin/env python3
"""Writes an ngdf asset's mesh.obj as a scanned or CAD file often comes: in millimetres, off
the origin, with a two-triangle sliver (a face and its reverse) glued on a surface edge and a
duplicate face. For checking the import and the trial on a mesh that went through
`ngdf object import` rather than the family generator.

    python as_scanned.py ASSET_DIR OUT.obj
"""
import sys

src, out = sys.argv[1], sys.argv[2]
verts, faces = [], []
for line in open(f"{src}/mesh.obj"):
    t = line.split()
    if t and t[0] == "v":
        verts.append([float(x) for x in t[1:4]])
    elif t and t[0] == "f":
        faces.append([int(x.split("/")[0]) for x in t[1:4]])
shift = [0.031, -0.012, 0.047]
verts = [[1000.0 * (v[k] + shift[k]) for k in range(3)] for v in verts]
a, b, _ = faces[0]
verts.append([1000.0 * shift[0], 1000.0 * shift[1], 1000.0 * (shift[2] + 0.4)])
x = len(verts)
faces += [[a, b, x], [a, x, b], faces[7]]
with open(out, "w") as fh:
    fh.write("# as scanned: millimetres, off-centre, a glued sliver and a duplicate face\n")
    for v in verts:
        fh.write("v %.4f %.4f %.4f\n" % tuple(v))
    for f in faces:
        fh.write("f %d %d %d\n" % tuple(f))
