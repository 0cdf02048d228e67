//! External density grids: a volume given as data in place of the [`DensityPass`] noise.
//!
//! A [`DensityGrid`] holds one density per voxel, indexed `[z][y][x]` (x varies fastest), that
//! fills the preset's domain box: voxel `i` of `n` on an axis has its center at
//! `min + (i + 0.5) / n * (max - min)`, the convention of GPU textures, so the cloud pass
//! samples it trilinearly and clamps to the edge voxel (outside the box the density is zero).
//! The extinction there is `density * extinction` (see
//! [`LightingParams`](crate::LightingParams)).
//!
//! Files: NumPy `.npy` (format versions 1 to 3, little-endian `float32` or `float64`, C order,
//! a 3D shape `(nz, ny, nx)`), the layout `numpy.save` writes for an array indexed `[z][y][x]`.
//! OpenVDB `.vdb` files: the grid named `density`, else the first scalar grid (float, double,
//! or float saved as half; a fog volume or of unknown class), densified over its active voxel
//! box as OpenVDB's `getValue` reads it (see `vdb.rs`). Such a grid carries the world box its
//! index-to-world transform puts it in ([`DensityGrid::bounds`]); a renderer still fills the
//! preset's domain with it, so place it with [`DensityGrid::domain`] (what `still
//! --density-file` does when `--domain-min/max` are not given) or fit it to a domain of your
//! own.
//!
//! [`DensityPass`]: crate::DensityPass

use crate::error::{Error, Result};
use crate::preset::Domain;
use std::path::Path;

/// The largest side of a grid (the limit of `quality.volume_size`; the device may allow less).
pub const MAX_SIDE: u32 = 16384;
/// The largest density (the volume is stored as half floats).
pub const MAX_DENSITY: f32 = 65504.0;

/// A density volume given as data.
#[derive(Clone, Debug, PartialEq)]
pub struct DensityGrid {
    /// Voxels on x, y and z.
    pub size: [u32; 3],
    /// `size[0] * size[1] * size[2]` densities, finite and non-negative, x fastest, then y, then z.
    pub data: Vec<f32>,
    /// The world box the file's index-to-world transform puts the voxels in (`.vdb`); `None`
    /// for data without a placement (`.npy`, [`DensityGrid::new`]).
    pub bounds: Option<Domain>,
}

impl DensityGrid {
    /// A grid from its size and data, checked.
    pub fn new(size: [u32; 3], data: Vec<f32>) -> Result<Self> {
        let bad = |reason: String| Error::InvalidGrid { path: None, reason };
        if size.contains(&0) || size.iter().any(|&s| s > MAX_SIDE) {
            return Err(bad(format!("shape {size:?}: each side must be in 1..={MAX_SIDE}")));
        }
        let n = size.iter().map(|&s| s as u64).product::<u64>();
        if n != data.len() as u64 {
            return Err(bad(format!("shape {size:?} needs {n} values, the data has {}", data.len())));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite() || *v < 0.0 || *v > MAX_DENSITY) {
            let (x, y, z) = (
                i as u64 % size[0] as u64,
                i as u64 / size[0] as u64 % size[1] as u64,
                i as u64 / (size[0] as u64 * size[1] as u64),
            );
            return Err(bad(format!(
                "density [z={z}][y={y}][x={x}] is {}: densities must be finite, in 0..={MAX_DENSITY}",
                data[i]
            )));
        }
        Ok(Self { size, data, bounds: None })
    }

    /// The domain box the grid's file places it in, if it has one.
    pub fn domain(&self) -> Option<Domain> {
        self.bounds
    }

    /// Reads a `.npy` or `.vdb` file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        Self::load_with_limit(path, MAX_SIDE)
    }

    /// Reads a `.npy` or `.vdb` file whose sides may be at most `max_side` voxels (a device's
    /// `max_texture_dimension_3d`). The header is read and checked first, against the limit and
    /// against the file's length, so a grid too large for the device, or a header that claims
    /// more data than the file holds, is an error before any of the data is read.
    pub fn load_with_limit(path: impl AsRef<Path>, max_side: u32) -> Result<Self> {
        let path = path.as_ref();
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let with_path = |e: Error| match e {
            Error::InvalidGrid { reason, .. } => Error::InvalidGrid { path: Some(path.to_path_buf()), reason },
            e => e,
        };
        match ext.as_str() {
            "npy" => {
                let io = |source| Error::Io { path: path.to_path_buf(), source };
                let mut file = std::fs::File::open(path).map_err(io)?;
                let length = file.metadata().map_err(io)?.len();
                // The header: at most 64 KiB of text after the 12-byte preamble.
                let mut head = Vec::new();
                std::io::Read::read_to_end(&mut std::io::Read::take(&mut file, 12 + 65536), &mut head).map_err(io)?;
                let header = Header::parse(&head).map_err(with_path)?;
                let size = [header.dims[2], header.dims[1], header.dims[0]];
                if size.iter().any(|&s| s > max_side as u64) {
                    let requested = size.map(|s| s.min(u32::MAX as u64) as u32);
                    return Err(Error::VolumeTooLarge { requested, max: max_side });
                }
                let needed = header.data_start as u64 + header.count() * header.width as u64;
                if length < needed {
                    return Err(with_path(Error::InvalidGrid {
                        path: None,
                        reason: format!(
                            "shape {:?} needs {} bytes of data, the file has {}",
                            header.dims,
                            header.count() * header.width as u64,
                            length.saturating_sub(header.data_start as u64)
                        ),
                    }));
                }
                let bytes = std::fs::read(path).map_err(io)?;
                Self::from_npy(&bytes).map_err(with_path)
            }
            "vdb" => {
                let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
                Self::from_vdb_with_limit(&bytes, max_side).map_err(with_path)
            }
            _ => Err(Error::InvalidGrid {
                path: Some(path.to_path_buf()),
                reason: "unknown extension: density files are OpenVDB (.vdb) or NumPy (.npy, float32, [z][y][x])"
                    .into(),
            }),
        }
    }

    /// Parses the bytes of a `.vdb` file (see the module's documentation for what is read).
    pub fn from_vdb(bytes: &[u8]) -> Result<Self> {
        Self::from_vdb_with_limit(bytes, MAX_SIDE)
    }

    fn from_vdb_with_limit(bytes: &[u8], max_side: u32) -> Result<Self> {
        let g =
            crate::vdb::read(bytes, max_side).map_err(|reason| Error::InvalidGrid { path: None, reason })?.map_err(
                |dims| Error::VolumeTooLarge { requested: dims.map(|d| d.min(u32::MAX as u64) as u32), max: max_side },
            )?;
        let mut grid = Self::new(g.size, g.data)?;
        let bounds = Domain { min: g.min.map(|v| v as f32), max: g.max.map(|v| v as f32) };
        bounds.validate().map_err(|e| Error::InvalidGrid {
            path: None,
            reason: format!("its transform places it at {:?}..{:?}, not a usable domain: {e}", g.min, g.max),
        })?;
        grid.bounds = Some(bounds);
        Ok(grid)
    }

    /// Parses the bytes of a `.npy` file.
    pub fn from_npy(bytes: &[u8]) -> Result<Self> {
        let header = Header::parse(bytes)?;
        let (dims, width, end) = (header.dims, header.width, header.data_start);
        let count = dims.iter().product::<u64>();
        let payload = &bytes[end..];
        if (payload.len() as u64) < count * width as u64 {
            return Err(Error::InvalidGrid {
                path: None,
                reason: format!(
                    "shape {dims:?} needs {} bytes of data, the file has {}",
                    count * width as u64,
                    payload.len()
                ),
            });
        }
        let data: Vec<f32> = if width == 4 {
            payload.chunks_exact(4).take(count as usize).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
        } else {
            payload
                .chunks_exact(8)
                .take(count as usize)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f32)
                .collect()
        };
        Self::new([dims[2] as u32, dims[1] as u32, dims[0] as u32], data)
    }

    /// Writes the grid as a version-1 `.npy` file (float32, shape `(nz, ny, nx)`).
    pub fn to_npy(&self) -> Vec<u8> {
        let [x, y, z] = self.size;
        let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({z}, {y}, {x}), }}");
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        for v in &self.data {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// The voxels as `r16float` texels, for a [`DENSITY_FORMAT`] texture.
    ///
    /// [`DENSITY_FORMAT`]: crate::DENSITY_FORMAT
    pub fn texels_f16(&self) -> Vec<u16> {
        self.data.iter().map(|v| half::f16::from_f32(*v).to_bits()).collect()
    }

    /// The largest density.
    pub fn max(&self) -> f32 {
        self.data.iter().copied().fold(0.0, f32::max)
    }
}

/// The header of a `.npy` file: the shape (`[nz, ny, nx]`), the bytes per value and where the
/// data starts.
struct Header {
    dims: [u64; 3],
    width: usize,
    data_start: usize,
}

impl Header {
    fn count(&self) -> u64 {
        self.dims.iter().product()
    }

    /// Parses the header at the start of `bytes` (the data need not follow).
    fn parse(bytes: &[u8]) -> Result<Self> {
        let bad = |reason: &str| Error::InvalidGrid { path: None, reason: reason.to_string() };
        if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
            return Err(bad("not a .npy file (no \\x93NUMPY magic)"));
        }
        let major = bytes[6];
        let (header_len, start) = match major {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10usize),
            2 | 3 => {
                if bytes.len() < 12 {
                    return Err(bad("truncated header"));
                }
                (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
            }
            v => return Err(Error::InvalidGrid { path: None, reason: format!("unsupported .npy version {v}") }),
        };
        let end = start.checked_add(header_len).filter(|&e| e <= bytes.len()).ok_or_else(|| bad("truncated header"))?;
        let header = std::str::from_utf8(&bytes[start..end]).map_err(|_| bad("the header is not text"))?;
        let field = |key: &str| -> Result<&str> {
            let at = header
                .find(&format!("'{key}'"))
                .ok_or_else(|| Error::InvalidGrid { path: None, reason: format!("the header has no '{key}'") })?;
            let rest = header[at + key.len() + 2..].trim_start();
            Ok(rest.strip_prefix(':').unwrap_or(rest).trim_start())
        };
        let descr = field("descr")?;
        let dtype = descr.trim_start_matches(['\'', '"']).split(['\'', '"']).next().unwrap_or("");
        let width = match dtype {
            "<f4" | "|f4" => 4,
            "<f8" => 8,
            other => {
                return Err(Error::InvalidGrid {
                    path: None,
                    reason: format!("dtype {other:?}: densities must be little-endian float32 ('<f4') or float64"),
                })
            }
        };
        if field("fortran_order")?.starts_with("True") {
            return Err(bad("fortran_order is True: save a C-order array (numpy.ascontiguousarray)"));
        }
        let shape = field("shape")?;
        let inner = shape.strip_prefix('(').and_then(|s| s.split(')').next()).ok_or_else(|| bad("malformed shape"))?;
        let dims: Vec<u64> = inner
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<u64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad("malformed shape"))?;
        if dims.len() != 3 {
            return Err(Error::InvalidGrid {
                path: None,
                reason: format!("shape has {} dimensions: a density grid is 3D, indexed [z][y][x]", dims.len()),
            });
        }
        if dims.iter().any(|&d| d == 0 || d > MAX_SIDE as u64) {
            return Err(Error::InvalidGrid {
                path: None,
                reason: format!("shape {dims:?}: each side must be in 1..={MAX_SIDE}"),
            });
        }
        Ok(Header { dims: [dims[0], dims[1], dims[2]], width, data_start: end })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_round_trip_keeps_the_zyx_order() {
        let data: Vec<f32> = (0..24).map(|i| i as f32).collect();
        let g = DensityGrid::new([4, 3, 2], data).unwrap();
        let back = DensityGrid::from_npy(&g.to_npy()).unwrap();
        assert_eq!(back, g);
        // numpy.save of an array with shape (2, 3, 4): the header says (z, y, x).
        let bytes = g.to_npy();
        let header = String::from_utf8_lossy(&bytes[10..80]);
        assert!(header.contains("(2, 3, 4)"), "{header}");
    }

    #[test]
    fn the_header_is_checked_before_the_data_is_read() {
        // A header alone (no data), written to a file: the checks that need only the header
        // come first, so a grid over the device limit is that error, not a short-file error,
        // and a header claiming 40 GB on a tiny file is an error without reading it.
        let header_only = |shape: [u32; 3]| {
            let mut bytes = DensityGrid::new([1, 1, 1], vec![0.0]).unwrap().to_npy();
            bytes.truncate(bytes.len() - 4);
            let text = String::from_utf8_lossy(&bytes)
                .replace("(1, 1, 1)", &format!("({}, {}, {})", shape[0], shape[1], shape[2]));
            let path = std::env::temp_dir().join(format!("cloudscape-header-{}-{}.npy", std::process::id(), shape[0]));
            let mut out = bytes[..8].to_vec();
            let header = &text.as_bytes()[10..];
            out.extend_from_slice(&(header.len() as u16).to_le_bytes());
            out.extend_from_slice(header);
            std::fs::write(&path, out).unwrap();
            path
        };
        let over = header_only([64, 8, 8]);
        let err = DensityGrid::load_with_limit(&over, 32).unwrap_err();
        assert!(matches!(err, Error::VolumeTooLarge { requested: [8, 8, 64], max: 32 }), "{err}");
        let huge = header_only([2000, 2000, 2500]);
        let err = DensityGrid::load_with_limit(&huge, MAX_SIDE).unwrap_err().to_string();
        assert!(err.contains("needs 40000000") && err.contains(&huge.display().to_string()), "{err}");
        std::fs::remove_file(over).ok();
        std::fs::remove_file(huge).ok();
    }

    #[test]
    fn bad_files_are_clear_errors() {
        let g = DensityGrid::new([2, 2, 2], vec![0.5; 8]).unwrap();
        let good = g.to_npy();
        let msg = |bytes: &[u8]| DensityGrid::from_npy(bytes).unwrap_err().to_string();
        assert!(msg(b"hello world").contains("magic"));
        assert!(msg(&good[..good.len() - 4]).contains("bytes of data"));
        // Same-length edits of the header.
        let edit = |from: &str, to: &str| {
            let mut b = good.clone();
            let at = b.windows(from.len()).position(|w| w == from.as_bytes()).unwrap();
            b[at..at + from.len()].copy_from_slice(to.as_bytes());
            b
        };
        assert!(msg(&edit("<f4", "<i4")).contains("float32"));
        assert!(msg(&edit("False", "True ")).contains("fortran_order"));
        assert!(msg(&edit("(2, 2, 2)", "(4, 2)   ")).contains("2 dimensions"));
        let mut nan = g.clone();
        nan.data[5] = f32::NAN;
        assert!(msg(&nan.to_npy()).contains("[z=1][y=0][x=1]"));
        assert!(DensityGrid::load("missing.npy").is_err());
        assert!(DensityGrid::load("missing.vdb").unwrap_err().to_string().contains("missing.vdb"));
        assert!(DensityGrid::load("cloud.raw").unwrap_err().to_string().contains("OpenVDB (.vdb) or NumPy"));
    }
}
