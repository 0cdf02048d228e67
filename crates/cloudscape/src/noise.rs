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
