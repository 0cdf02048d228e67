//! Hashing shared by the CPU side of the noise passes (the density and the terrain): a seed
//! becomes an offset in noise space, so that two seeds sample unrelated parts of the same
//! noise functions (`shaders/noise.wgsl`). SplitMix64 (Steele, Lea and Flood, *Fast Splittable
//! Pseudorandom Number Generators*, OOPSLA 2014).

/// Maps a seed to a noise-space offset in [0, 256)^3 (SplitMix64 mixing).
pub(crate) fn seed_offset(seed: u32) -> [f32; 3] {
    let mut state = seed as u64 ^ 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        // 16 bits of integer part and 8 of fraction keep f32 noise coordinates exact enough.
        ((z >> 40) as f32) / 65536.0
    };
    [next(), next(), next()]
}

/// 3D simplex noise, the CPU twin of `simplex3` in `shaders/noise.wgsl` (Gustavson and
/// McEwan's "Efficient computational noise in GLSL", the Ashima Arts version), in f32 like the
/// shader: the value in about [-1, 1].
pub(crate) fn simplex3(v: glam::Vec3) -> f32 {
    use glam::{Vec3, Vec4};
    let mod289_3 = |x: Vec3| x - (x * (1.0 / 289.0)).floor() * 289.0;
    let mod289_4 = |x: Vec4| x - (x * (1.0 / 289.0)).floor() * 289.0;
    let permute = |x: Vec4| mod289_4(((x * 34.0) + 10.0) * x);
    let step3 = |edge: Vec3, x: Vec3| Vec3::select(x.cmplt(edge), Vec3::ZERO, Vec3::ONE);
    let (cx, cy) = (1.0 / 6.0, 1.0 / 3.0);
    let mut i = (v + Vec3::splat(v.dot(Vec3::splat(cy)))).floor();
    let x0 = v - i + Vec3::splat(i.dot(Vec3::splat(cx)));
    let g = step3(Vec3::new(x0.y, x0.z, x0.x), x0);
    let l = Vec3::ONE - g;
    let lzxy = Vec3::new(l.z, l.x, l.y);
    let i1 = g.min(lzxy);
    let i2 = g.max(lzxy);
    let x1 = x0 - i1 + Vec3::splat(cx);
    let x2 = x0 - i2 + Vec3::splat(cy);
    let x3 = x0 - Vec3::splat(0.5);
    i = mod289_3(i);
    let p = permute(
        permute(
            permute(Vec4::splat(i.z) + Vec4::new(0.0, i1.z, i2.z, 1.0))
                + Vec4::splat(i.y)
                + Vec4::new(0.0, i1.y, i2.y, 1.0),
        ) + Vec4::splat(i.x)
            + Vec4::new(0.0, i1.x, i2.x, 1.0),
    );
    let n_ = 0.142_857_15_f32; // the shader's 0.142857142857 in f32
                               // ns = n_ * D.wyz - D.xzx with D = (0, 0.5, 1, 2)
    let ns = Vec3::new(n_ * 2.0 - 0.0, n_ * 0.5 - 1.0, n_ * 1.0 - 0.0);
    let j = p - 49.0 * (p * ns.z * ns.z).floor();
    let x_ = (j * ns.z).floor();
    let y_ = (j - 7.0 * x_).floor();
    let x = x_ * ns.x + Vec4::splat(ns.y);
    let y = y_ * ns.x + Vec4::splat(ns.y);
    let h = Vec4::ONE - x.abs() - y.abs();
    let b0 = Vec4::new(x.x, x.y, y.x, y.y);
    let b1 = Vec4::new(x.z, x.w, y.z, y.w);
    let s0 = b0.floor() * 2.0 + Vec4::ONE;
    let s1 = b1.floor() * 2.0 + Vec4::ONE;
    let sh = -Vec4::select(Vec4::ZERO.cmplt(h), Vec4::ZERO, Vec4::ONE);
    let a0 = Vec4::new(b0.x, b0.z, b0.y, b0.w) + Vec4::new(s0.x, s0.z, s0.y, s0.w) * Vec4::new(sh.x, sh.x, sh.y, sh.y);
    let a1 = Vec4::new(b1.x, b1.z, b1.y, b1.w) + Vec4::new(s1.x, s1.z, s1.y, s1.w) * Vec4::new(sh.z, sh.z, sh.w, sh.w);
    let mut p0 = Vec3::new(a0.x, a0.y, h.x);
    let mut p1 = Vec3::new(a0.z, a0.w, h.y);
    let mut p2 = Vec3::new(a1.x, a1.y, h.z);
    let mut p3 = Vec3::new(a1.z, a1.w, h.w);
    let norm = Vec4::splat(1.792_842_9) - 0.853_734_7 * Vec4::new(p0.dot(p0), p1.dot(p1), p2.dot(p2), p3.dot(p3));
    p0 *= norm.x;
    p1 *= norm.y;
    p2 *= norm.z;
    p3 *= norm.w;
    let m = (Vec4::splat(0.5) - Vec4::new(x0.dot(x0), x1.dot(x1), x2.dot(x2), x3.dot(x3))).max(Vec4::ZERO);
    let m2 = m * m;
    let m4 = m2 * m2;
    let pdotx = Vec4::new(p0.dot(x0), p1.dot(x1), p2.dot(x2), p3.dot(x3));
    105.0 * m4.dot(pdotx)
}
