// Cloudscape CloudPass multiple scattering by flux-limited diffusion: the `Diffusion` model of
// `lighting.multiple_scattering.model` (crates/cloudscape/src/cloud/diffusion.rs), computed once
// per change of the density or the lights, as the light volume is.
//
// Light that has scattered once spreads through a thick cloud as a diffusion process. For each
// of up to four directional lights k (irradiance 1, one channel of a vec4 each), the fluence
// phi_k of the light that has scattered at least once obeys the P1 (diffusion) equations
//     div F + sigma_a phi = Q,          F = D (3 S1 - grad phi),
// with Q = sigma_s T_k the once-scattered power per volume (T_k the light's transmittance from
// the domain's boundary) and S1 = g Q w_k its first moment (Henyey-Greenstein mean cosine g, w_k
// the direction the light travels), so that forward scattering pushes the diffusing light on
// into the cloud. The diffusion coefficient is flux-limited (Levermore & Pomraning 1981,
// Larsen's limiter; for clouds: Koerner, Novak, Kutz, Habel & Dachsbacher 2014, "Flux-limited
// diffusion for multiple scattering in participating media", CGF 33(6)):
//     D = 1 / sqrt((3 sigma_tr)^2 + (|grad phi| / (f phi))^2),   sigma_tr = sigma_t (1 - albedo g),
// which is classical diffusion deep inside a cloud and free streaming (|F| = f phi) in clear
// air, where classical diffusion would carry light away without bound. f = 1/2 is the flux of
// a diffuse half-space (Marshak's boundary condition: |F| = phi / 2 where light escapes); with
// f = 1 (free streaming of a beam) the clouds lose a quarter of their light. The domain's faces
// have Marshak's condition too: phi = 0 at 2 D beyond them. The march adds
// sigma_s phi_k / (4 pi) times light k's radiance, spread over directions by a forward lobe:
// the once-scattered light still travels mostly along the light (the forward part of its flux,
// F_s = 3 D S1), so the radiance of the diffusing light is given the maximum-entropy angular
// distribution of that flux (Minerbo 1978: a von Mises-Fisher lobe about the light's direction
// whose mean cosine is r = |F_s| / phi, at most g: light scattered once or more is at most as
// forward as the phase function makes it), and the phase function's
// convolution with it a lobe of mean cosine A = r g (the first Legendre moments multiply). The
// march weighs phi by that lobe, normalized over the sphere (energy is only redistributed):
//     lobe(mu) = 2 kappa exp(kappa (mu - 1)) / (1 - exp(-2 kappa)),  kappa = A (3 - A^2) / (1 - A^2)
// (Banerjee et al. 2005's inverse of the mean cosine), mu the cosine between the view ray and
// the light. cs_store writes A per light. Except for phi's freshest part: the light that has
// scattered only once is distributed as the phase function about the light, exactly, and its
// in-scattering toward the camera is the phase function convolved with itself, nearly a
// Henyey-Greenstein lobe of eccentricity g^2, whose peak toward the light is about three times
// the von Mises-Fisher lobe's of the same mean cosine (views into the sun through thin or
// backlit clouds). Its share of phi, where the cloud around the sample is thick, is the
// collision balance Q / (sigma_t phi) (once-scattered light travels a mean free path before
// its next event), at most 1; the march computes it from its own light transmittance at the
// sample and mixes the two lobes by it (cloud_march.wgsl, fresh_lobe in cloud.wgsl).
// The whole flux F = D (3 S1 - grad phi) as the lobe's
// axis, or the P1 term 3 g F.w, overshoot at the clouds' edges and under a slab lit from above
// (tools/reference/diffusion_prototype.py, README "Validation").
// No constant is fitted: measured against the path tracer in tools/reference/ (README,
// "Validation").
//
// The solve is cascadic (coarse to fine): the levels halve the grid down to a few cells; the
// coarsest is relaxed from zero, and each finer level starts from the coarser solution
// interpolated and is relaxed by red-black Gauss-Seidel sweeps (cs_relax), with the diffusion coefficient
// computed from that starting phi (cs_coefficient, once per level: a coefficient updated
// every sweep from an unconverged phi made the sweeps overshoot); the coarsest level's first
// half of sweeps without the limiter (see CLASSICAL). Sweeps per level: diffusion.rs. Every array holds all levels, each level at its `dims.w`.
//
// cs_source:      the finest level's sigma_t and Q, each the mean over the eight octants of
//                 its cell (Q is concentrated in a sunlit skin thinner than a cell), each
//                 octant's light transmittance from a march to the domain's boundary.
// cs_restrict:    a coarser level's sigma_t and Q: means of the finer level's cells.
// cs_clear:       phi = 0 on the coarsest level.
// cs_prolong:     phi on a level, trilinear from the coarser level's phi.
// cs_coefficient: D from phi (central differences, one-sided at the faces).
// cs_relax:       one colour of a red-black Gauss-Seidel sweep of the finite-volume equations
//                 (harmonic mean of D at the faces), in place in phi_out.
// cs_store:       the finest phi, and the forward lobe's mean cosine A, into the rgba16float
//                 textures the march samples.
// Requires common.wgsl and box_light.wgsl.

// Twin of `DiffusionUniforms` in crates/cloudscape/src/cloud/diffusion.rs.
struct DiffusionUniforms {
    domain_min: vec4<f32>,
    domain_max: vec4<f32>,
    // xyz: unit direction toward directional light k (the first light_count are in use).
    light_dirs: array<vec4<f32>, 4>,
    // This level's cells (xyz) and its first element in the arrays (w).
    dims: vec4<u32>,
    // The level read from: the finer one (cs_restrict) or the coarser one (cs_prolong).
    other: vec4<u32>,
    // This level's cell size in meters (xyz); w: the flux limit f.
    cell: vec4<f32>,
    // Extinction per unit density of the light rays, 1/m.
    extinction: f32,
    albedo: f32,
    // The phase function's mean cosine.
    phase_g: f32,
    light_steps: u32,
    light_count: u32,
    // Upper bound of D in meters (clear air with a flat phi), which keeps the sweeps stable.
    max_coefficient: f32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> d: DiffusionUniforms;
// The same block, read by loop bounds (see `u_cf` in cloud.wgsl).
@group(0) @binding(1) var<uniform> d_cf: DiffusionUniforms;
@group(0) @binding(2) var density_tex: texture_3d<f32>;
@group(0) @binding(3) var density_sampler: sampler;
// sigma_t per cell, every level.
@group(0) @binding(4) var<storage, read_write> sigma: array<f32>;
// Q per cell and light, every level.
@group(0) @binding(5) var<storage, read_write> source: array<vec4<f32>>;
// phi read by this sweep, and written.
@group(0) @binding(6) var<storage, read> phi_in: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> phi_out: array<vec4<f32>>;
// The diffusion coefficient per cell and light.
@group(0) @binding(8) var<storage, read_write> coefficient: array<vec4<f32>>;
@group(0) @binding(9) var fluence_out: texture_storage_3d<rgba16float, write>;
// The forward lobe's mean cosine A per light.
@group(0) @binding(10) var lobe_out: texture_storage_3d<rgba16float, write>;

const PI_4: f32 = 12.566371;

// cs_coefficient without the limiter (classical diffusion): the coarsest level's first sweeps.
// Started from phi = 0, the limiter would see the edge of the lit region as an infinitely
// steep front (|grad phi| / phi unbounded where phi = 0), close clear air to the light and
// converge to a cloud that keeps it (twice to four times the path tracer's light on the
// hold-out's cumulus field); classical diffusion first spreads phi everywhere.
override CLASSICAL: bool = false;

fn cell_index(c: vec3<u32>, dims: vec4<u32>) -> u32 {
    return dims.w + (c.z * dims.y + c.y) * dims.x + c.x;
}

fn density_at(p: vec3<f32>) -> f32 {
    let uvw = (p - d.domain_min.xyz) / (d.domain_max.xyz - d.domain_min.xyz);
    return textureSampleLevel(density_tex, density_sampler, uvw, 0.0).r;
}

// Transmittance of the light rays from p toward direction `dir` to the domain's boundary.
fn light_transmittance(p: vec3<f32>, dir: vec3<f32>) -> f32 {
    return exp(-d.extinction * box_optical_depth(p, dir, d.domain_min.xyz, d.domain_max.xyz, d_cf.light_steps));
}

@compute @workgroup_size(4, 4, 4)
fn cs_source(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id >= d.dims.xyz) {
        return;
    }
    let centre = d.domain_min.xyz + (vec3<f32>(id) + 0.5) * d.cell.xyz;
    var rho = 0.0;
    var q = vec4<f32>(0.0);
    let lights = d_cf.light_count;
    for (var s = 0u; s < 8u; s++) {
        let octant = vec3<f32>(f32(s & 1u), f32((s >> 1u) & 1u), f32((s >> 2u) & 1u)) - 0.5;
        let p = centre + 0.5 * octant * d.cell.xyz;
        let r = density_at(p);
        rho += r;
        for (var k = 0u; k < lights; k++) {
            q[k] += r * light_transmittance(p, d.light_dirs[k].xyz);
        }
    }
    let i = cell_index(id, d.dims);
    sigma[i] = d.extinction * rho / 8.0;
    source[i] = d.albedo * d.extinction * q / 8.0;
}

@compute @workgroup_size(4, 4, 4)
fn cs_restrict(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id >= d.dims.xyz) {
        return;
    }
    var s = 0.0;
    var q = vec4<f32>(0.0);
    var n = 0.0;
    for (var o = 0u; o < 8u; o++) {
        let f = 2u * id + vec3<u32>(o & 1u, (o >> 1u) & 1u, (o >> 2u) & 1u);
        let inside = all(f < d.other.xyz);
        let j = cell_index(min(f, d.other.xyz - 1u), d.other);
        let w = select(0.0, 1.0, inside);
        s += w * sigma[j];
        q += w * source[j];
        n += w;
    }
    let i = cell_index(id, d.dims);
    sigma[i] = s / n;
    source[i] = q / n;
}

@compute @workgroup_size(4, 4, 4)
fn cs_clear(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id >= d.dims.xyz) {
        return;
    }
    phi_out[cell_index(id, d.dims)] = vec4<f32>(0.0);
}

@compute @workgroup_size(4, 4, 4)
fn cs_prolong(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id >= d.dims.xyz) {
        return;
    }
    // This cell's centre in the coarser level's cell coordinates (centres at integers).
    let c = (vec3<f32>(id) + 0.5) * vec3<f32>(d.other.xyz) / vec3<f32>(d.dims.xyz) - 0.5;
    let hi = vec3<i32>(d.other.xyz) - 1;
    let c0f = floor(c);
    let w = c - c0f;
    let c0 = vec3<i32>(c0f);
    var v = vec4<f32>(0.0);
    for (var o = 0u; o < 8u; o++) {
        let b = vec3<u32>(o & 1u, (o >> 1u) & 1u, (o >> 2u) & 1u);
        let at = vec3<u32>(clamp(c0 + vec3<i32>(b), vec3<i32>(0), hi));
        let wb = select(1.0 - w, w, b == vec3<u32>(1u));
        v += wb.x * wb.y * wb.z * phi_in[cell_index(at, d.other)];
    }
    phi_out[cell_index(id, d.dims)] = v;
}

// phi of the neighbour of cell c (this level) along axis a by s (+1 or -1), clamped to the grid.
fn neighbour(c: vec3<u32>, a: u32, s: i32) -> vec3<u32> {
    var n = vec3<i32>(c);
    n[a] = clamp(n[a] + s, 0, i32(d.dims[a]) - 1);
    return vec3<u32>(n);
}

@compute @workgroup_size(4, 4, 4)
fn cs_coefficient(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id >= d.dims.xyz) {
        return;
    }
    let i = cell_index(id, d.dims);
    let p = phi_in[i];
    var g2 = vec4<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        let lo = neighbour(id, a, -1);
        let hi = neighbour(id, a, 1);
        // Distance between the two cells differenced: 2 cells inside, 1 at a face (0 in a
        // one-cell grid).
        let span = f32(hi[a] - lo[a]) * d.cell[a];
        let grad = (phi_in[cell_index(hi, d.dims)] - phi_in[cell_index(lo, d.dims)]) / max(span, 1.0e-6);
        g2 += grad * grad;
    }
    let sigma_tr = sigma[i] * (1.0 - d.albedo * d.phase_g);
    let r = select(sqrt(g2) / max(p, vec4<f32>(1.0e-30)) / d.cell.w, vec4<f32>(0.0), CLASSICAL);
    let k = 3.0 * sigma_tr;
    coefficient[i] = min(1.0 / sqrt(max(vec4<f32>(k * k) + r * r, vec4<f32>(1.0e-30))), vec4<f32>(d.max_coefficient));
}

// Component a (x, y, z) of the light directions, one light per channel.
fn light_axis(a: u32) -> vec4<f32> {
    return vec4<f32>(d.light_dirs[0][a], d.light_dirs[1][a], d.light_dirs[2][a], d.light_dirs[3][a]);
}

// The colour cs_relax updates: the cells with (x + y + z) % 2 == PARITY (red-black
// Gauss-Seidel: a cell's six neighbours have the other colour, so each colour relaxes in place
// from the other's latest values; a sweep is both colours, and converges about twice as fast as
// a Jacobi sweep for the same work).
override PARITY: u32 = 0u;

@compute @workgroup_size(4, 4, 4)
fn cs_relax(@builtin(global_invocation_id) gid: vec3<u32>) {
    // The dispatch covers half of x: this colour's cells only.
    let id = vec3<u32>(2u * gid.x + ((gid.y + gid.z + PARITY) & 1u), gid.y, gid.z);
    if any(id >= d.dims.xyz) {
        return;
    }
    let i = cell_index(id, d.dims);
    let di = coefficient[i];
    let qi = source[i];
    let sig = sigma[i];
    // The exchange with the neighbours (implicit), and the source: Q plus the net flux of its
    // first moment into the cell, which can be negative where forward scattering carries
    // light away faster than the cell's own Q replaces it. That part is made implicit
    // (Patankar 1980, the linearized source term: -S = -(S / phi_old) phi_new), which keeps
    // phi positive without clipping it; clipping would add the light the deficit took
    // away, sweep after sweep (an unconverged solve then ran away to 6x the path tracer's light).
    var num = vec4<f32>(0.0);
    var den = vec4<f32>(sig * (1.0 - d.albedo));
    var src = qi;
    for (var a = 0u; a < 3u; a++) {
        let h = d.cell[a];
        // The first moment of the once-scattered light along this axis (the light travels
        // away from the light, along -light_dirs).
        let s1 = -d.phase_g * light_axis(a);
        for (var side = 0u; side < 2u; side++) {
            let s = select(-1, 1, side == 1u);
            let nb = neighbour(id, a, s);
            let inside = nb[a] != id[a];
            let j = cell_index(nb, d.dims);
            let dn = coefficient[j];
            let df = 2.0 * di * dn / max(di + dn, vec4<f32>(1.0e-30));
            // Interior face: exchange with the neighbour, and the source's own flux out
            // through it.
            let c = df / (h * h);
            let flux_out = 3.0 * df * s1 * 0.5 * (qi + source[j]) * f32(s) / h;
            // Boundary face (Marshak): phi falls to 0 at 2 D beyond it.
            let cb = di / (h * (0.5 * h + 2.0 * di));
            let flux_b = 3.0 * di * s1 * qi * f32(s) / h * (0.5 * h) / (0.5 * h + 2.0 * di);
            num += select(vec4<f32>(0.0), c * phi_out[j], inside);
            src -= select(flux_b, flux_out, inside);
            den += select(cb, c, inside);
        }
    }
    let p = phi_out[i];
    num += max(src, vec4<f32>(0.0));
    den += max(-src, vec4<f32>(0.0)) / max(p, vec4<f32>(1.0e-30));
    phi_out[i] = num / max(den, vec4<f32>(1.0e-30));
}

@compute @workgroup_size(4, 4, 4)
fn cs_store(@builtin(global_invocation_id) id: vec3<u32>) {
    if any(id >= d.dims.xyz) {
        return;
    }
    let i = cell_index(id, d.dims);
    let phi = phi_in[i];
    textureStore(fluence_out, vec3<i32>(id), phi / PI_4);
    // The forward part of the flux, 3 D g Q, against phi (zero where no light diffuses), at
    // most g: in a cloud's sunlit skin the diffusion flux outruns phi, while the light there
    // has scattered once, with the phase function's mean cosine g.
    let g = max(d.phase_g, 0.0);
    let forward = 3.0 * coefficient[i] * g * source[i];
    let ratio = min(forward / max(phi, vec4<f32>(1.0e-30)), vec4<f32>(g));
    textureStore(lobe_out, vec3<i32>(id), select(vec4<f32>(0.0), ratio * g, phi > vec4<f32>(0.0)));
}
