//! A tileable blue-noise texture, made on the CPU by void and cluster (Ulichney, "The
//! void-and-cluster method for dither array generation", SPIE 1993).
//!
//! Each pixel gets a rank; neighbouring ranks are far apart, so the noise has little
//! low-frequency energy and, used as the per-pixel offset of the ray-march samples, hides
//! banding with a finer, less visible grain than white noise. The texture is deterministic.

use std::sync::OnceLock;

/// Side of the tile in pixels.
pub const SIZE: usize = 64;
const SIGMA: f32 = 1.5;
const RADIUS: i32 = 5;

struct Energy {
    kernel: Vec<f32>,
    values: Vec<f32>,
}

impl Energy {
    fn new() -> Self {
        let side = (2 * RADIUS + 1) as usize;
        let mut kernel = vec![0.0; side * side];
        for y in -RADIUS..=RADIUS {
            for x in -RADIUS..=RADIUS {
                kernel[((y + RADIUS) as usize) * side + (x + RADIUS) as usize] =
                    (-((x * x + y * y) as f32) / (2.0 * SIGMA * SIGMA)).exp();
            }
        }
        Self { kernel, values: vec![0.0; SIZE * SIZE] }
    }

    fn splat(&mut self, index: usize, sign: f32) {
        let (px, py) = ((index % SIZE) as i32, (index / SIZE) as i32);
        let side = (2 * RADIUS + 1) as usize;
        for y in -RADIUS..=RADIUS {
            for x in -RADIUS..=RADIUS {
                let tx = (px + x).rem_euclid(SIZE as i32) as usize;
                let ty = (py + y).rem_euclid(SIZE as i32) as usize;
                self.values[ty * SIZE + tx] +=
                    sign * self.kernel[((y + RADIUS) as usize) * side + (x + RADIUS) as usize];
            }
        }
    }
}

fn tightest_cluster(energy: &Energy, on: &[bool]) -> usize {
    (0..on.len()).filter(|&i| on[i]).max_by(|&a, &b| energy.values[a].total_cmp(&energy.values[b])).unwrap_or(0)
}

fn largest_void(energy: &Energy, on: &[bool]) -> usize {
    (0..on.len()).filter(|&i| !on[i]).min_by(|&a, &b| energy.values[a].total_cmp(&energy.values[b])).unwrap_or(0)
}

fn generate() -> Vec<f32> {
    let n = SIZE * SIZE;
    // Initial pattern: a tenth of the pixels, from a fixed-seed hash.
    let mut on = vec![false; n];
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut placed = 0;
    while placed < n / 10 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let i = (state % n as u64) as usize;
        if !on[i] {
            on[i] = true;
            placed += 1;
        }
    }
    let mut energy = Energy::new();
    for (i, _) in on.iter().enumerate().filter(|(_, on)| **on) {
        energy.splat(i, 1.0);
    }
    // Relax: move the tightest cluster into the largest void until it stays put.
    for _ in 0..n {
        let cluster = tightest_cluster(&energy, &on);
        on[cluster] = false;
        energy.splat(cluster, -1.0);
        let void = largest_void(&energy, &on);
        on[void] = true;
        energy.splat(void, 1.0);
        if void == cluster {
            break;
        }
    }
    let mut rank = vec![0usize; n];
    // Phase 1: rank the initial points by removing tightest clusters.
    let (initial_on, initial_energy) = (on.clone(), energy.values.clone());
    let ones = on.iter().filter(|b| **b).count();
    for r in (0..ones).rev() {
        let cluster = tightest_cluster(&energy, &on);
        on[cluster] = false;
        energy.splat(cluster, -1.0);
        rank[cluster] = r;
    }
    // Phase 2 and 3: fill the largest voids.
    on = initial_on;
    energy.values = initial_energy;
    for r in ones..n {
        let void = largest_void(&energy, &on);
        on[void] = true;
        energy.splat(void, 1.0);
        rank[void] = r;
    }
    rank.iter().map(|&r| (r as f32 + 0.5) / n as f32).collect()
}

/// The tile, row by row: `SIZE * SIZE` values in (0, 1), each rank once.
pub fn tile() -> &'static [f32] {
    static TILE: OnceLock<Vec<f32>> = OnceLock::new();
    TILE.get_or_init(generate)
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_rank_once_and_neighbours_differ() {
        let t = super::tile();
        let n = super::SIZE * super::SIZE;
        let mut sorted: Vec<f32> = t.to_vec();
        sorted.sort_by(f32::total_cmp);
        for (i, v) in sorted.iter().enumerate() {
            assert!((v - (i as f32 + 0.5) / n as f32).abs() < 1.0e-6);
        }
        // Blue noise: horizontally adjacent values are less alike than white noise's
        // (whose mean absolute difference is 1/3).
        let mut diff = 0.0;
        for y in 0..super::SIZE {
            for x in 0..super::SIZE {
                diff += (t[y * super::SIZE + x] - t[y * super::SIZE + (x + 1) % super::SIZE]).abs();
            }
        }
        let mean = diff / n as f32;
        assert!(mean > 0.38, "mean neighbour difference {mean}");
    }
}
