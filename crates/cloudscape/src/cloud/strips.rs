//! The march target's layout for a software rasterizer's threads.
//!
//! lavapipe (Mesa's `llvmpipe`) bins a render target into 64 x 64 tiles (`TILE_SIZE` in
//! `lp_rast.h`) and shades each tile on one of its threads. The march target of a reduced
//! resolution under a temporal subset is small: at a quarter of a 640 x 360 output under a 2 x 2
//! subset, 80 x 45 rays, two tiles 64 and 16 columns wide, so one thread marched 80% of the rays
//! while the other waited. Under temporal reuse the resolve reads the march target one cell at a
//! time (`march_texel` in `shaders/cloud.wgsl`), so the grid's columns can be laid out in strips,
//! each in a tile of its own, drawn under one scissor each: the threads then share the rays.
//! On a GPU the layout changes nothing but the order of the rays.

/// The march target's layout: the march grid's columns in `count` strips of `width` columns,
/// strip s starting at target column s * `pitch` (`march_strips` in `shaders/cloud.wgsl`); the
/// grid as it is where `width == pitch`. Strips of at least [`MARCH_STRIP_MIN`] columns, about
/// [`MARCH_STRIPS`] of them where the target is wide enough; as they are without temporal reuse
/// (the composite then filters the march target itself) and where a strip would be a tile wide.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct MarchStrips {
    pub(super) width: u32,
    pub(super) pitch: u32,
    pub(super) count: u32,
}

/// The strips' pitch: lavapipe's tile side (`TILE_SIZE` in Mesa's `lp_rast.h`).
const MARCH_STRIP_PITCH: u32 = 64;
/// The fewest columns in a strip (a multiple of the 4 x 4 blocks lavapipe shades).
const MARCH_STRIP_MIN: u32 = 8;
/// The strips aimed at (more than any CPU's rasterizer threads need to balance).
const MARCH_STRIPS: u32 = 16;

impl MarchStrips {
    /// The march grid as it is.
    fn identity(grid_width: u32) -> Self {
        Self { width: MARCH_STRIP_PITCH, pitch: MARCH_STRIP_PITCH, count: grid_width.div_ceil(MARCH_STRIP_PITCH) }
    }

    /// The layout of a march grid `grid_width` cells wide in a target `target_width` texels
    /// wide (at least the grid's width); `strips`: under temporal reuse.
    pub(super) fn new(grid_width: u32, target_width: u32, strips: bool) -> Self {
        if !strips {
            return Self::identity(grid_width);
        }
        let mut width = grid_width.div_ceil(MARCH_STRIPS).next_multiple_of(4).max(MARCH_STRIP_MIN);
        loop {
            if width >= MARCH_STRIP_PITCH {
                return Self::identity(grid_width);
            }
            let count = grid_width.div_ceil(width);
            if MARCH_STRIP_PITCH * (count - 1) + width <= target_width {
                return Self { width, pitch: MARCH_STRIP_PITCH, count };
            }
            width *= 2;
        }
    }

    /// The target columns `[x0, x1)` of strip `s` for a grid `grid_width` cells wide.
    pub(super) fn columns(&self, s: u32, grid_width: u32) -> (u32, u32) {
        let first = s * self.width;
        let x0 = s * self.pitch;
        (x0, x0 + self.width.min(grid_width - first))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every grid column lands in exactly one strip, each strip inside one tile, the strips
    /// inside the target, all but the last the same width; 640 x 360 at a quarter resolution
    /// under a 2 x 2 subset gets ten strips of eight columns; the grid stays as it is without
    /// temporal reuse or where a strip would be a tile wide.
    #[test]
    fn strips_share_the_grid_between_tiles() {
        for (grid, target) in [(80, 640), (20, 160), (40, 160), (160, 640), (160, 1280), (320, 640), (640, 640), (7, 8)]
        {
            let s = MarchStrips::new(grid, target, true);
            let mut covered = 0;
            for k in 0..s.count {
                let (x0, x1) = s.columns(k, grid);
                assert!(x1 <= target, "{grid} in {target}: strip {k} ends at {x1}");
                assert!(x0 / MARCH_STRIP_PITCH == (x1 - 1) / MARCH_STRIP_PITCH || s.width == s.pitch);
                if k + 1 < s.count {
                    assert_eq!(x1 - x0, s.width);
                }
                covered += x1 - x0;
            }
            assert_eq!(covered, grid, "{grid} in {target}: {s:?}");
        }
        assert_eq!(MarchStrips::new(80, 640, true), MarchStrips { width: 8, pitch: 64, count: 10 });
        assert_eq!(MarchStrips::new(80, 640, false).width, MarchStrips::new(80, 640, false).pitch);
        let wide = MarchStrips::new(640, 640, true);
        assert_eq!(wide.width, wide.pitch);
    }
}
