#!/usr/bin/env python3
"""Path-traced Mitsuba 3 reference images for the Cloudscape volumetric renderer.

What it renders
---------------
One heterogeneous "cumulus" density blob (``blob.npy``, generated
deterministically by this script) lit only by a white directional sun, with a
black background, seen from three cameras (``side_lit``, ``toward_sun``,
``from_below``).  Each scene is rendered twice:

* ``<scene>_single.exr``: exactly single scattering (``volpath`` with
  ``max_depth = 2``: camera ray -> one scattering event -> next-event
  estimation towards the sun, with the sun's transmittance estimated
  unbiasedly through the medium).
* ``<scene>_multi.exr``: full multiple scattering (``volpath`` with
  ``max_depth = -1``, Russian roulette from depth ``--rr-depth``).

Output: linear RGB float32 OpenEXR, 160x90, box pixel filter, plus
``scenes.json`` (scene definitions + measured spp / seconds / noise / mean
radiance) and ``blob.npy``, all in ``--out-dir``
(default ``tests/references/validation``).  The Rust validation test reads
``scenes.json``; the physical model below must match the Rust renderer.

Conventions (the same ones the Rust renderer uses)
--------------------------------------------------
* Right-handed world, +Y up, metres.
* Density grid: float32, C order, shape (nz, ny, nx) = (48, 32, 48), indexed
  ``[z][y][x]`` (x fastest), values in [0, 1].  Voxel ``i`` has its centre at
  ``min + (i + 0.5) / n * (max - min)``; lookups between voxel centres are
  trilinear, clamped to the edge voxel; the density is 0 outside the domain
  box ``[-600, 400, -600] .. [600, 1200, 600]`` (25 m voxels).  The outermost
  voxel layer is exactly 0, so the box faces are invisible.  Mitsuba's
  ``gridvolume`` (a ``dr.Texture``) uses exactly this voxel-centre convention
  on the unit cube, which this script checks at start-up
  (``check_gridvolume_convention``), so ``to_world`` simply maps [0,1]^3 onto
  the domain box.
* Extinction ``sigma_t(p) = density(p) * sigma_t_scale`` [1/m], scattering
  ``albedo * sigma_t``, absorption the rest; Henyey-Greenstein phase with
  ``g > 0`` = forward scattering (Mitsuba's ``hg`` convention).
* Sun: ``directional`` emitter, irradiance 1 (RGB 1,1,1) on a plane
  perpendicular to the light.  ``sun_dir`` in ``scenes.json`` points FROM the
  scene TOWARD the sun, so Mitsuba's ``direction = -normalize(sun_dir)``.
  No environment light (``ambient_radiance = 0``), no ground.
* Camera: perspective, vertical FOV ``fov`` in degrees,
  ``look_at(camera_pos, camera_target, up=+Y)``.  Image row 0 is the top;
  world directions to the camera's right appear on the right of the image.
  Mitsuba 3 already follows this (checked by ``--check-orientation``, which
  renders two small emissive spheres at +X and +Y for a camera looking down
  -Z), so no flip is applied.
* Noise: each image is the average of an even number of independent passes
  (different sampler seeds) split into two halves A and B of equal spp;
  ``noise = sum|A - B| / sum(A + B)`` over all pixels and channels.  For
  Gaussian per-pixel noise, E|A-B| = 2 sigma_half / sqrt(pi) and the saved
  average has sigma_half / sqrt(2), so this equals the expected relative L1
  error ``sum|avg - truth| / sum(truth)`` of the saved full-spp image (and
  0.71x the relative L1 error of either half).

Usage (from the repository root)::

    export DRJIT_LIBLLVM_PATH=/path/to/libLLVM.so.19.1   # for llvm_ad_rgb
    python3 tools/reference/make_references.py --variant llvm_ad_rgb

See tools/reference/README.md for installation notes and measured numbers.
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np

# ----------------------------------------------------------------------------
# Scene constants (written verbatim into scenes.json)
# ----------------------------------------------------------------------------

GRID_SHAPE = (48, 32, 48)  # (nz, ny, nx)
DOMAIN_MIN = (-600.0, 400.0, -600.0)
DOMAIN_MAX = (600.0, 1200.0, 600.0)
SIGMA_T_SCALE = 0.02
ALBEDO = 0.99
PHASE_G = 0.6
SUN_IRRADIANCE = 1.0
WIDTH, HEIGHT = 160, 90
NEAR_CLIP, FAR_CLIP = 1.0, 1.0e5

SCENES = [
    {
        "name": "side_lit",
        "camera_pos": [0.0, 800.0, 2400.0],
        "camera_target": [0.0, 800.0, 0.0],
        "fov": 22.0,
        "sun_dir": [1.0, 0.25, 0.0],
        "description": "Camera on +Z looking toward -Z, so the +X sun lights the image's right side, slightly from above.",
    },
    {
        "name": "toward_sun",
        "camera_pos": [0.0, 750.0, -2400.0],
        "camera_target": [0.0, 800.0, 0.0],
        "fov": 22.0,
        "sun_dir": [0.0, 0.25, 1.0],
        "description": "Sun behind the cloud, slightly above: forward-scattering silver lining.",
    },
    {
        "name": "from_below",
        "camera_pos": [-300.0, 0.0, -1500.0],
        "camera_target": [0.0, 700.0, 0.0],
        "fov": 32.0,
        "sun_dir": [0.3, 1.0, 0.2],
        "description": "Sun high above; the camera looks up at the shaded base.",
    },
]

# ----------------------------------------------------------------------------
# Density grid
# ----------------------------------------------------------------------------

# Ellipsoidal lobes: centre (x, y, z) and radii (rx, ry, rz), metres.
# Deliberately asymmetric in x (taller tower on +X, low wide lobe on -X).
LOBES = [
    ((-40.0, 760.0, 0.0), (330.0, 220.0, 280.0)),    # main body
    ((170.0, 900.0, 30.0), (200.0, 190.0, 190.0)),   # tower on the +X side
    ((110.0, 1010.0, -10.0), (120.0, 90.0, 120.0)),  # top puff (top ~1100 m)
    ((-180.0, 930.0, 20.0), (150.0, 120.0, 150.0)),  # lower turret on the -X side
    ((-330.0, 690.0, -50.0), (190.0, 150.0, 180.0)), # low lobe on the -X side
    ((-60.0, 850.0, -200.0), (160.0, 140.0, 120.0)), # puff facing -Z
    ((250.0, 720.0, 200.0), (190.0, 150.0, 170.0)),  # back lobe (+X, +Z)
    ((330.0, 760.0, -60.0), (140.0, 130.0, 140.0)),  # shoulder on the +X side
]
EDGE_WIDTH = 80.0  # metres over which the density falls from 1 to 0
BASE_Y = 550.0     # flat cloud base
BASE_WIDTH = 50.0  # softness of the base
NOISE_SEED = 12345
NOISE_AMPLITUDE = 45.0  # metres of displacement of the soft edge


def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _value_noise(points, cell, rng, box=(DOMAIN_MIN, DOMAIN_MAX)):
    """Deterministic trilinear value noise in [-1, 1] with lattice spacing `cell` (m)."""
    lo = np.array(box[0]) - cell
    hi = np.array(box[1]) + cell
    n = np.ceil((hi - lo) / cell).astype(int) + 2
    lattice = rng.uniform(-1.0, 1.0, size=tuple(n))  # indexed [x][y][z]
    u = (points - lo) / cell
    i0 = np.floor(u).astype(int)
    f = u - i0
    f = f * f * (3.0 - 2.0 * f)
    out = np.zeros(points.shape[:-1])
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = ((f[..., 0] if dx else 1 - f[..., 0])
                     * (f[..., 1] if dy else 1 - f[..., 1])
                     * (f[..., 2] if dz else 1 - f[..., 2]))
                out += w * lattice[i0[..., 0] + dx, i0[..., 1] + dy, i0[..., 2] + dz]
    return out


def make_density():
    """Return the (nz, ny, nx) float32 density grid (deterministic)."""
    nz, ny, nx = GRID_SHAPE
    lo, hi = np.array(DOMAIN_MIN), np.array(DOMAIN_MAX)
    xs = lo[0] + (np.arange(nx) + 0.5) / nx * (hi[0] - lo[0])
    ys = lo[1] + (np.arange(ny) + 0.5) / ny * (hi[1] - lo[1])
    zs = lo[2] + (np.arange(nz) + 0.5) / nz * (hi[2] - lo[2])
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")  # [z][y][x]
    P = np.stack([X, Y, Z], axis=-1)

    rng = np.random.default_rng(NOISE_SEED)
    noise = 0.65 * _value_noise(P, 150.0, rng) + 0.35 * _value_noise(P, 60.0, rng)

    # Union of soft ellipsoids: approximate signed distance per lobe, smooth min.
    sdf = None
    for c, r in LOBES:
        q = (P - np.array(c)) / np.array(r)
        d = (np.linalg.norm(q, axis=-1) - 1.0) * min(r)
        if sdf is None:
            sdf = d
        else:  # polynomial smooth min, k = 60 m (blends the lobes)
            k = 60.0
            h = np.clip(0.5 + 0.5 * (d - sdf) / k, 0.0, 1.0)
            sdf = d * (1 - h) + sdf * h - k * h * (1 - h)
    sdf = sdf + NOISE_AMPLITUDE * noise
    dens = 1.0 - _smoothstep(-0.5 * EDGE_WIDTH, 0.5 * EDGE_WIDTH, sdf)
    # Flat base: fade in over BASE_WIDTH around BASE_Y.
    dens *= _smoothstep(BASE_Y - 0.5 * BASE_WIDTH, BASE_Y + 0.5 * BASE_WIDTH, Y)
    # Mild interior modulation.
    dens *= 0.85 + 0.15 * noise
    dens = np.clip(dens, 0.0, 1.0).astype(np.float32)
    # Outermost voxel layer exactly zero.
    dens[0, :, :] = dens[-1, :, :] = 0.0
    dens[:, 0, :] = dens[:, -1, :] = 0.0
    dens[:, :, 0] = dens[:, :, -1] = 0.0
    return np.ascontiguousarray(dens)


# ----------------------------------------------------------------------------
# The hold-out set (issue 15): other clouds, media and suns, used by no fit
# ----------------------------------------------------------------------------

def _voxel_centres(shape, lo, hi):
    nz, ny, nx = shape
    lo, hi = np.array(lo), np.array(hi)
    xs = lo[0] + (np.arange(nx) + 0.5) / nx * (hi[0] - lo[0])
    ys = lo[1] + (np.arange(ny) + 0.5) / ny * (hi[1] - lo[1])
    zs = lo[2] + (np.arange(nz) + 0.5) / nz * (hi[2] - lo[2])
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")  # [z][y][x]
    return np.stack([X, Y, Z], axis=-1)


def _zero_border(dens):
    dens = np.clip(dens, 0.0, 1.0).astype(np.float32)
    dens[0, :, :] = dens[-1, :, :] = 0.0
    dens[:, 0, :] = dens[:, -1, :] = 0.0
    dens[:, :, 0] = dens[:, :, -1] = 0.0
    return np.ascontiguousarray(dens)


STRATUS_BOX = ((-2000.0, 800.0, -2000.0), (2000.0, 1200.0, 2000.0))
STRATUS_SHAPE = (64, 16, 64)  # 62.5 m x 25 m voxels


def make_stratus():
    """A thin stratus slab: 4 km wide, about 200 m thick (base 900 m, a lumpy top near
    1100 m), fading out over the outer 600 m of the box so that its edges show."""
    lo, hi = STRATUS_BOX
    P = _voxel_centres(STRATUS_SHAPE, lo, hi)
    rng = np.random.default_rng(777)
    n = 0.6 * _value_noise(P, 500.0, rng, STRATUS_BOX) + 0.4 * _value_noise(P, 180.0, rng, STRATUS_BOX)
    top = 1100.0 + 60.0 * n
    Y = P[..., 1]
    dens = _smoothstep(890.0, 940.0, Y) * (1.0 - _smoothstep(top - 40.0, top + 10.0, Y))
    r = np.maximum(np.abs(P[..., 0]), np.abs(P[..., 2]))
    dens *= 1.0 - _smoothstep(1400.0 + 150.0 * n, 1900.0, r)
    dens *= 0.8 + 0.2 * n
    return _zero_border(dens)


TOWER_BOX = ((-1600.0, 400.0, -1600.0), (1600.0, 4400.0, 1600.0))
TOWER_SHAPE = (40, 50, 40)  # 80 m voxels


def make_tower():
    """A dense cumulonimbus tower: a 1.6 km column from a flat base at 600 m to about
    3.6 km, narrowing with height, under a flattened anvil near 3.9 km that reaches out 1.4 km
    on the -X side (downwind)."""
    lo, hi = TOWER_BOX
    P = _voxel_centres(TOWER_SHAPE, lo, hi)
    rng = np.random.default_rng(4242)
    n = 0.6 * _value_noise(P, 400.0, rng, TOWER_BOX) + 0.4 * _value_noise(P, 160.0, rng, TOWER_BOX)
    X, Y, Z = P[..., 0], P[..., 1], P[..., 2]
    radius = 850.0 - 0.12 * (Y - 600.0)
    column = np.sqrt(X ** 2 + Z ** 2) - radius
    anvil = (np.sqrt(((X + 350.0) / 1400.0) ** 2 + ((Y - 3850.0) / 260.0) ** 2 + (Z / 1050.0) ** 2) - 1.0) * 260.0
    sdf = np.minimum(column, anvil) + 120.0 * n
    dens = 1.0 - _smoothstep(-80.0, 80.0, sdf)
    dens *= _smoothstep(560.0, 680.0, Y) * (1.0 - _smoothstep(3950.0, 4250.0, Y - 200.0 * n))
    dens *= 0.8 + 0.2 * n
    return _zero_border(dens)


FIELD_BOX = ((-1500.0, 600.0, -1500.0), (1500.0, 1600.0, 1500.0))
FIELD_COMMAND = ("cargo run --release --example still -- --box --quality low "
                 "--write-density field_raw.npy --out /tmp/field.png")


def load_field(out_dir):
    """A broken cumulus field from Cloudscape's own noise: the default box preset's volume at
    `--quality low` (64^3 over 3 x 1 x 3 km), baked by FIELD_COMMAND into field_raw.npy
    (kept beside the references), with its outermost voxel layer set to zero."""
    raw = os.path.join(out_dir, "field_raw.npy")
    if not os.path.exists(raw):
        sys.exit(f"{raw} is missing: bake it with `{FIELD_COMMAND}` and move it there")
    field = np.load(raw).astype(np.float64)
    # The noise runs into the box's sides: fade it out over the outer four voxels of x and z,
    # so that no cloud is cut flat by a face (a silhouette the pixel filters would see apart).
    nz, ny, nx = field.shape
    wx = _smoothstep(0.5, 4.5, np.minimum(np.arange(nx), nx - 1 - np.arange(nx)))
    wz = _smoothstep(0.5, 4.5, np.minimum(np.arange(nz), nz - 1 - np.arange(nz)))
    return _zero_border(field * wz[:, None, None] * wx[None, None, :])


# density name -> (generator, box, sigma_t scale)
HOLDOUT_DENSITIES = {
    "stratus": (lambda out: make_stratus(), STRATUS_BOX, 0.03),
    "tower": (lambda out: make_tower(), TOWER_BOX, 0.04),
    "field": (load_field, FIELD_BOX, 0.04),
}


def _sun(elevation_deg, azimuth_deg):
    """Toward the sun: elevation above the horizon, azimuth from +X toward +Z."""
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return [round(math.cos(e) * math.cos(a), 6), round(math.sin(e), 6), round(math.cos(e) * math.sin(a), 6)]


HOLDOUT_SCENES = [
    {"name": "stratus_grazing", "density": "stratus", "albedo": 0.9, "phase_g": 0.6,
     "camera_pos": [0.0, 1900.0, 5200.0], "camera_target": [0.0, 1000.0, 0.0], "fov": 40.0,
     "sun_dir": _sun(5.0, 0.0),
     "description": "Thin slab, absorbing (albedo 0.9), the sun 5 degrees above the horizon from +X."},
    {"name": "stratus_overhead_below", "density": "stratus", "albedo": 0.999, "phase_g": 0.85,
     "camera_pos": [300.0, 0.0, 2600.0], "camera_target": [0.0, 1000.0, 0.0], "fov": 50.0,
     "sun_dir": _sun(90.0, 0.0),
     "description": "The slab's base from below, the sun straight overhead, albedo 0.999."},
    {"name": "stratus_inside", "density": "stratus", "albedo": 0.99, "phase_g": 0.5,
     "camera_pos": [-200.0, 1010.0, 300.0], "camera_target": [800.0, 1040.0, -300.0], "fov": 60.0,
     "sun_dir": _sun(60.0, 200.0),
     "description": "Seen from inside the slab, the sun 60 degrees high behind the camera's left."},
    {"name": "tower_backlit", "density": "tower", "albedo": 0.99, "phase_g": 0.85,
     "camera_pos": [0.0, 1800.0, -9500.0], "camera_target": [0.0, 2300.0, 0.0], "fov": 30.0,
     "sun_dir": _sun(15.0, 90.0),
     "description": "Dense tower (sigma_t 0.04/m) against a sun 15 degrees high behind it: the light diffused through."},
    {"name": "tower_side", "density": "tower", "albedo": 0.99, "phase_g": 0.3,
     "camera_pos": [1500.0, 1500.0, 9500.0], "camera_target": [0.0, 2300.0, 0.0], "fov": 30.0,
     "sun_dir": _sun(45.0, 0.0),
     "description": "The tower lit from +X at 45 degrees, a weakly forward phase (g 0.3)."},
    {"name": "field_above", "density": "field", "albedo": 0.99, "phase_g": 0.6,
     "camera_pos": [0.0, 2600.0, 3600.0], "camera_target": [0.0, 1000.0, 0.0], "fov": 50.0,
     "sun_dir": _sun(30.0, -60.0),
     "description": "Broken cumulus from Cloudscape's noise, from above, the sun 30 degrees high."},
    {"name": "field_low_sun", "density": "field", "albedo": 0.9, "phase_g": 0.75,
     "camera_pos": [-4600.0, 250.0, -2000.0], "camera_target": [0.0, 1100.0, 0.0], "fov": 45.0,
     "sun_dir": _sun(10.0, 20.0),
     "description": "The field from below its edge toward a sun 10 degrees high, albedo 0.9, g 0.75."},
]


# ----------------------------------------------------------------------------
# Mitsuba scene construction
# ----------------------------------------------------------------------------

mi = None
dr = None


def init_mitsuba(variant, threads):
    global mi, dr
    import drjit as _dr
    import mitsuba as _mi
    _mi.set_variant(variant)
    if threads > 0:
        _dr.set_thread_count(threads)
    mi, dr = _mi, _dr


def check_gridvolume_convention():
    """Assert that gridvolume voxel i is centred at (i + 0.5) / n and clamps."""
    n = 4
    a = np.arange(n, dtype=np.float32).reshape(1, 1, n, 1)  # varies along x
    g = mi.load_dict({"type": "gridvolume", "data": mi.TensorXf(a),
                      "filter_type": "trilinear", "wrap_mode": "clamp"})
    xs = [0.0, 0.125, 0.375, 0.5, 0.875, 1.0]
    vals = []
    for x in xs:  # point by point: works for scalar and JIT variants
        it = dr.zeros(mi.Interaction3f)
        it.p = mi.Point3f(x, 0.5, 0.5)
        vals.append(float(np.array(g.eval_1(it)).ravel()[0]))
    expect = [0.0, 0.0, 1.0, 1.5, 3.0, 3.0]
    if not np.allclose(vals, expect, atol=1e-5):
        raise RuntimeError(f"gridvolume convention differs: got {vals}, expected {expect}")


def check_orientation():
    """Emissive red sphere at +X, green at +Y; camera at origin looking at -Z."""
    T = mi.ScalarTransform4f

    def em(c, rgb):
        return {"type": "sphere", "center": c, "radius": 0.7,
                "emitter": {"type": "area", "radiance": {"type": "rgb", "value": rgb}}}
    s = mi.load_dict({
        "type": "scene", "integrator": {"type": "path"},
        "sensor": {"type": "perspective", "fov_axis": "y", "fov": 40,
                   "to_world": T().look_at(origin=[0, 0, 0], target=[0, 0, -1], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": WIDTH, "height": HEIGHT,
                            "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 4}},
        "r": em([3, 0, -10], [1, 0, 0]), "g": em([0, 2.5, -10], [0, 1, 0])})
    img = np.array(mi.render(s))
    ry, rx = [v.mean() for v in np.nonzero(img[..., 0] > 0.5)]
    gy, gx = [v.mean() for v in np.nonzero(img[..., 1] > 0.5)]
    print(f"orientation: +X sphere at col {rx:.1f} row {ry:.1f}; "
          f"+Y sphere at col {gx:.1f} row {gy:.1f} (image {WIDTH}x{HEIGHT})")
    ok = rx > WIDTH / 2 and abs(ry - HEIGHT / 2) < 3 and gy < HEIGHT / 2 and abs(gx - WIDTH / 2) < 3
    print("orientation OK (+X right, +Y top)" if ok else "orientation MIRRORED!")
    return ok


def build_scene(density, sc, max_depth, rr_depth, medium_desc=None):
    """`medium_desc`: (box, sigma_t scale, albedo, g); the validation blob's by default."""
    T = mi.ScalarTransform4f
    box, scale, albedo, g = medium_desc or ((DOMAIN_MIN, DOMAIN_MAX), SIGMA_T_SCALE, ALBEDO, PHASE_G)
    lo, hi = np.array(box[0]), np.array(box[1])
    size = hi - lo
    centre = 0.5 * (lo + hi)
    sun = np.array(sc["sun_dir"], dtype=float)
    sun /= np.linalg.norm(sun)
    medium = {
        "type": "heterogeneous",
        "albedo": albedo,
        "scale": scale,
        "phase": {"type": "hg", "g": g},
        "sigma_t": {
            "type": "gridvolume",
            "data": mi.TensorXf(density[..., None]),
            "filter_type": "trilinear",
            "wrap_mode": "clamp",
            # unit cube [0,1]^3 -> domain box
            "to_world": T().translate(lo.tolist()).scale(size.tolist()),
        },
    }
    # A camera inside the box starts its rays in the medium: Mitsuba must be told (the
    # sensor's `medium`), or the rays would start in vacuum and see the box from inside.
    inside = bool(np.all(np.array(sc["camera_pos"]) > lo) and np.all(np.array(sc["camera_pos"]) < hi))
    sensor_medium = {"medium": {"type": "ref", "id": "cloud"}} if inside else {}
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": max_depth, "rr_depth": rr_depth},
        "cloud": medium,
        "sensor": {
            **sensor_medium,
            "type": "perspective",
            "fov_axis": "y",
            "fov": sc["fov"],
            "near_clip": NEAR_CLIP,
            "far_clip": FAR_CLIP,
            "to_world": T().look_at(origin=sc["camera_pos"], target=sc["camera_target"],
                                    up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": WIDTH, "height": HEIGHT,
                     "pixel_format": "rgb", "component_format": "float32",
                     "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": 1},
        },
        "sun": {
            "type": "directional",
            "direction": (-sun).tolist(),
            "irradiance": {"type": "rgb", "value": [SUN_IRRADIANCE] * 3},
        },
        "box": {
            # Mitsuba's cube is [-1,1]^3
            "type": "cube",
            "to_world": T().translate(centre.tolist()).scale((0.5 * size).tolist()),
            "bsdf": {"type": "null"},
            "interior": {"type": "ref", "id": "cloud"},
        },
    })


def render_passes(scene, spp, max_pass_spp, seed_base):
    """Render `spp` samples as an even number of equal independent passes.

    Returns (mean image, half A, half B, seconds)."""
    n_pass = max(2, math.ceil(spp / max_pass_spp))
    n_pass += n_pass % 2
    per = max(1, spp // n_pass)
    acc = [np.zeros((HEIGHT, WIDTH, 3), np.float64) for _ in range(2)]
    t0 = time.time()
    for k in range(n_pass):
        img = np.array(mi.render(scene, spp=per, seed=seed_base + k), dtype=np.float64)[..., :3]
        acc[k % 2] += img
    secs = time.time() - t0
    a = acc[0] / (n_pass // 2)
    b = acc[1] / (n_pass // 2)
    return 0.5 * (a + b), a, b, secs, per * n_pass


def noise_metric(a, b):
    return float(np.abs(a - b).sum() / max((a + b).sum(), 1e-30))


def write_exr(path, img):
    bmp = mi.Bitmap(np.ascontiguousarray(img.astype(np.float32)),
                    pixel_format=mi.Bitmap.PixelFormat.RGB)
    # Mitsuba 3.9.1 deadlocks in Bitmap.write (OpenEXR) when the Dr.Jit thread
    # pool has a single thread, so briefly allow two threads for the write.
    n = dr.thread_count()
    if n < 2:
        dr.set_thread_count(2)
    try:
        bmp.write(path)
    finally:
        if n < 2:
            dr.set_thread_count(n)


def write_preview(path, img, k):
    """8-bit sRGB-ish preview: clip(x * k, 0, 1) ** (1/2.2)."""
    from PIL import Image  # optional dependency
    v = np.clip(img * k, 0.0, 1.0) ** (1.0 / 2.2)
    Image.fromarray((v * 255.0 + 0.5).astype(np.uint8)).save(path)


def write_scenes_json(json_path, doc, out_scenes, args):
    """Write `doc` (a set's own fields) with the fields every set shares and its scenes."""
    doc.update({
        "sun_irradiance": SUN_IRRADIANCE,
        "ambient_radiance": [0.0, 0.0, 0.0],
        "width": WIDTH,
        "height": HEIGHT,
        "near_clip": NEAR_CLIP,
        "far_clip": FAR_CLIP,
        "mitsuba_version": mi.__version__,
        "mitsuba_variant": args.variant,
        "scenes": out_scenes,
    })
    with open(json_path, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    print(f"wrote {json_path}")


def render_entry(entry, sc, density, medium_desc, args):
    """Render one scene's single and multiple scattering images into `args.out_dir`, and
    record spp, seconds, noise and mean radiance in `entry`."""
    kinds = [k for k in (("single", 2, args.spp_single), ("multi", -1, args.spp_multi))
             if k[0] in args.kinds.split(",")]
    for kind, depth, spp in kinds:
        scene = build_scene(density, sc, depth, args.rr_depth, medium_desc)
        img, a, b, secs, spp_done = render_passes(scene, spp, args.max_pass_spp, args.seed)
        nz = noise_metric(a, b)
        mean = float(img.mean())
        path = os.path.join(args.out_dir, f"{sc['name']}_{kind}.exr")
        write_exr(path, img)
        entry[f"spp_{kind}"] = spp_done
        entry[f"seconds_{kind}"] = round(secs, 1)
        entry[f"noise_{kind}"] = round(nz, 5)
        entry[f"mean_{kind}"] = round(mean, 7)
        print(f"{sc['name']:>10} {kind:>6}: {spp_done} spp, {secs:7.1f} s, "
              f"noise {nz:.5f}, mean {mean:.6f}, max {img.max():.4f} -> {path}",
              flush=True)
        if args.preview_dir:
            p = os.path.join(args.preview_dir, f"{sc['name']}_{kind}.png")
            try:
                write_preview(p, img, args.preview_k)
            except ImportError:
                print("  (Pillow not installed: preview skipped)")
    if entry.get("mean_single") and entry.get("mean_multi"):
        entry["ratio_multi_over_single"] = round(entry["mean_multi"] / entry["mean_single"], 4)


def main_holdout(args):
    """The hold-out set: its density files and references in `args.out_dir`."""
    names = [s["name"] for s in HOLDOUT_SCENES]
    wanted = names if args.scenes is None else [s.strip() for s in args.scenes.split(",") if s.strip()]
    unknown = set(wanted) - set(names)
    if unknown:
        sys.exit(f"unknown hold-out scene(s): {sorted(unknown)}")
    os.makedirs(args.out_dir, exist_ok=True)
    if args.preview_dir:
        os.makedirs(args.preview_dir, exist_ok=True)
    grids = {}
    for key, (make, box, scale) in HOLDOUT_DENSITIES.items():
        grids[key] = make(args.out_dir)
        np.save(os.path.join(args.out_dir, f"{key}.npy"), grids[key])
        g = grids[key]
        print(f"{key}.npy: shape {g.shape}, max {g.max():.3f}, mean {g.mean():.4f}, "
              f"nonzero {np.count_nonzero(g)}")
    json_path = os.path.join(args.out_dir, "scenes.json")
    old = {}
    if os.path.exists(json_path):
        with open(json_path) as f:
            old = {s["name"]: s for s in json.load(f).get("scenes", [])}
    out_scenes = []
    for sc in HOLDOUT_SCENES:
        _, box, scale = HOLDOUT_DENSITIES[sc["density"]]
        entry = dict(old.get(sc["name"], {}))
        entry.update({k: sc[k] for k in ("name", "camera_pos", "camera_target", "fov", "sun_dir",
                                          "albedo", "phase_g", "description")})
        entry.update({"density_file": f"{sc['density']}.npy", "domain_min": list(box[0]),
                      "domain_max": list(box[1]), "sigma_t_scale": scale})
        if sc["name"] in wanted and not args.no_render:
            render_entry(entry, sc, grids[sc["density"]], (box, scale, sc["albedo"], sc["phase_g"]), args)
        out_scenes.append(entry)
    doc = {
        "comment": ("Hold-out Mitsuba 3 references (issue 15): scenes no constant of the "
                    "renderer was fitted to, generated by tools/reference/make_references.py "
                    "--set holdout. Each scene names its own density file, domain, sigma_t "
                    "scale, albedo and HG g; the conventions are those of the validation "
                    "set's scenes.json. field_raw.npy is Cloudscape's own noise, baked by: "
                    + FIELD_COMMAND),
    }
    write_scenes_json(json_path, doc, out_scenes, args)


# ----------------------------------------------------------------------------
# main
# ----------------------------------------------------------------------------

def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variant", default="llvm_ad_rgb",
                    help="Mitsuba variant (llvm_ad_rgb is fastest; scalar_rgb needs no LLVM)")
    ap.add_argument("--spp-single", type=int, default=4096, help="spp for *_single.exr")
    ap.add_argument("--spp-multi", type=int, default=2048, help="spp for *_multi.exr")
    ap.add_argument("--set", choices=["validation", "holdout"], default="validation",
                    help="validation: the blob the multiple-scattering constants were fitted on; "
                         "holdout: the scenes of issue 15 that no fit uses")
    ap.add_argument("--scenes", default=None,
                    help="comma-separated subset of the set's scenes to render (default: all)")
    ap.add_argument("--kinds", default="single,multi",
                    help="which images to render: single, multi or both")
    ap.add_argument("--out-dir", default=None,
                    help="default tests/references/validation or tests/references/holdout")
    ap.add_argument("--threads", type=int, default=1,
                    help="Dr.Jit worker threads (0 = Dr.Jit default = all cores)")
    ap.add_argument("--rr-depth", type=int, default=64, help="Russian roulette start depth (multi)")
    ap.add_argument("--max-pass-spp", type=int, default=512,
                    help="largest spp per mi.render call (bounds memory)")
    ap.add_argument("--seed", type=int, default=1000, help="base sampler seed")
    ap.add_argument("--preview-dir", default="/tmp/reference_previews",
                    help="8-bit PNG previews (not part of the repo); '' disables")
    ap.add_argument("--preview-k", type=float, default=4.0,
                    help="preview tonemap: clip(x*k)^(1/2.2)")
    ap.add_argument("--llvm-path", default=None,
                    help="sets DRJIT_LIBLLVM_PATH before importing drjit")
    ap.add_argument("--check-orientation", action="store_true",
                    help="only run the image-orientation test render and exit")
    ap.add_argument("--no-render", action="store_true",
                    help="only write blob.npy and scenes.json (keeps measured fields if present)")
    args = ap.parse_args()

    if args.llvm_path:
        os.environ["DRJIT_LIBLLVM_PATH"] = args.llvm_path
    init_mitsuba(args.variant, args.threads)
    print(f"mitsuba {mi.__version__}, variant {mi.variant()}, threads {dr.thread_count()}")
    check_gridvolume_convention()
    print("gridvolume convention OK: voxel i centred at (i+0.5)/n, clamp")
    if args.check_orientation:
        sys.exit(0 if check_orientation() else 1)

    if args.out_dir is None:
        args.out_dir = f"tests/references/{args.set}"
    if args.set == "holdout":
        return main_holdout(args)
    if args.scenes is None:
        args.scenes = ",".join(s["name"] for s in SCENES)

    os.makedirs(args.out_dir, exist_ok=True)
    density = make_density()
    np.save(os.path.join(args.out_dir, "blob.npy"), density)
    print(f"blob.npy: shape {density.shape}, max {density.max():.3f}, "
          f"mean {density.mean():.4f}, nonzero {np.count_nonzero(density)}")

    json_path = os.path.join(args.out_dir, "scenes.json")
    old = {}
    if os.path.exists(json_path):
        with open(json_path) as f:
            old = {s["name"]: s for s in json.load(f).get("scenes", [])}

    wanted = [s.strip() for s in args.scenes.split(",") if s.strip()]
    unknown = set(wanted) - {s["name"] for s in SCENES}
    if unknown:
        sys.exit(f"unknown scene(s): {sorted(unknown)}")
    if args.preview_dir:
        os.makedirs(args.preview_dir, exist_ok=True)

    out_scenes = []
    for sc in SCENES:
        entry = dict(old.get(sc["name"], {}))
        entry.update({k: sc[k] for k in ("name", "camera_pos", "camera_target", "fov", "sun_dir")})
        if sc["name"] in wanted and not args.no_render:
            render_entry(entry, sc, density, None, args)
        out_scenes.append(entry)

    doc = {
        "comment": ("Mitsuba 3 path-traced references generated by "
                    "tools/reference/make_references.py (see tools/reference/README.md). "
                    "Density grid blob.npy: float32 [z][y][x], voxel i centred at "
                    "min+(i+0.5)/n*(max-min), trilinear, clamped, zero outside the box. "
                    "sigma_t = density*sigma_t_scale [1/m]; albedo; HG phase g>0 forward. "
                    "sun_dir points from the scene toward the sun; sun_irradiance is "
                    "irradiance on a plane perpendicular to the light. Camera: vertical "
                    "fov in degrees, look_at with +Y up, row 0 = top. *_single.exr = "
                    "exactly one scattering event (volpath max_depth=2), *_multi.exr = "
                    "all orders. noise_* = sum|A-B|/sum(A+B) for two independent "
                    "half-spp renders A, B; mean_* = mean over pixels and RGB channels."),
        "density_file": "blob.npy",
        "domain_min": list(DOMAIN_MIN),
        "domain_max": list(DOMAIN_MAX),
        "sigma_t_scale": SIGMA_T_SCALE,
        "albedo": ALBEDO,
        "phase_g": PHASE_G,
    }
    write_scenes_json(json_path, doc, out_scenes, args)


if __name__ == "__main__":
    main()
