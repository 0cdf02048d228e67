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


def _value_noise(points, cell, rng):
    """Deterministic trilinear value noise in [-1, 1] with lattice spacing `cell` (m)."""
    lo = np.array(DOMAIN_MIN) - cell
    hi = np.array(DOMAIN_MAX) + cell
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


def build_scene(density, sc, max_depth, rr_depth):
    T = mi.ScalarTransform4f
    lo, hi = np.array(DOMAIN_MIN), np.array(DOMAIN_MAX)
    size = hi - lo
    centre = 0.5 * (lo + hi)
    sun = np.array(sc["sun_dir"], dtype=float)
    sun /= np.linalg.norm(sun)
    medium = {
        "type": "heterogeneous",
        "albedo": ALBEDO,
        "scale": SIGMA_T_SCALE,
        "phase": {"type": "hg", "g": PHASE_G},
        "sigma_t": {
            "type": "gridvolume",
            "data": mi.TensorXf(density[..., None]),
            "filter_type": "trilinear",
            "wrap_mode": "clamp",
            # unit cube [0,1]^3 -> domain box
            "to_world": T().translate(lo.tolist()).scale(size.tolist()),
        },
    }
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": max_depth, "rr_depth": rr_depth},
        "sensor": {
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
            "interior": medium,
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


# ----------------------------------------------------------------------------
# main
# ----------------------------------------------------------------------------

def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variant", default="llvm_ad_rgb",
                    help="Mitsuba variant (llvm_ad_rgb is fastest; scalar_rgb needs no LLVM)")
    ap.add_argument("--spp-single", type=int, default=4096, help="spp for *_single.exr")
    ap.add_argument("--spp-multi", type=int, default=2048, help="spp for *_multi.exr")
    ap.add_argument("--scenes", default=",".join(s["name"] for s in SCENES),
                    help="comma-separated subset of scenes to render")
    ap.add_argument("--out-dir", default="tests/references/validation")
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
            for kind, depth, spp in (("single", 2, args.spp_single), ("multi", -1, args.spp_multi)):
                scene = build_scene(density, sc, depth, args.rr_depth)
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
            if entry.get("mean_single"):
                entry["ratio_multi_over_single"] = round(entry["mean_multi"] / entry["mean_single"], 4)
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
        "sun_irradiance": SUN_IRRADIANCE,
        "ambient_radiance": [0.0, 0.0, 0.0],
        "width": WIDTH,
        "height": HEIGHT,
        "near_clip": NEAR_CLIP,
        "far_clip": FAR_CLIP,
        "mitsuba_version": mi.__version__,
        "mitsuba_variant": args.variant,
        "scenes": out_scenes,
    }
    with open(json_path, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    print(f"wrote {json_path}")


if __name__ == "__main__":
    main()
