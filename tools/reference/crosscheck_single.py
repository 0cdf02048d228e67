#!/usr/bin/env python3
"""Independent numpy cross-check of the Mitsuba single-scattering references.

Ray-marches the single-scattering integral

    L = int T(0,t) * albedo * sigma_t(t) * p_HG(dot(sun_dir, d)) * E_sun * T_sun(t) dt

(d = camera ray direction, sun_dir = direction toward the sun, so
dot(sun_dir, d) = 1 is forward scattering) on a sparse grid of pixels, with the
conventions documented in make_references.py (voxel centres at (i+0.5)/n,
trilinear, clamped, zero outside the box; look_at camera, row 0 = top,
+right on the right).  It shares no code with Mitsuba, so agreement checks the
HG sign, the sun direction, the grid placement and the camera orientation at
once.  Each checked pixel is the average of a 3x3 grid of sub-pixel rays
(approximating the box filter).

Usage (from the repository root, after make_references.py):

    python3 tools/reference/crosscheck_single.py [--stride 10] [--scenes ...]
"""

import argparse
import json
import math
import os

import numpy as np


def load_exr(path):
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def trilinear(grid, lo, hi, p):
    nz, ny, nx = grid.shape
    n = np.array([nx, ny, nz], dtype=np.float64)
    u = (p - lo) / (hi - lo) * n - 0.5
    inside = np.all((p >= lo) & (p <= hi), axis=-1)
    u = np.clip(u, 0.0, n - 1.0)
    i0 = np.minimum(np.floor(u).astype(np.int64), (n - 2).astype(np.int64))
    f = u - i0
    x0, y0, z0 = i0[..., 0], i0[..., 1], i0[..., 2]
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    out = np.zeros(p.shape[:-1])
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                w = ((fx if dx else 1 - fx) * (fy if dy else 1 - fy) * (fz if dz else 1 - fz))
                out += w * grid[z0 + dz, y0 + dy, x0 + dx]
    return np.where(inside, out, 0.0)


def box_span(o, d, lo, hi):
    inv = 1.0 / np.where(np.abs(d) < 1e-12, 1e-12, d)
    t0 = (lo - o) * inv
    t1 = (hi - o) * inv
    tn = np.max(np.minimum(t0, t1), axis=-1)
    tf = np.min(np.maximum(t0, t1), axis=-1)
    return np.maximum(tn, 0.0), np.maximum(tf, 0.0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", default="tests/references/validation")
    ap.add_argument("--stride", type=int, default=10, help="check every N-th pixel in x and y")
    ap.add_argument("--step", type=float, default=5.0, help="camera-ray step (m)")
    ap.add_argument("--sun-step", type=float, default=10.0, help="shadow-ray step (m)")
    ap.add_argument("--scenes", default="")
    args = ap.parse_args()

    cfg = json.load(open(os.path.join(args.dir, "scenes.json")))
    grid = np.load(os.path.join(args.dir, cfg["density_file"])).astype(np.float64)
    lo, hi = np.array(cfg["domain_min"], float), np.array(cfg["domain_max"], float)
    W, H = cfg["width"], cfg["height"]
    st, alb, g, E = cfg["sigma_t_scale"], cfg["albedo"], cfg["phase_g"], cfg["sun_irradiance"]
    wanted = [s for s in args.scenes.split(",") if s]

    for sc in cfg["scenes"]:
        if wanted and sc["name"] not in wanted:
            continue
        ref = load_exr(os.path.join(args.dir, f"{sc['name']}_single.exr")).mean(axis=-1)
        o = np.array(sc["camera_pos"], float)
        fwd = np.array(sc["camera_target"], float) - o
        fwd /= np.linalg.norm(fwd)
        right = np.cross(fwd, [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        th = math.tan(math.radians(sc["fov"]) / 2)
        sun = np.array(sc["sun_dir"], float)
        sun /= np.linalg.norm(sun)

        px, py = np.meshgrid(np.arange(args.stride // 2, W, args.stride),
                             np.arange(args.stride // 2, H, args.stride))
        px, py = px.ravel(), py.ravel()
        sub = (np.arange(3) + 0.5) / 3
        sx, sy = np.meshgrid(sub, sub)
        X = (px[:, None] + sx.ravel()[None]) / W * 2 - 1   # [pixel, subsample]
        Y = 1 - (py[:, None] + sy.ravel()[None]) / H * 2
        d = (fwd + X[..., None] * th * W / H * right + Y[..., None] * th * up)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        d = d.reshape(-1, 3)
        tn, tf = box_span(o[None], d, lo, hi)
        ns = int(np.ceil(np.max(tf - tn) / args.step)) + 1
        k = (np.arange(ns) + 0.5)
        dt = (tf - tn) / ns
        t = tn[:, None] + k[None] * dt[:, None]                      # [ray, step]
        p = o + t[..., None] * d[:, None, :]
        sig = st * trilinear(grid, lo, hi, p)
        T_cam = np.exp(-(np.cumsum(sig, axis=1) - 0.5 * sig) * dt[:, None])
        # shadow rays toward the sun
        _, tsf = box_span(p.reshape(-1, 3), np.broadcast_to(sun, (p.shape[0] * ns, 3)), lo, hi)
        tsf = tsf.reshape(p.shape[:2])
        nsun = int(np.ceil(tsf.max() / args.sun_step)) + 1
        tau = np.zeros(p.shape[:2])
        dts = tsf / nsun
        for j in range(nsun):
            q = p + ((j + 0.5) * dts)[..., None] * sun
            tau += st * trilinear(grid, lo, hi, q) * dts
        mu = d @ sun
        phase = (1 - g * g) / (4 * math.pi * (1 + g * g - 2 * g * mu) ** 1.5)
        L = np.sum(T_cam * alb * sig * np.exp(-tau) * dt[:, None], axis=1) * phase * E
        L = L.reshape(len(px), -1).mean(axis=1)
        M = ref[py, px]
        rel_sum = (M.sum() - L.sum()) / L.sum()
        bright = L > 0.25 * L.max()
        rel_l1 = np.abs(M - L).sum() / L.sum()
        print(f"{sc['name']:>10}: {len(px)} px, sum mitsuba/numpy = {M.sum() / L.sum():.4f} "
              f"({100 * rel_sum:+.2f}%), rel L1 {rel_l1:.4f}, bright px median ratio "
              f"{np.median(M[bright] / L[bright]):.4f}")
        # mirrored camera as a sanity contrast
        Lm = L.reshape(len(np.unique(py)), -1)[:, ::-1].ravel()
        print(f"{'':>10}  (same with the numpy image mirrored left/right: rel L1 "
              f"{np.abs(M - Lm).sum() / L.sum():.4f})")


if __name__ == "__main__":
    main()
