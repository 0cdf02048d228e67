//! Reading and writing images: linear EXR (RGBA f32, ZIP-compressed) and sRGB PNG.

use crate::error::{Error, Result};
use std::path::Path;

/// A linear RGBA float image, rows from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` RGBA pixels.
    pub pixels: Vec<[f32; 4]>,
}

fn image_error(path: &Path, message: impl ToString) -> Error {
    Error::Image { path: path.to_path_buf(), message: message.to_string() }
}

impl LinearImage {
    /// Writes the image as a linear-light OpenEXR file (f32 RGBA, lossless ZIP).
    pub fn write_exr(&self, path: impl AsRef<Path>) -> Result<()> {
        use exr::prelude::*;
        let path = path.as_ref();
        if self.pixels.len() != self.width as usize * self.height as usize {
            return Err(image_error(path, "pixel count does not match the size"));
        }
        let w = self.width as usize;
        let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
            let p = self.pixels[y * w + x];
            (p[0], p[1], p[2], p[3])
        });
        Image::from_encoded_channels((w, self.height as usize), Encoding::SMALL_LOSSLESS, channels)
            .write()
            .to_file(path)
            .map_err(|e| image_error(path, e))
    }

    /// Reads the first RGBA layer of an OpenEXR file. Missing channels read as 0 (alpha 1).
    pub fn read_exr(path: impl AsRef<Path>) -> Result<Self> {
        use exr::prelude::*;
        let path = path.as_ref();
        if !path.exists() {
            return Err(crate::Error::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "file not found"),
            });
        }
        let image = read_first_rgba_layer_from_file(
            path,
            |resolution, _| {
                let (w, h) = (resolution.width(), resolution.height());
                (w, vec![[0.0f32; 4]; w * h])
            },
            |(w, pixels): &mut (usize, Vec<[f32; 4]>), Vec2(x, y), (r, g, b, a): (f32, f32, f32, f32)| {
                pixels[y * *w + x] = [r, g, b, a];
            },
        )
        .map_err(|e| image_error(path, e))?;
        let size = image.layer_data.size;
        let (_, pixels) = image.layer_data.channel_data.pixels;
        Ok(Self { width: size.width() as u32, height: size.height() as u32, pixels })
    }
}

/// Writes 8-bit RGBA pixels (already display-encoded) as a PNG.
pub fn write_png(path: impl AsRef<Path>, width: u32, height: u32, rgba: &[u8]) -> Result<()> {
    let path = path.as_ref();
    image::save_buffer(path, rgba, width, height, image::ExtendedColorType::Rgba8).map_err(|e| image_error(path, e))
}
