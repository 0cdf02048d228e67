"""Prototype of the diffusion multiple-scattering model (issue 15), against the Mitsuba references.

NumPy/SciPy, CPU only; not used by the renderer or the tests. For each reference scene it
computes the sun's transmittance at the density grid's voxel centres, solves flux-limited
diffusion for the fluence of the once-scattered light (``solve_fld``: conjugate gradients for
the linear system, outer iterations for the limiter; ``solve_cascade``: the coarse-to-fine
Jacobi cascade the GPU runs, with its variants), marches 160x90 views at 2x2 rays per pixel
(single scattering plus ``sigma_s phi / 4 pi``), and prints the relative L1 errors against the
single-scattering and all-orders references, the energy ratio, and the error of the
multiple-scattering part alone (``*_ms``). Its single scattering uses the voxel-centre
transmittance (2-28% off on the sharp tower), so judge the models by ``*_ms``.

    pip install numpy scipy OpenEXR
    VARIANTS=half,casc_p1 python3 tools/reference/diffusion_prototype.py side_lit tower_backlit

Variants (``VARIANTS``, comma-separated): ``fld`` (limiter at the free-streaming flux, f = 1),
``half`` (f = 1/2, what shipped), ``fld_iso`` (no first-moment source), ``diff`` (classical
diffusion), ``casc*`` (the Jacobi cascade: level count, sweeps, a cap on D, damping, the
coefficient's update interval, a classical start, no clipping), ``*_p1`` / ``*_p1h`` (the P1
term 3 g F.w in the in-scattering, full and half). Findings are in the README ("Validation").
"""
import json, os, sys, time
import numpy as np
import OpenEXR
from scipy.ndimage import map_coordinates
import scipy.sparse as sp
import scipy.sparse.linalg as spla

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "references") + "/"


def read_exr(path):
    with OpenEXR.File(path) as f:
        ch = f.channels()
        if "RGB" in ch:
            return np.asarray(ch["RGB"].pixels, dtype=np.float64).mean(axis=2)
        return np.mean([np.asarray(ch[c].pixels, dtype=np.float64) for c in "RGB"], axis=0)


def scenes():
    out = []
    for s in ("validation", "holdout"):
        doc = json.load(open(ROOT + s + "/scenes.json"))
        for sc in doc["scenes"]:
            sc = dict(sc)
            sc["set"] = s
            if s == "validation":
                sc.setdefault("density_file", doc["density_file"])
                sc.setdefault("domain_min", doc.get("domain_min", [-600, 400, -600]))
                sc.setdefault("domain_max", doc.get("domain_max", [600, 1200, 600]))
                sc.setdefault("sigma_t_scale", doc.get("sigma_t_scale", 0.02))
                sc.setdefault("albedo", doc.get("albedo", 0.99))
                sc.setdefault("phase_g", doc.get("phase_g", 0.6))
            out.append(sc)
    return out


class Grid:
    def __init__(self, dens, lo, hi):
        self.d = dens.astype(np.float64)  # [z][y][x]
        self.lo = np.array(lo, float)
        self.hi = np.array(hi, float)
        self.n = np.array([dens.shape[2], dens.shape[1], dens.shape[0]])  # x y z
        self.h = (self.hi - self.lo) / self.n

    def coords(self, p):  # p: (..., 3) world -> map_coordinates coords (z,y,x)
        u = (p - self.lo) / (self.hi - self.lo) * self.n - 0.5
        return np.stack([u[..., 2], u[..., 1], u[..., 0]])

    def inside(self, p):
        return np.all((p >= self.lo) & (p <= self.hi), axis=-1)

    def sample(self, field, p):
        c = self.coords(p)
        v = map_coordinates(field, c.reshape(3, -1), order=1, mode="nearest").reshape(p.shape[:-1])
        return np.where(self.inside(p), v, 0.0)

    def centres(self):
        zs = self.lo[2] + (np.arange(self.n[2]) + 0.5) * self.h[2]
        ys = self.lo[1] + (np.arange(self.n[1]) + 0.5) * self.h[1]
        xs = self.lo[0] + (np.arange(self.n[0]) + 0.5) * self.h[0]
        Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
        return np.stack([X, Y, Z], axis=-1)


def box_exit(o, d, lo, hi):
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t0 = (lo - o) * inv
        t1 = (hi - o) * inv
    tmin = np.nanmax(np.minimum(t0, t1), axis=-1)
    tmax = np.nanmin(np.maximum(t0, t1), axis=-1)
    return np.maximum(tmin, 0.0), tmax


def sun_transmittance(g, sigma_t, sun):
    P = g.centres()
    _, tmax = box_exit(P, np.broadcast_to(sun, P.shape), g.lo, g.hi)
    n = 256
    tau = np.zeros(P.shape[:-1])
    for k in range(n):
        t = (k + 0.5) / n * tmax
        tau += g.sample(sigma_t, P + t[..., None] * sun) * (tmax / n)
    return np.exp(-tau)


def solve_fld(g, sigma_t, albedo, phase_g, Tsun, sun, aniso=True, limiter=True, outer=8, transport=True, fmax=1.0, total=False):
    """-div(D grad phi) + sigma_a phi = Q - div(3 D S1), Larsen's n=2 limiter, Marshak boundary."""
    nz, ny, nx = sigma_t.shape
    N = nx * ny * nz
    sig_s = albedo * sigma_t
    sig_a = (1 - albedo) * sigma_t
    sig_tr = sigma_t - phase_g * sig_s if transport else sigma_t
    Q = sig_s * Tsun  # E_sun = 1
    travel = -sun  # light travels away from the sun
    S1 = phase_g * Q[..., None] * travel  # (z,y,x,3) in x,y,z components
    idx = np.arange(N).reshape(nz, ny, nx)
    hx, hy, hz = g.h
    phi = Q / np.maximum(sig_a + 1e-6, 1e-9) * 0  # start at 0
    phi = np.zeros_like(Q)
    for it in range(outer):
        # diffusion coefficient, FLD (Larsen n = 2)
        if limiter and it > 0:
            gz, gy, gx = np.gradient(phi, hz, hy, hx)
            if total:
                # the limiter bounds the whole flux D (3 S1 - grad phi), not only its diffusive part
                G = 3 * S1 - np.stack([gx, gy, gz], -1)
                R = np.sqrt((G * G).sum(-1)) / np.maximum(phi, 1e-30)
            else:
                R = np.sqrt(gx**2 + gy**2 + gz**2) / np.maximum(phi, 1e-30)
            D = 1.0 / np.sqrt((3 * sig_tr) ** 2 + (R / fmax)**2 + 1e-30)
        else:
            D = 1.0 / np.maximum(3 * sig_tr, 3.0 / (10 * np.max(g.hi - g.lo)))
        rows, cols, vals = [], [], []
        diag = sig_a.copy().ravel()
        rhs = Q.copy().ravel()
        for axis, h, comp in ((2, hx, 0), (1, hy, 1), (0, hz, 2)):
            # faces between i and i+1 along axis
            sl_a = [slice(None)] * 3
            sl_b = [slice(None)] * 3
            sl_a[axis] = slice(0, -1)
            sl_b[axis] = slice(1, None)
            sl_a, sl_b = tuple(sl_a), tuple(sl_b)
            Da, Db = D[sl_a], D[sl_b]
            Df = 2 * Da * Db / (Da + Db)
            c = (Df / h**2).ravel()
            ia, ib = idx[sl_a].ravel(), idx[sl_b].ravel()
            rows += [ia, ib]
            cols += [ib, ia]
            vals += [-c, -c]
            np.add.at(diag, ia, c)
            np.add.at(diag, ib, c)
            if aniso:
                s1f = 0.5 * (S1[sl_a][..., comp] + S1[sl_b][..., comp])
                flux = (3 * Df * s1f).ravel() / h  # flux a->b per volume
                np.add.at(rhs, ia, -flux)
                np.add.at(rhs, ib, flux)
            # boundary faces (Marshak: phi = 0 at 2D beyond the face)
            for end, sign in ((0, -1), (-1, 1)):
                sl = [slice(None)] * 3
                sl[axis] = slice(end, end + 1) if end == 0 else slice(-1, None)
                sl = tuple(sl)
                Di = D[sl]
                cb = (Di / (h * (h / 2 + 2 * Di))).ravel()
                np.add.at(diag, idx[sl].ravel(), cb)
                if aniso:
                    # source flux out of the boundary face as well
                    fo = (3 * Di * S1[sl][..., comp] * sign).ravel() / h
                    fo = fo * (h / 2) / (h / 2 + 2 * Di.ravel())
                    np.add.at(rhs, idx[sl].ravel(), -fo)
        rows.append(np.arange(N))
        cols.append(np.arange(N))
        vals.append(diag)
        A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(N, N))
        M = sp.diags(1.0 / diag)
        x, info = spla.cg(A, rhs, x0=phi.ravel(), M=M, rtol=1e-6, maxiter=3000)
        new = np.maximum(x.reshape(nz, ny, nx), 0)
        change = np.abs(new - phi).sum() / max(np.abs(new).sum(), 1e-30)
        phi = new
        if not limiter:
            break
        if change < 1e-3:
            break
    return phi



def coarsen(a):
    z, y, x = a.shape
    a = a[: z // 2 * 2, : y // 2 * 2, : x // 2 * 2]
    return a.reshape(z // 2, 2, y // 2, 2, x // 2, 2).mean(axis=(1, 3, 5))


def prolong(phi, shape):
    from scipy.ndimage import zoom
    f = [shape[i] / phi.shape[i] for i in range(3)]
    out = zoom(phi, f, order=1, mode="nearest", grid_mode=True)
    return out[: shape[0], : shape[1], : shape[2]]


def jacobi(phi, sig_t, sig_a, sig_tr, Q, S1, h, iters, fmax, dmax=1e30, omega=1.0, every=1, classical=0, clip=True):
    hx, hy, hz = h
    D = None
    for it in range(iters):
      if D is None or it % every == 0:
        gz, gy, gx = np.gradient(phi, hz, hy, hx) if min(phi.shape) > 1 else (0, 0, 0)
        R = np.sqrt(gx**2 + gy**2 + gz**2) / np.maximum(phi, 1e-30)
        if it < classical:
            R = 0 * R
        D = np.minimum(1.0 / np.sqrt((3 * sig_tr) ** 2 + (R / fmax) ** 2 + 1e-30), dmax)
      if True:
        num = Q.copy()
        den = sig_a.copy()
        for axis, hh, comp in ((2, hx, 0), (1, hy, 1), (0, hz, 2)):
            for sgn in (-1, 1):
                # neighbour along axis in direction sgn, with a Robin (Marshak) ghost at the edge
                Dn = np.roll(D, -sgn, axis=axis)
                Pn = np.roll(phi, -sgn, axis=axis)
                Sn = np.roll(S1[..., comp], -sgn, axis=axis)
                edge = [slice(None)] * 3
                edge[axis] = -1 if sgn > 0 else 0
                edge = tuple(edge)
                Df = 2 * D * Dn / (D + Dn)
                c = Df / hh**2
                sf = 0.5 * (S1[..., comp] + Sn)
                out_flux = 3 * Df * sf * sgn / hh  # source flux leaving through this face, per volume
                cb = D / (hh * (hh / 2 + 2 * D))
                ob = 3 * D * S1[..., comp] * sgn / hh * (hh / 2) / (hh / 2 + 2 * D)
                c[edge] = 0
                out_flux[edge] = ob[edge]
                num += c * Pn - out_flux
                den += c
                den[edge] += cb[edge]
        phi = (1 - omega) * phi + omega * num / den
        if clip:
            phi = np.maximum(phi, 0)
    return np.maximum(phi, 0)


def solve_cascade(g, sigma_t, albedo, phase_g, Tsun, sun, levels=3, iters=40, fmax=0.5, base=0, cap=False, omega=1.0, every=1, classical=False, clip=True):
    sig_tr_f = sigma_t * (1 - phase_g * albedo)
    Qf = albedo * sigma_t * Tsun
    pyr = [(sigma_t, Qf)]
    for l in range(levels):
        st, q = pyr[-1]
        pyr.append((coarsen(st), coarsen(q)))
    phi = None
    for l in range(levels, base - 1, -1):
        st, q = pyr[l]
        h = g.h * (2 ** l)
        if phi is None:
            phi = np.zeros_like(q)
        else:
            phi = prolong(phi, q.shape)
        S1 = phase_g * q[..., None] * (-sun)
        phi = jacobi(phi, st, (1 - albedo) * st, st * (1 - phase_g * albedo), q, S1, h, iters * (4 if phi.max() == 0 else 1), fmax, dmax=(np.max(g.hi-g.lo) if cap else 1e30), omega=omega, every=every, classical=(iters * 2 if (classical and phi.max() == 0) else 0), clip=clip)
    if base > 0:
        phi = prolong(phi, sigma_t.shape)
    return phi


def hg(cos, g):
    return (1 - g * g) / (4 * np.pi * (1 + g * g - 2 * g * cos) ** 1.5)


def render(sc, g, sigma_t, Tsun, phi, W=160, H=90, ss=2, steps=384, F=None, fscale=1.0, vmf=False, vmf_cap=0.99):
    cam = np.array(sc["camera_pos"], float)
    tgt = np.array(sc["camera_target"], float)
    fwd = tgt - cam
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0, 1, 0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    th = np.tan(np.radians(sc["fov"]) / 2)
    asp = W / H
    sun = np.array(sc["sun_dir"], float)
    sun /= np.linalg.norm(sun)
    albedo, pg = sc["albedo"], sc["phase_g"]
    jj, ii = np.meshgrid(np.arange(H * ss), np.arange(W * ss), indexing="ij")
    x = ((ii + 0.5) / (W * ss) * 2 - 1) * th * asp
    y = (1 - (jj + 0.5) / (H * ss) * 2) * th
    d = fwd + x[..., None] * right + y[..., None] * up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = np.broadcast_to(cam, d.shape)
    t0, t1 = box_exit(o, d, g.lo, g.hi)
    valid = t1 > t0
    t1 = np.where(valid, t1, t0)
    dt = (t1 - t0) / steps
    T = np.ones(d.shape[:-1])
    Lss = np.zeros_like(T)
    Lms = np.zeros_like(T)
    ph = hg((d * sun).sum(-1), pg)
    for k in range(steps):
        t = t0 + (k + 0.5) * dt
        p = o + t[..., None] * d
        st = g.sample(sigma_t, p)
        ts = g.sample(Tsun, p)
        f = g.sample(phi, p)
        a = np.exp(-st * dt)
        w = T * (1 - a) * albedo  # integral of T sigma_s over the step / sigma_t * sigma_s
        Lss += w * ts * ph
        if F is not None and vmf:
            # The fluence's angular spread: von Mises-Fisher with the flux's mean cosine
            # (Minerbo's maximum-entropy closure), convolved with HG(g): mean cosine r g.
            Fc = [g.sample(F[..., c], p) for c in range(3)]
            Fn = np.sqrt(sum(x * x for x in Fc))
            mu = sum(Fc[c] * (-d[..., c]) for c in range(3)) / np.maximum(Fn, 1e-30)
            A = np.clip(Fn / np.maximum(f, 1e-30), 0, vmf_cap) * pg * fscale
            kap = A * (3 - A * A) / (1 - A * A)
            lobe = np.where(kap > 1e-4, kap / (2 * np.pi * (1 - np.exp(-2 * kap) + 1e-30)) * np.exp(kap * (mu - 1)), 1 / (4 * np.pi))
            f = f * lobe * 4 * np.pi
        elif F is not None:
            fw = sum(g.sample(F[..., c], p) * (-d[..., c]) for c in range(3))
            f = np.maximum(f + 3 * pg * fscale * fw, 0)
        Lms += w * f / (4 * np.pi)
        T *= a
    red = lambda im: im.reshape(H, ss, W, ss).mean(axis=(1, 3))
    return red(Lss), red(Lms)


def main():
    want = sys.argv[1:] 
    res = []
    for sc in scenes():
        if want and sc["name"] not in want:
            continue
        t = time.time()
        dens = np.load(ROOT + sc["set"] + "/" + sc["density_file"])
        g = Grid(dens, sc["domain_min"], sc["domain_max"])
        sigma_t = g.d * sc["sigma_t_scale"]
        sun = np.array(sc["sun_dir"], float)
        sun /= np.linalg.norm(sun)
        Tsun = sun_transmittance(g, sigma_t, sun)
        ref_s = read_exr(ROOT + sc["set"] + "/" + sc["name"] + "_single.exr")
        ref_m = read_exr(ROOT + sc["set"] + "/" + sc["name"] + "_multi.exr")
        out = {"name": sc["name"]}
        import os
        variants = {"fld": dict(), "fld_iso": dict(aniso=False), "diff": dict(limiter=False), "half": dict(fmax=0.5), "quarter": dict(fmax=0.25), "casc": dict(), "casc_half": dict(base=1), "casc_long": dict(iters=200), "casc_p1": dict(), "casc_nc1": dict(levels=1, iters=100, cap=True, classical=True, clip=False), "casc_om1": dict(levels=1, iters=100, cap=True, classical=True, omega=0.67, every=5), "casc_c2": dict(levels=2, iters=100, cap=True, classical=True), "casc_c4": dict(levels=4, iters=100, cap=True, classical=True), "casc_c1": dict(levels=1, iters=100, cap=True, classical=True), "casc_e10": dict(levels=2, iters=150, cap=True, every=10), "casc_e10l3": dict(levels=3, iters=100, cap=True, every=10), "casc_e10l4": dict(levels=4, iters=100, cap=True, every=10), "casc_l2cap": dict(levels=2, iters=150, cap=True), "casc_l2om": dict(levels=2, iters=150, omega=0.8), "casc_l3cap": dict(levels=3, iters=100, cap=True, omega=0.8), "casc_hl": dict(base=1, iters=150), "casc_l2": dict(levels=2, iters=150), "casc_p1h": dict(), "half_vmf": dict(fmax=0.5), "half_vmf0.5": dict(fmax=0.5), "half_vmf0.7": dict(fmax=0.5)}
        for label in os.environ.get("VARIANTS", "fld").split(","):
            if label not in variants and "_vmf" in label:
                variants[label] = dict(fmax=0.5)
            if label.startswith("tl"):
                variants[label] = dict(fmax=0.5, total=True)
        for label in os.environ.get("VARIANTS", "fld").split(","):
            kw = variants[label]
            if label.startswith("casc"):
                phi = solve_cascade(g, sigma_t, sc["albedo"], sc["phase_g"], Tsun, sun, **kw)
            else:
                phi = solve_fld(g, sigma_t, sc["albedo"], sc["phase_g"], Tsun, sun, **kw)
            F = None
            if label.endswith("_p1") or label.endswith("_p1h") or "_vmf" in label:
                h = g.h
                gz, gy, gx = np.gradient(phi, h[2], h[1], h[0])
                R = np.sqrt(gx**2 + gy**2 + gz**2) / np.maximum(phi, 1e-30)
                sig_tr = sigma_t * (1 - sc["phase_g"] * sc["albedo"])
                Q = sc["albedo"] * sigma_t * Tsun
                S1 = sc["phase_g"] * Q[..., None] * (-sun)
                if label.startswith("tl"):
                    G = 3 * S1 - np.stack([gx, gy, gz], -1)
                    R = np.sqrt((G * G).sum(-1)) / np.maximum(phi, 1e-30)
                D = 1.0 / np.sqrt((3 * sig_tr) ** 2 + (R / 0.5) ** 2 + 1e-30)
                if "_vmfs" in label:
                    # only the forward-scattering drive of the flux (3 D S1), not diffusion's -D grad phi
                    F = D[..., None] * 3 * S1
                else:
                    F = D[..., None] * (3 * S1 - np.stack([gx, gy, gz], -1))
            vm = "_vmf" in label
            tail = label.split("_vmf")[1].lstrip("s") if vm else ""
            cap = sc["phase_g"] if tail == "g" else (float(tail) if tail else 0.99)
            Ls, Lm = render(sc, g, sigma_t, Tsun, phi, F=F, fscale=0.5 if label.endswith("_p1h") else 1.0, vmf=vm, vmf_cap=cap)
            if "ss" not in out:
                out["ss"] = np.abs(Ls - ref_s).sum() / ref_s.sum()
                out["ss_only"] = np.abs(Ls - ref_m).sum() / ref_m.sum()
            out[label] = np.abs(Ls + Lm - ref_m).sum() / ref_m.sum()
            out[label + "_energy"] = (Ls + Lm).sum() / ref_m.sum()
            out[label + "_ms"] = np.abs(Lm - (ref_m - ref_s)).sum() / ref_m.sum()
        out["s"] = time.time() - t
        print({k: (round(v, 4) if isinstance(v, float) else v) for k, v in out.items()}, flush=True)
        res.append(out)


if __name__ == "__main__":
    main()
