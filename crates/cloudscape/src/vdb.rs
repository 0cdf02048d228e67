//! An OpenVDB reader for density grids: one scalar grid of a `.vdb` file, densified.
//!
//! Algorithm: the file is read as OpenVDB 6–11 write it (file format versions 222 and later:
//! per-grid compression and node-mask compression), following the layout of OpenVDB's
//! `io/Archive.cc` (header, grid descriptors), `math/Maps.h` (transforms), `tree/RootNode.h`,
//! `tree/InternalNode.h`, `tree/LeafNode.h` (topology, then leaf buffers) and
//! `io/Compression.h` (`readCompressedValues`: active-mask compression with up to two
//! inactive values, then Blosc, zlib or no compression). The tree is the standard 5-4-3 one
//! (`Tree_float_5_4_3`, `Tree_double_5_4_3`, and floats saved as half: `..._HalfFloat`).
//!
//! The dense box is the grid's active voxel bounding box (active voxels and active tiles, as
//! `evalActiveVoxelBoundingBox`), and every voxel in it holds what OpenVDB's `getValue` returns
//! there: a leaf's value, active or not, else the value of the tile that covers it, else the
//! background; the same as `pyopenvdb`'s `copyToArray` over that box. The transform must be a
//! scale and a translation (`UniformScaleMap`, `ScaleMap`, their `...TranslateMap`s,
//! `TranslationMap`, or an `AffineMap` without rotation or shear): index point `ijk` is the
//! voxel's centre, at `ijk * scale + translation` in world space.
//!
//! Blosc (the compressor OpenVDB uses when built with it: LZ4 with byte shuffle) is decoded
//! here after the Blosc 1 chunk format (a 16-byte header, block starts, a stream per byte of
//! the type when the block was split, then unshuffle), with `lz4_flex` for LZ4 and `flate2` for
//! zlib. Everything read is checked against the file's length; a short or malformed file is an
//! error, never a panic.

use std::io::Read as _;

/// The grid read from a file, densified over its active box, `[z][y][x]` (x fastest).
#[derive(Debug)]
pub(crate) struct VdbGrid {
    /// Voxels on x, y and z.
    pub size: [u32; 3],
    pub data: Vec<f32>,
    /// World-space box the voxels fill (voxel centres at `min + (i + 0.5) / n * (max - min)`).
    pub min: [f64; 3],
    pub max: [f64; 3],
}

type R<T> = std::result::Result<T, String>;

/// A grid, or the size of an active box larger than the limit (`Err` of the inner result).
pub(crate) type Sized = std::result::Result<VdbGrid, [u64; 3]>;

const MAGIC: u64 = 0x5644_4220;
/// Per-grid compression flags and node-mask compression (OpenVDB 2.0, 2013).
const VERSION_NODE_MASK_COMPRESSION: u32 = 222;
/// The most voxels a densified grid may have (512³: 512 MiB of floats, 1 GiB as the
/// renderer's half-float texels).
const MAX_VOXELS: u64 = 1 << 27;
/// The most tiles kept (each a few bytes in a compressed file, 24 here).
const MAX_TILES: usize = 1 << 22;
const COMPRESS_ZIP: u32 = 0x1;
const COMPRESS_ACTIVE_MASK: u32 = 0x2;
const COMPRESS_BLOSC: u32 = 0x4;

/// A cursor over the file's bytes whose reads fail, naming what they read, past the end.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &str) -> R<&'a [u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or_else(|| {
            format!("truncated: {what} needs {n} bytes at offset {}, the file has {}", self.at, self.bytes.len())
        })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self, what: &str) -> R<u8> {
        Ok(self.take(1, what)?[0])
    }
    fn u32(&mut self, what: &str) -> R<u32> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().unwrap_or_default()))
    }
    fn i32(&mut self, what: &str) -> R<i32> {
        Ok(self.u32(what)? as i32)
    }
    fn i64(&mut self, what: &str) -> R<i64> {
        Ok(i64::from_le_bytes(self.take(8, what)?.try_into().unwrap_or_default()))
    }
    fn f64(&mut self, what: &str) -> R<f64> {
        Ok(f64::from_bits(self.i64(what)? as u64))
    }
    fn vec3d(&mut self, what: &str) -> R<[f64; 3]> {
        Ok([self.f64(what)?, self.f64(what)?, self.f64(what)?])
    }
    fn coord(&mut self, what: &str) -> R<[i32; 3]> {
        Ok([self.i32(what)?, self.i32(what)?, self.i32(what)?])
    }
    fn string(&mut self, what: &str) -> R<String> {
        let n = self.u32(what)? as usize;
        Ok(String::from_utf8_lossy(self.take(n, what)?).into_owned())
    }
    /// A node mask of `bits` bits (64-bit words).
    fn mask(&mut self, bits: usize, what: &str) -> R<Vec<u64>> {
        Ok(self
            .take(bits / 8, what)?
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().unwrap_or_default()))
            .collect())
    }
}

fn bit(mask: &[u64], i: usize) -> bool {
    mask[i >> 6] >> (i & 63) & 1 == 1
}

fn count_on(mask: &[u64]) -> usize {
    mask.iter().map(|w| w.count_ones() as usize).sum()
}

/// How the values of a grid are stored.
#[derive(Clone, Copy)]
struct Format {
    compression: u32,
    /// Bytes per stored value: 2 (half), 4 (float) or 8 (double).
    stored: usize,
    /// Bytes per value in memory (for the inactive values and tiles, which are never halved).
    full: usize,
    background: f32,
}

impl Format {
    fn value(&self, b: &[u8]) -> f32 {
        match b.len() {
            2 => half::f16::from_le_bytes([b[0], b[1]]).to_f32(),
            4 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            _ => f64::from_le_bytes(b[..8].try_into().unwrap_or_default()) as f32,
        }
    }
    fn full_value(&self, c: &mut Cursor, what: &str) -> R<f32> {
        Ok(self.value(c.take(self.full, what)?))
    }
}

/// `io::readData`: `count` values of `width` bytes, Blosc-, zlib- or not compressed.
fn read_data(c: &mut Cursor, f: &Format, count: usize, width: usize, what: &str) -> R<Vec<u8>> {
    let bytes = count * width;
    if f.compression & (COMPRESS_BLOSC | COMPRESS_ZIP) == 0 {
        return Ok(c.take(bytes, what)?.to_vec());
    }
    // A negative size: the values follow uncompressed.
    let n = c.i64(what)?;
    if n <= 0 {
        let raw = n.unsigned_abs() as usize;
        if raw != bytes {
            return Err(format!("{what}: {raw} bytes of uncompressed values where {bytes} were expected"));
        }
        return Ok(c.take(raw, what)?.to_vec());
    }
    let packed = c.take(n as usize, what)?;
    let out = if f.compression & COMPRESS_BLOSC != 0 {
        blosc_decompress(packed, bytes).map_err(|e| format!("{what}: Blosc: {e}"))?
    } else {
        let mut out = Vec::with_capacity(bytes);
        flate2::read::ZlibDecoder::new(packed)
            .take(bytes as u64 + 1)
            .read_to_end(&mut out)
            .map_err(|e| format!("{what}: zlib: {e}"))?;
        out
    };
    if out.len() != bytes {
        return Err(format!("{what}: {} bytes decompressed where {bytes} were expected", out.len()));
    }
    Ok(out)
}

/// `io::readCompressedValues`: the `size` values of a node whose value mask is `mask`.
fn read_values(c: &mut Cursor, f: &Format, size: usize, mask: &[u64], what: &str) -> R<Vec<f32>> {
    // What the node stores besides the values (io::Compression.h's metadata codes).
    let meta = c.u8(what)?;
    if meta > 6 {
        return Err(format!("{what}: unknown value-compression code {meta}"));
    }
    // Code 0: inactive values are the background; every other code starts from -background
    // for the values whose selection bit is off (io/Compression.h).
    let mut inactive0 = if meta == 0 { f.background } else { -f.background };
    let mut inactive1 = f.background;
    if matches!(meta, 2 | 4 | 5) {
        inactive0 = f.full_value(c, what)?;
        if meta == 5 {
            inactive1 = f.full_value(c, what)?;
        }
    }
    let selection = if matches!(meta, 3..=5) { Some(c.mask(size, what)?) } else { None };
    let masked = f.compression & COMPRESS_ACTIVE_MASK != 0 && meta != 6;
    let count = if masked { count_on(mask) } else { size };
    // HalfWriter writes nothing at all for no values (writeData writes an empty chunk).
    let raw = if count == 0 && f.stored == 2 { Vec::new() } else { read_data(c, f, count, f.stored, what)? };
    let values: Vec<f32> = raw.chunks_exact(f.stored).map(|b| f.value(b)).collect();
    if count == size {
        return Ok(values);
    }
    let mut next = values.into_iter();
    Ok((0..size)
        .map(|i| {
            if bit(mask, i) {
                next.next().unwrap_or(f.background)
            } else if selection.as_ref().is_some_and(|s| bit(s, i)) {
                inactive1
            } else {
                inactive0
            }
        })
        .collect())
}

/// A constant region: a tile of the root or of an internal node.
struct Tile {
    origin: [i32; 3],
    side: i32,
    value: f32,
    active: bool,
}

struct Leaf {
    origin: [i32; 3],
    mask: Vec<u64>,
}

/// The tree's topology as read: tiles from the shallowest (root, then the 32³ nodes', then the
/// 16³ nodes'), then the leaves in the order their buffers follow.
#[derive(Default)]
struct Topology {
    tiles: [Vec<Tile>; 3],
    leaves: Vec<Leaf>,
}

impl Topology {
    fn tile_count(&self) -> usize {
        self.tiles.iter().map(Vec::len).sum()
    }
}

/// `InternalNode::readTopology` for the level-`level` node (2: 32³ children of 128³, 1: 16³
/// children of 8³) at `origin`.
fn read_internal(c: &mut Cursor, f: &Format, origin: [i32; 3], level: usize, t: &mut Topology) -> R<()> {
    let log2 = if level == 2 { 5 } else { 4 };
    let child_log2 = if level == 2 { 7 } else { 3 };
    let n = 1usize << (3 * log2);
    let what = if level == 2 { "a 32³ internal node" } else { "a 16³ internal node" };
    let children = c.mask(n, what)?;
    let active = c.mask(n, what)?;
    let values = read_values(c, f, n, &active, what)?;
    let at = |i: usize| {
        let d = (1usize << log2) - 1;
        [
            origin[0] + (((i >> (2 * log2)) & d) << child_log2) as i32,
            origin[1] + (((i >> log2) & d) << child_log2) as i32,
            origin[2] + ((i & d) << child_log2) as i32,
        ]
    };
    for (i, &value) in values.iter().enumerate() {
        if !bit(&children, i) && (bit(&active, i) || value != f.background) {
            if t.tile_count() >= MAX_TILES {
                return Err(format!("more than {MAX_TILES} tiles"));
            }
            t.tiles[3 - level].push(Tile { origin: at(i), side: 1 << child_log2, value, active: bit(&active, i) });
        }
    }
    for i in (0..n).filter(|&i| bit(&children, i)) {
        if level == 2 {
            read_internal(c, f, at(i), 1, t)?;
        } else {
            t.leaves.push(Leaf { origin: at(i), mask: c.mask(512, "a leaf")? });
        }
    }
    Ok(())
}

/// Reads the grid of `bytes` (a whole `.vdb` file) to use as density, densified over its
/// active box. `max_side` bounds each side of that box before any of it is allocated.
pub(crate) fn read(bytes: &[u8], max_side: u32) -> R<Sized> {
    let mut c = Cursor { bytes, at: 0 };
    if bytes.len() < 8 || u64::from_le_bytes(bytes[..8].try_into().unwrap_or_default()) != MAGIC {
        return Err("not an OpenVDB file (no \" BDV\" magic)".into());
    }
    c.at = 8;
    let version = c.u32("the file version")?;
    if version < VERSION_NODE_MASK_COMPRESSION {
        return Err(format!(
            "file format version {version} is older than this reader (222, OpenVDB 2.0): resave it with a newer OpenVDB"
        ));
    }
    let _library = (c.u32("the library version")?, c.u32("the library version")?);
    let has_offsets = c.u8("the header")? != 0;
    c.take(36, "the file's UUID")?;
    if !has_offsets {
        return Err("the file has no grid offsets (written as a stream): resave it as a file".into());
    }
    // File-level metadata: name, type name, then the value's bytes.
    let entries = c.i32("the file metadata")?;
    for _ in 0..entries.max(0) {
        c.string("the file metadata")?;
        c.string("the file metadata")?;
        let n = c.u32("the file metadata")? as usize;
        c.take(n, "the file metadata")?;
    }
    let grids = c.i32("the grid count")?;
    let mut found = Vec::new();
    let mut chosen: Option<(String, String, i64)> = None;
    for _ in 0..grids.max(0) {
        let name = c.string("a grid descriptor")?;
        let name = name.split('\u{1e}').next().unwrap_or("").to_string();
        let kind = c.string("a grid descriptor")?;
        let instance_of = c.string("a grid descriptor")?;
        let grid_at = c.i64("a grid descriptor")?;
        let _blocks_at = c.i64("a grid descriptor")?;
        let end = c.i64("a grid descriptor")?;
        let usable = matches!(
            kind.as_str(),
            "Tree_float_5_4_3" | "Tree_float_5_4_3_HalfFloat" | "Tree_double_5_4_3" | "Tree_double_5_4_3_HalfFloat"
        ) && instance_of.is_empty();
        if instance_of.is_empty() {
            found.push(format!("{name:?} ({kind})"));
        } else {
            found
                .push(format!("{name:?} (an instance of {instance_of:?}, not read: save the file without instancing)"));
        }
        // The grid named "density", else the first scalar grid.
        let better = match &chosen {
            None => true,
            Some((n, ..)) => name == "density" && n != "density",
        };
        if usable && better {
            chosen = Some((name.clone(), kind.clone(), grid_at));
        }
        if end <= c.at as i64 || end as usize > bytes.len() {
            return Err(format!("truncated: grid {name:?} ends at offset {end}, the file has {} bytes", bytes.len()));
        }
        c.at = end as usize;
    }
    let Some((name, kind, grid_at)) = chosen else {
        return Err(format!(
            "no scalar grid to use as density (float or double, the standard 5-4-3 tree); the file has {}",
            if found.is_empty() { "no grids".to_string() } else { found.join(", ") }
        ));
    };
    c.at = usize::try_from(grid_at).map_err(|_| format!("grid {name:?} starts at a negative offset"))?;
    read_grid(&mut c, &name, &kind, max_side)
}

fn read_grid(c: &mut Cursor, name: &str, kind: &str, max_side: u32) -> R<Sized> {
    let what = format!("grid {name:?}");
    let compression = c.u32(&what)?;
    // The grid's metadata: its class matters (a level set is a distance, not a density).
    let entries = c.i32(&what)?;
    let mut class = String::from("unknown");
    for _ in 0..entries.max(0) {
        let key = c.string(&what)?;
        let _type_name = c.string(&what)?;
        let n = c.u32(&what)? as usize;
        let value = c.take(n, &what)?;
        if key == "class" {
            class = String::from_utf8_lossy(value).into_owned();
        }
    }
    if class != "fog volume" && class != "unknown" {
        return Err(format!(
            "grid {name:?} is a {class:?} grid: a density grid is a fog volume (convert a level set with \
             OpenVDB's sdfToFogVolume, or Houdini's VDB Convert)"
        ));
    }
    let (scale, translation) = read_transform(c, name)?;
    let double = kind.starts_with("Tree_double");
    let full = if double { 8 } else { 4 };
    let mut f =
        Format { compression, stored: if kind.ends_with("_HalfFloat") { 2 } else { full }, full, background: 0.0 };
    // Tree::readTopology: the buffer count, then the root.
    let buffers = c.i32(&what)?;
    if buffers != 1 {
        return Err(format!("grid {name:?} has {buffers} buffers per leaf; one is supported"));
    }
    f.background = f.full_value(c, "the background")?;
    let tiles = c.u32("the root")? as usize;
    let children = c.u32("the root")? as usize;
    let mut t = Topology::default();
    // The root's table: origins on the 4096-voxel grid, each once (OpenVDB's map), so that its
    // entries are disjoint and no coordinate below them overflows.
    let mut origins = std::collections::BTreeSet::new();
    let mut place = |origin: [i32; 3], what: &str| {
        if origin.iter().any(|v| v & 4095 != 0) || !origins.insert(origin) {
            return Err(format!("{what} at {origin:?}: not on the 4096-voxel grid, or twice"));
        }
        Ok(())
    };
    for _ in 0..tiles {
        let origin = c.coord("a root tile")?;
        let value = f.full_value(c, "a root tile")?;
        let active = c.u8("a root tile")? != 0;
        place(origin, "a root tile")?;
        if t.tile_count() >= MAX_TILES {
            return Err(format!("more than {MAX_TILES} tiles"));
        }
        t.tiles[0].push(Tile { origin, side: 4096, value, active });
    }
    for _ in 0..children {
        let origin = c.coord("a root child")?;
        place(origin, "a root child")?;
        read_internal(c, &f, origin, 2, &mut t)?;
    }
    // The active box: active voxels and active tiles.
    let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
    let mut grow = |p: [i64; 3], q: [i64; 3]| {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(q[a]);
        }
    };
    for tile in t.tiles.iter().flatten().filter(|t| t.active) {
        let o = tile.origin.map(i64::from);
        grow(o, o.map(|v| v + tile.side as i64 - 1));
    }
    for leaf in &t.leaves {
        for i in (0..512).filter(|&i| bit(&leaf.mask, i)) {
            let p = [(i >> 6) & 7, (i >> 3) & 7, i & 7].map(|v| v as i64);
            let p = [0, 1, 2].map(|a| leaf.origin[a] as i64 + p[a]);
            grow(p, p);
        }
    }
    if lo[0] > hi[0] {
        return Err(format!("grid {name:?} has no active voxels"));
    }
    let dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as u64);
    if dims.iter().any(|&d| d > max_side as u64) {
        return Ok(Err(dims));
    }
    if dims.iter().product::<u64>() > MAX_VOXELS {
        return Err(format!(
            "grid {name:?}: its active box is {}x{}x{} voxels, more than {MAX_VOXELS} in all",
            dims[0], dims[1], dims[2]
        ));
    }
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let mut data = vec![f.background; nx * ny * nz];
    // Paint a box of index space, clipped to the active box, with one value.
    let mut fill = |origin: [i32; 3], side: i32, value: f32| {
        let a = [0, 1, 2].map(|k| (origin[k] as i64).max(lo[k]));
        let b = [0, 1, 2].map(|k| (origin[k] as i64 + side as i64 - 1).min(hi[k]));
        if (0..3).any(|k| a[k] > b[k]) {
            return;
        }
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                let row = ((z - lo[2]) as usize * ny + (y - lo[1]) as usize) * nx;
                data[row + (a[0] - lo[0]) as usize..=row + (b[0] - lo[0]) as usize].fill(value);
            }
        }
    };
    // Shallow tiles first: deeper nodes overwrite the regions they refine.
    for tile in t.tiles.iter().flatten() {
        fill(tile.origin, tile.side, tile.value);
    }
    // Tree::readBuffers: each leaf's mask again, then its 512 values, in topology order.
    for leaf in &t.leaves {
        let mask = c.mask(512, "a leaf's values")?;
        let values = read_values(c, &f, 512, &mask, "a leaf's values")?;
        for (i, v) in values.into_iter().enumerate() {
            let p = [
                leaf.origin[0] as i64 + (i >> 6) as i64,
                leaf.origin[1] as i64 + ((i >> 3) & 7) as i64,
                leaf.origin[2] as i64 + (i & 7) as i64,
            ];
            if (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]) {
                data[((p[2] - lo[2]) as usize * ny + (p[1] - lo[1]) as usize) * nx + (p[0] - lo[0]) as usize] = v;
            }
        }
    }
    // Voxel ijk's centre is at ijk * scale + translation; the box reaches half a voxel beyond.
    let min = [0, 1, 2].map(|a| (lo[a] as f64 - 0.5) * scale[a] + translation[a]);
    let max = [0, 1, 2].map(|a| (hi[a] as f64 + 0.5) * scale[a] + translation[a]);
    Ok(Ok(VdbGrid { size: dims.map(|d| d as u32), data, min, max }))
}

/// `Transform::read`: the map's type name, then the map. Returns the scale and translation.
fn read_transform(c: &mut Cursor, name: &str) -> R<([f64; 3], [f64; 3])> {
    let kind = c.string("the transform")?;
    let (scale, translation) = match kind.as_str() {
        // ScaleMap::read: scale, voxel size, inverse scale, 1/scale², 1/(2 scale).
        "ScaleMap" | "UniformScaleMap" => {
            let s = c.vec3d("the transform")?;
            for _ in 0..4 {
                c.vec3d("the transform")?;
            }
            (s, [0.0; 3])
        }
        "ScaleTranslateMap" | "UniformScaleTranslateMap" => {
            let t = c.vec3d("the transform")?;
            let s = c.vec3d("the transform")?;
            for _ in 0..4 {
                c.vec3d("the transform")?;
            }
            (s, t)
        }
        "TranslationMap" => ([1.0; 3], c.vec3d("the transform")?),
        "AffineMap" => {
            // A 4x4 matrix applied to row vectors: the translation is the last row.
            let mut m = [0.0; 16];
            for v in &mut m {
                *v = c.f64("the transform")?;
            }
            let off_diagonal =
                (0..3).flat_map(|r| (0..3).map(move |k| (r, k))).any(|(r, k)| r != k && m[r * 4 + k] != 0.0);
            if off_diagonal {
                return Err(format!(
                    "grid {name:?}: its transform rotates or shears; only scale and translation are supported (resample it axis-aligned)"
                ));
            }
            ([m[0], m[5], m[10]], [m[12], m[13], m[14]])
        }
        other => {
            return Err(format!(
                "grid {name:?}: transform {other:?} is not supported (only scale and translation maps)"
            ))
        }
    };
    if scale.iter().chain(&translation).any(|v| !v.is_finite()) || scale.iter().any(|&s| s <= 0.0) {
        return Err(format!("grid {name:?}: its transform has scale {scale:?}: expected positive, finite voxel sizes"));
    }
    Ok((scale, translation))
}

/// Decompresses one Blosc 1 chunk (the format of c-blosc 1.x: a 16-byte header, block starts,
/// each block in one stream or, when split, one stream per byte of the type; byte shuffle).
fn blosc_decompress(src: &[u8], expected: usize) -> R<Vec<u8>> {
    if src.len() < 16 {
        return Err("a chunk shorter than its header".into());
    }
    let flags = src[2];
    let typesize = src[3].max(1) as usize;
    let word = |at: usize| -> R<usize> {
        src.get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
            .ok_or_else(|| "a chunk cut short".to_string())
    };
    let nbytes = word(4)?;
    let blocksize = word(8)?;
    let cbytes = word(12)?;
    if cbytes > src.len() {
        return Err(format!("the chunk claims {cbytes} bytes, {} are there", src.len()));
    }
    if nbytes != expected {
        return Err(format!("a chunk of {nbytes} bytes where {expected} were expected"));
    }
    const MEMCPYED: u8 = 0x2;
    const SHUFFLE: u8 = 0x1;
    const BITSHUFFLE: u8 = 0x4;
    const DONT_SPLIT: u8 = 0x10;
    if flags & MEMCPYED != 0 {
        return src.get(16..16 + nbytes).map(<[u8]>::to_vec).ok_or_else(|| "a stored chunk cut short".into());
    }
    if flags & BITSHUFFLE != 0 {
        return Err("bit-shuffled chunks are not supported".into());
    }
    let codec = flags >> 5;
    if blocksize == 0 || blocksize > nbytes.max(1) {
        return if nbytes == 0 {
            Ok(Vec::new())
        } else {
            Err(format!("blocks of {blocksize} bytes in a chunk of {nbytes}"))
        };
    }
    let nblocks = nbytes.div_ceil(blocksize);
    let mut out = vec![0u8; nbytes];
    let mut tmp = vec![0u8; blocksize];
    for b in 0..nblocks {
        let start = word(16 + 4 * b)?;
        let leftover = b == nblocks - 1 && nbytes % blocksize != 0;
        let bsize = if leftover { nbytes % blocksize } else { blocksize };
        let split = flags & DONT_SPLIT == 0 && typesize <= 16 && bsize / typesize >= 128 && !leftover;
        let splits = if split { typesize } else { 1 };
        let part = bsize / splits;
        let shuffled = flags & SHUFFLE != 0 && typesize > 1;
        let dest = &mut out[b * blocksize..b * blocksize + bsize];
        let target: &mut [u8] = if shuffled { &mut tmp[..bsize] } else { dest };
        let mut at = start;
        for s in 0..splits {
            let n = word(at)?;
            at += 4;
            let stream = src.get(at..at + n).ok_or("a block cut short")?;
            at += n;
            let into = &mut target[s * part..(s + 1) * part];
            if n == part {
                into.copy_from_slice(stream);
                continue;
            }
            let written = match codec {
                1 => lz4_flex::block::decompress_into(stream, into).map_err(|e| format!("LZ4: {e}"))?,
                3 => {
                    let mut d = flate2::read::ZlibDecoder::new(stream);
                    let mut got = 0;
                    while got < into.len() {
                        let k = d.read(&mut into[got..]).map_err(|e| format!("zlib: {e}"))?;
                        if k == 0 {
                            break;
                        }
                        got += k;
                    }
                    got
                }
                0 => return Err("codec BloscLZ is not supported (OpenVDB writes LZ4)".into()),
                c => {
                    return Err(format!(
                        "codec {} is not supported (OpenVDB writes LZ4)",
                        ["", "", "Snappy", "", "Zstd"].get(c as usize).unwrap_or(&"?")
                    ))
                }
            };
            if written != part {
                return Err(format!("a block decompressed to {written} bytes where {part} were expected"));
            }
        }
        if shuffled {
            // Byte j of element i was stored at j * count + i; a remainder is stored as is.
            let count = bsize / typesize;
            for i in 0..count {
                for j in 0..typesize {
                    dest[i * typesize + j] = tmp[j * count + i];
                }
            }
            dest[count * typesize..].copy_from_slice(&tmp[count * typesize..bsize]);
        }
    }
    Ok(out)
}
