#!/usr/bin/python3
"""Writes the OpenVDB test fixtures in tests/references/vdb/ with OpenVDB's own writer.

Needs Debian's python3-openvdb (OpenVDB 10, for the system /usr/bin/python3):
    apt-get install python3-openvdb
    /usr/bin/python3 tools/vdb/make_fixtures.py
The fixtures are committed; scripts/test does not run this.

Each readable fixture but the blob (whose copy is blob.npy) has an `.expected.npy` beside it: the grid densified by OpenVDB itself
(`copyToArray` over `evalActiveVoxelBoundingBox`, so inactive voxels and tiles read as their
stored value, as OpenVDB's samplers read them), transposed to [z][y][x], and `fixtures.json`
gives the world box each one should fill (voxel i of n centred at min + (i + 0.5)/n*(max-min)).
"""
import json
import os

import numpy as np
import pyopenvdb as vdb

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
OUT = os.path.join(ROOT, "tests", "references", "vdb")
os.makedirs(OUT, exist_ok=True)
meta = {}


def dense(grid):
    """OpenVDB's own densification over the active bounding box, as [z][y][x]."""
    lo, hi = grid.evalActiveVoxelBoundingBox()
    shape = tuple(h - l + 1 for l, h in zip(lo, hi))
    arr = np.zeros(shape, dtype=np.float32)
    grid.copyToArray(arr, ijk=lo)
    return lo, hi, np.ascontiguousarray(arr.transpose(2, 1, 0))


def save(name, grid, note, expected=True):
    path = os.path.join(OUT, name + ".vdb")
    vdb.write(path, grids=[grid])
    lo, hi, arr = dense(grid)
    if expected:
        np.save(os.path.join(OUT, name + ".expected.npy"), arr)
    vs = grid.transform.voxelSize()
    c0 = grid.transform.indexToWorld(lo)
    c1 = grid.transform.indexToWorld(hi)
    meta[name] = {
        "note": note,
        "index_min": list(lo),
        "index_max": list(hi),
        "voxel_size": list(vs),
        "world_min": [c0[i] - 0.5 * vs[i] for i in range(3)],
        "world_max": [c1[i] + 0.5 * vs[i] for i in range(3)],
        "shape_zyx": list(arr.shape),
        "saved_as_half": bool(grid.saveFloatAsHalf),
    }


# 1. The validation blob (tests/references/validation/blob.npy, 48x32x48 over a 1200x800x1200 m
#    box, 25 m voxels): every voxel active, so the active box is the whole array and the grid
#    must load as exactly the same data in exactly the same box.
blob = np.load(os.path.join(ROOT, "tests", "references", "validation", "blob.npy"))
nz, ny, nx = blob.shape
g = vdb.FloatGrid()
g.name = "density"
g.gridClass = vdb.GridClass.FOG_VOLUME
t = vdb.createLinearTransform(voxelSize=25.0)
t.translate((-600.0 + 12.5, 400.0 + 12.5, -600.0 + 12.5))
g.transform = t
acc = g.getAccessor()
for z in range(nz):
    for y in range(ny):
        for x in range(nx):
            acc.setValueOn((x, y, z), float(blob[z, y, x]))
lo, hi, arr = dense(g)
assert np.array_equal(arr, blob), "OpenVDB's copy of the blob differs from blob.npy"
# Its dense copy is blob.npy itself.
save("blob", g, "the validation blob, every voxel active, 25 m voxels", expected=False)

# 2. Sparse: active tiles (whole 8^3 leaves filled as tiles of the level-4 nodes), single
#    voxels elsewhere, an inactive tile region with the background value, and one inactive
#    voxel with a value of its own.
g = vdb.FloatGrid(0.0)
g.name = "density"
g.gridClass = vdb.GridClass.FOG_VOLUME
g.fill((0, 0, 0), (15, 15, 15), 0.5, active=True)
g.fill((16, 0, 0), (31, 7, 7), 0.0, active=False)
acc = g.getAccessor()
acc.setValueOn((37, 3, 11), 0.8)
acc.setValueOn((20, 18, 2), 1.25)
acc.setValueOff((5, 17, 4), 0.25)
save("sparse", g, "active tiles, single voxels, an inactive tile region and an inactive voxel")

# 3. A non-unit voxel size, an offset and negative indices, saved as half floats.
g = vdb.FloatGrid(0.0)
g.name = "smoke"
g.gridClass = vdb.GridClass.FOG_VOLUME
t = vdb.createLinearTransform(voxelSize=0.5)
t.translate((100.0, -20.0, 7.25))
g.transform = t
acc = g.getAccessor()
rng = np.random.default_rng(7)
for i in range(-6, 5):
    for j in range(-3, 9):
        for k in range(-10, -1):
            r = ((i + 0.5) ** 2 + (j - 3.0) ** 2 + (k + 5.5) ** 2) ** 0.5
            if r < 6.0:
                acc.setValueOn((i, j, k), float(np.float16((6.0 - r) / 6.0 + 0.01 * rng.random())))
g.saveFloatAsHalf = True
save("offset_half", g, "0.5 voxels, translated, negative indices, saved as half floats")

# 4. Bad files: a truncated copy of the blob, a level set (the wrong grid class) and a vector
#    grid (the wrong value type).
with open(os.path.join(OUT, "blob.vdb"), "rb") as f:
    data = f.read()
with open(os.path.join(OUT, "truncated.vdb"), "wb") as f:
    f.write(data[: len(data) // 2])
ls = vdb.createLevelSetSphere(radius=3.0, center=(0, 0, 0), voxelSize=1.0, halfWidth=1.5)
ls.name = "surface"
vdb.write(os.path.join(OUT, "levelset.vdb"), grids=[ls])
v = vdb.Vec3SGrid()
v.name = "velocity"
v.getAccessor().setValueOn((1, 2, 3), (1.0, 0.0, 0.0))
vdb.write(os.path.join(OUT, "vector.vdb"), grids=[v])

with open(os.path.join(OUT, "fixtures.json"), "w") as f:
    json.dump(meta, f, indent=2)
    f.write("\n")
print(json.dumps(meta, indent=2))
