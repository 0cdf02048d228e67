//! The error type of every fallible Cloudscape call.

use std::path::PathBuf;

/// Everything that can go wrong when building passes, loading presets or writing images.
///
/// Invalid input is always reported through this type: no Cloudscape call panics on user
/// input, and wgpu validation errors raised while creating resources are captured in an
/// error scope and returned as [`Error::Wgpu`].
///
/// New variants may be added in minor releases: match with a wildcard arm.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is NaN, infinite or out of its valid range.
    #[error("invalid parameter `{field}` = {value}: expected {expected}")]
    InvalidParameter {
        /// Dotted path of the field, e.g. `density.octaves`.
        field: String,
        /// The rejected value, as text.
        value: String,
        /// The valid range or set of values.
        expected: String,
    },
    /// A requested 3D volume exceeds what the device allows.
    #[error(
        "volume size {requested:?} exceeds the device limit of {max} texels per dimension (max_texture_dimension_3d)"
    )]
    VolumeTooLarge {
        /// The requested size.
        requested: [u32; 3],
        /// The device's `max_texture_dimension_3d`.
        max: u32,
    },
    /// A density grid file or array is malformed.
    #[error("{}: {reason}", path.as_ref().map_or_else(|| "density grid".to_string(), |p| p.display().to_string()))]
    InvalidGrid {
        /// The file, when the grid came from one.
        path: Option<std::path::PathBuf>,
        /// What is wrong.
        reason: String,
    },
    /// A render target size is zero or larger than the device allows.
    #[error("invalid target size {width}x{height}: each side must be in 1..={max}")]
    InvalidSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// The device's `max_texture_dimension_2d`.
        max: u32,
    },
    /// A texture handed to a pass does not have the size, format or usage the pass needs.
    #[error("incompatible texture `{name}`: {reason}")]
    IncompatibleTexture {
        /// Which input (e.g. `host depth`).
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A mesh has no vertices, mismatched attribute counts or out-of-range indices.
    #[error("invalid mesh `{name}`: {reason}")]
    InvalidMesh {
        /// The mesh's name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A glTF file could not be loaded.
    #[error("glTF {}: {message}", path.display())]
    Gltf {
        /// The file (or the name given to in-memory bytes).
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A preset file could not be parsed.
    #[error("malformed preset{}: {message}", path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    PresetParse {
        /// The file, when the preset came from one.
        path: Option<PathBuf>,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A preset file has a `version` this build does not read.
    #[error("unsupported preset version {found}: this build reads version {supported}")]
    UnsupportedPresetVersion {
        /// The version in the file.
        found: u32,
        /// The version this build reads and writes.
        supported: u32,
    },
    /// No GPU adapter was found.
    #[error("no GPU adapter found ({0}). On Debian or Ubuntu, install the Vulkan CPU driver lavapipe with `sudo apt-get install mesa-vulkan-drivers libvulkan1`, then select it with WGPU_BACKEND=vulkan WGPU_ADAPTER_NAME=llvmpipe")]
    NoAdapter(String),
    /// The adapter refused to create a device.
    #[error("could not create a GPU device: {0}")]
    RequestDevice(String),
    /// wgpu reported a validation or out-of-memory error.
    #[error("wgpu error while {context}: {message}")]
    Wgpu {
        /// What Cloudscape was doing.
        context: String,
        /// wgpu's message.
        message: String,
    },
    /// Reading a result back from the GPU failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),
    /// A pass was used out of order: `call` needs `needs` first (e.g. `CloudPass::record`
    /// before any `CloudPass::bind`).
    #[error("`{call}` called before `{needs}`")]
    CallOrder {
        /// The call that was made too early.
        call: &'static str,
        /// The call that must come first.
        needs: &'static str,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An image could not be encoded or decoded.
    #[error("image {}: {message}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// The codec's message.
        message: String,
    },
}

/// Shorthand for `Result<T, cloudscape::Error>`.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks that a float is finite and inside `[lo, hi]`.
pub(crate) fn check_f32(field: &str, value: f32, lo: f32, hi: f32) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            field: field.to_string(),
            value: format!("{value}"),
            expected: format!("a finite number in [{lo}, {hi}]"),
        })
    }
}

/// Checks that an integer is inside `[lo, hi]`.
pub(crate) fn check_u32(field: &str, value: u32, lo: u32, hi: u32) -> Result<()> {
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            field: field.to_string(),
            value: format!("{value}"),
            expected: format!("an integer in [{lo}, {hi}]"),
        })
    }
}

/// Checks every component of a vector.
pub(crate) fn check_vec3(field: &str, value: [f32; 3], lo: f32, hi: f32) -> Result<()> {
    for (i, v) in value.iter().enumerate() {
        check_f32(&format!("{field}[{i}]"), *v, lo, hi)?;
    }
    Ok(())
}
