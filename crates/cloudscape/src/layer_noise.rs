//! The cloud layer's tiling noise textures, baked in compute by the [`DensityPass`](crate::DensityPass)
//! (`shaders/layer_noise.wgsl`): the base shape (N³ `rgba8unorm`: Perlin-Worley and three Worley
//! fBm octaves), the detail ((N/2)³ `rgba8unorm`: three Worley fBm octaves), a 2D curl-noise
//! texture, and the weather map (procedural from the seed, or a PNG). After Schneider, "The
//! Real-time Volumetric Cloudscapes of Horizon Zero Dawn" (SIGGRAPH 2015).
//!
//! The march samples them with a repeating sampler: every texture tiles (its lattices are
//! periodic), so the layer runs on without seams. They are baked once per change of the seed,
//! the weather frequency or the size; animating the clouds moves the lookups, not the texels.

use crate::error::{Error, Result};
use crate::gpu::{catch, storage_2d, storage_3d, texture_with_view, uniform_buffer};
use std::path::Path;

/// Side of the curl-noise texture, texels.
pub const CURL_SIZE: u32 = 128;
/// Side of the procedural weather map, texels.
pub const WEATHER_SIZE: u32 = 512;
/// Sides a weather-map PNG may have, pixels.
pub const WEATHER_PNG_SIDES: std::ops::RangeInclusive<u32> = 16..=4096;

crate::gpu::uniforms! {
    /// Uniforms of the noise bake. Twin of `NoiseUniforms` in `shaders/layer_noise.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct NoiseUniforms {
        /// Noise seed.
        pub seed: u32,
        /// Weather features across the tile.
        pub weather_frequency: u32,
        /// Padding.
        pub _pad0: u32,
        /// Padding.
        pub _pad1: u32,
    }
}

type Tex = (wgpu::Texture, wgpu::TextureView);

/// The layer's noise textures and their bake.
pub struct NoiseTextures {
    shape: Tex,
    detail: Tex,
    curl: Tex,
    weather: Tex,
    /// The weather map came from an image (not baked).
    weather_from_image: bool,
    pipelines: [wgpu::ComputePipeline; 4],
    layout: wgpu::BindGroupLayout,
    group: wgpu::BindGroup,
    uniforms: wgpu::Buffer,
    sampler: wgpu::Sampler,
    baked: Option<NoiseUniforms>,
    pending: Option<NoiseUniforms>,
    bakes: u64,
}

fn detail_side(size: u32) -> u32 {
    (size / 2).max(8)
}

/// A square 2D texture the bake writes.
fn create_2d(device: &wgpu::Device, label: &str, side: u32, format: wgpu::TextureFormat) -> Tex {
    let usage =
        wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::STORAGE_BINDING;
    let extent = wgpu::Extent3d { width: side, height: side, depth_or_array_layers: 1 };
    texture_with_view(device, label, extent, wgpu::TextureDimension::D2, format, usage)
}

fn create_cube(device: &wgpu::Device, label: &str, side: u32) -> Tex {
    let extent = wgpu::Extent3d { width: side, height: side, depth_or_array_layers: side };
    let usage =
        wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC;
    texture_with_view(device, label, extent, wgpu::TextureDimension::D3, wgpu::TextureFormat::Rgba8Unorm, usage)
}

impl NoiseTextures {
    /// Creates the textures (base shape `size`³) and the bake pipelines. wgpu's GL backend binds
    /// one slice of a 3D storage texture, so the layer is not available there.
    pub fn new(device: &wgpu::Device, size: u32) -> Result<Self> {
        if device.adapter_info().backend == wgpu::Backend::Gl {
            return Err(Error::InvalidParameter {
                field: "layer.enabled".into(),
                value: "true".into(),
                expected: "false on wgpu's GL backend, which cannot write 3D storage textures (use the box domain)"
                    .into(),
            });
        }
        crate::error::check_u32("quality.noise_size", size, 16, 256)?;
        catch(device, "creating the layer noise", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape layer noise shader"),
                source: wgpu::ShaderSource::Wgsl(
                    // No condition or loop bound of the bake reads its parameters (the seed and
                    // the weather's period only enter the arithmetic), so its block stays a
                    // uniform buffer on lavapipe too (see gpu::split_params_source).
                    crate::gpu::split_params_source(device, crate::shaders::layer_noise_module()).into(),
                ),
            });
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape layer noise bind group layout"),
                entries: &[
                    crate::gpu::bgl_uniform_values(0, std::mem::size_of::<NoiseUniforms>()),
                    storage_3d(1, wgpu::TextureFormat::Rgba8Unorm),
                    storage_3d(2, wgpu::TextureFormat::Rgba8Unorm),
                    storage_2d(3, wgpu::TextureFormat::Rgba16Float),
                    storage_2d(4, wgpu::TextureFormat::Rgba8Unorm),
                ],
            });
            let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("cloudscape layer noise pipeline layout"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
            let pipeline = |entry: &str| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
            };
            let pipelines = [pipeline("cs_shape"), pipeline("cs_detail"), pipeline("cs_curl"), pipeline("cs_weather")];
            let shape = create_cube(device, "cloudscape layer shape noise", size);
            let detail = create_cube(device, "cloudscape layer detail noise", detail_side(size));
            let curl = create_2d(device, "cloudscape layer curl noise", CURL_SIZE, wgpu::TextureFormat::Rgba16Float);
            let weather =
                create_2d(device, "cloudscape layer weather map", WEATHER_SIZE, wgpu::TextureFormat::Rgba8Unorm);
            let uniforms =
                uniform_buffer(device, "cloudscape layer noise uniforms", std::mem::size_of::<NoiseUniforms>());
            let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("cloudscape layer noise sampler"),
                address_mode_u: wgpu::AddressMode::Repeat,
                address_mode_v: wgpu::AddressMode::Repeat,
                address_mode_w: wgpu::AddressMode::Repeat,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            });
            let group = Self::group(device, &layout, &uniforms, &shape, &detail, &curl, &weather);
            Self {
                shape,
                detail,
                curl,
                weather,
                weather_from_image: false,
                pipelines,
                layout,
                group,
                uniforms,
                sampler,
                baked: None,
                pending: None,
                bakes: 0,
            }
        })
    }

    fn group(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        uniforms: &wgpu::Buffer,
        shape: &Tex,
        detail: &Tex,
        curl: &Tex,
        weather: &Tex,
    ) -> wgpu::BindGroup {
        use crate::gpu::texture_entry;
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cloudscape layer noise bind group"),
            layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
                texture_entry(1, &shape.1),
                texture_entry(2, &detail.1),
                texture_entry(3, &curl.1),
                texture_entry(4, &weather.1),
            ],
        })
    }

    /// Replaces the procedural weather map with RGBA8 texels (red = coverage, green = cloud
    /// type, blue = density), or goes back to the procedural one (`None`). `name` names the
    /// source in errors. Returns whether the texture views changed (then bind the cloud pass
    /// again): a new image of the size of the image shown is written into its texture.
    pub fn set_weather_image(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        image: Option<(u32, &[u8])>,
        name: &str,
    ) -> Result<bool> {
        match image {
            Some((side, rgba)) => {
                if !WEATHER_PNG_SIDES.contains(&side) || rgba.len() != (side * side * 4) as usize {
                    return Err(Error::IncompatibleTexture {
                        name: "weather map",
                        reason: format!(
                            "{name}: {} bytes for a {side}x{side} RGBA8 map; a square map of 16 to 4096 pixels a side",
                            rgba.len()
                        ),
                    });
                }
                if self.weather_from_image && self.weather.0.width() == side && self.weather.0.height() == side {
                    // A map being painted: the same texture, new texels.
                    queue.write_texture(
                        self.weather.0.as_image_copy(),
                        rgba,
                        wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(side * 4),
                            rows_per_image: Some(side),
                        },
                        self.weather.0.size(),
                    );
                    return Ok(false);
                }
                let texture = crate::density::weather_map_from_rgba8(device, queue, side, side, rgba)?;
                let view = texture.create_view(&Default::default());
                self.weather = (texture, view);
                self.weather_from_image = true;
                // The bake's group keeps a storage view of a procedural map: the bake skips it.
            }
            None if self.weather_from_image => {
                self.weather = catch(device, "creating the layer weather map", || {
                    create_2d(device, "cloudscape layer weather map", WEATHER_SIZE, wgpu::TextureFormat::Rgba8Unorm)
                })?;
                self.weather_from_image = false;
                self.group = Self::group(
                    device,
                    &self.layout,
                    &self.uniforms,
                    &self.shape,
                    &self.detail,
                    &self.curl,
                    &self.weather,
                );
                self.baked = None;
            }
            None => return Ok(false),
        }
        Ok(true)
    }

    /// Reads a weather-map PNG for [`set_weather_image`](Self::set_weather_image): square, 8-bit
    /// RGB or RGBA, 16 to 4096 pixels a side. Returns (side, RGBA8 texels).
    pub fn read_weather_png(path: &Path) -> Result<(u32, Vec<u8>)> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
        Self::decode_weather_png(&bytes, path)
    }

    /// [`read_weather_png`](Self::read_weather_png) from the file's bytes; `path` names it in
    /// errors. The size is checked from the header, before the pixels are decoded.
    pub fn decode_weather_png(bytes: &[u8], path: &Path) -> Result<(u32, Vec<u8>)> {
        let fail = |message: String| Error::Image { path: path.to_path_buf(), message };
        let reader = || {
            image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| fail(e.to_string()))
        };
        let (w, h) = reader()?.into_dimensions().map_err(|e| fail(e.to_string()))?;
        if w != h || !WEATHER_PNG_SIDES.contains(&w) {
            return Err(fail(format!("a weather map must be square, 16 to 4096 pixels a side, not {w}x{h}")));
        }
        let image = reader()?.decode().map_err(|e| fail(e.to_string()))?;
        use image::ColorType::{Rgb8, Rgba8};
        if !matches!(image.color(), Rgb8 | Rgba8) {
            return Err(fail(format!("a weather map must be 8-bit RGB or RGBA, not {:?}", image.color())));
        }
        if (image.width(), image.height()) != (w, h) {
            return Err(fail(format!("the header says {w}x{h}, the pixels {}x{}", image.width(), image.height())));
        }
        Ok((w, image.to_rgba8().into_raw()))
    }

    /// Uploads the bake's parameters; the next [`record`](Self::record) bakes when they changed.
    pub fn prepare(&mut self, queue: &wgpu::Queue, seed: u32, weather_frequency: u32) {
        let u = NoiseUniforms { seed, weather_frequency, _pad0: 0, _pad1: 0 };
        if self.baked != Some(u) {
            queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
            self.pending = Some(u);
        }
    }

    /// Bakes again on the next [`prepare`](Self::prepare) and [`record`](Self::record), even with
    /// the same parameters.
    pub fn invalidate(&mut self) {
        self.baked = None;
    }

    /// Records the bake when its parameters changed; returns whether it did.
    pub fn record(&mut self, encoder: &mut wgpu::CommandEncoder) -> bool {
        let Some(u) = self.pending.take() else { return false };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("cloudscape layer noise bake"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &self.group, &[]);
        let s = self.shape.0.size();
        let d = self.detail.0.size();
        let jobs = [
            (s.width.div_ceil(4), s.height.div_ceil(4), s.depth_or_array_layers.div_ceil(4)),
            (d.width.div_ceil(4), d.height.div_ceil(4), d.depth_or_array_layers.div_ceil(4)),
            (CURL_SIZE.div_ceil(8), CURL_SIZE.div_ceil(8), 1),
            (WEATHER_SIZE.div_ceil(8), WEATHER_SIZE.div_ceil(8), 1),
        ];
        for (i, (pipeline, (x, y, z))) in self.pipelines.iter().zip(jobs).enumerate() {
            if i == 3 && self.weather_from_image {
                continue;
            }
            pass.set_pipeline(pipeline);
            pass.dispatch_workgroups(x, y, z);
        }
        drop(pass);
        self.baked = Some(u);
        self.bakes += 1;
        true
    }

    /// How many bakes were recorded (animating the layers records none).
    pub fn bake_count(&self) -> u64 {
        self.bakes
    }

    /// The base-shape texture (N³ rgba8unorm).
    pub fn shape(&self) -> &wgpu::Texture {
        &self.shape.0
    }
    /// The detail texture.
    pub fn detail(&self) -> &wgpu::Texture {
        &self.detail.0
    }
    /// The curl-noise texture (rg: displacement in [-1, 1]).
    pub fn curl(&self) -> &wgpu::Texture {
        &self.curl.0
    }
    /// The weather map (r coverage, g type, b density).
    pub fn weather(&self) -> &wgpu::Texture {
        &self.weather.0
    }
    /// Views of the shape, detail, curl and weather textures, in that order.
    pub fn views(&self) -> [&wgpu::TextureView; 4] {
        [&self.shape.1, &self.detail.1, &self.curl.1, &self.weather.1]
    }
    /// The repeating linear sampler the march uses for them.
    pub fn sampler(&self) -> &wgpu::Sampler {
        &self.sampler
    }
    /// The base-shape side, texels.
    pub fn size(&self) -> u32 {
        self.shape.0.width()
    }
}
