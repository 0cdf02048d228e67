//! Non-GPU checks of the WGSL: every file parses and validates with naga (shared files with
//! the files they need prepended, exactly as the passes compose them), and every uniform
//! struct has the same size and field offsets in Rust and in WGSL.

use cloudscape::shaders;

fn validate(name: &str, source: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: parse error:\n{}", e.emit_to_string(source)));
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: validation error:\n{}", e.emit_to_string(source)));
    module
}

#[test]
fn every_shader_file_validates() {
    // Shared libraries: common stands alone; noise needs common.
    validate("common.wgsl", shaders::COMMON);
    validate("common.wgsl + noise.wgsl", &[shaders::COMMON, shaders::NOISE].join("\n"));
    for (name, source) in shaders::modules() {
        validate(name, &source);
    }
    // Every file on disk is one of the embedded ones (no stray, unvalidated shader).
    let dir = cloudscape_suite::repo_root().join("shaders");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            let file = path.file_name().unwrap().to_str().unwrap().to_string();
            let on_disk = std::fs::read_to_string(&path).unwrap();
            let embedded =
                shaders::FILES.iter().find(|(n, _)| *n == file).unwrap_or_else(|| panic!("{file} is not embedded"));
            assert_eq!(embedded.1, on_disk, "{file} differs from the embedded copy (rebuild)");
        }
    }
}

#[test]
fn a_broken_shader_is_reported_not_accepted() {
    // The validation above can fail: a type error must be caught.
    let broken = format!("{}\nfn bad() -> f32 {{ return vec3<f32>(1.0); }}", shaders::COMMON);
    let module = naga::front::wgsl::parse_str(&broken).unwrap();
    let result = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
        .validate(&module);
    assert!(result.is_err());
}

/// Size and per-member offsets of a WGSL struct.
fn wgsl_layout(module: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let ty = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no WGSL struct {name}"));
    match &ty.1.inner {
        naga::TypeInner::Struct { members, span } => {
            (*span, members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect())
        }
        _ => panic!("{name} is not a struct"),
    }
}

macro_rules! check_layout {
    ($module:expr, $rust:ty, $wgsl:literal, [$($field:ident),* $(,)?]) => {{
        let (span, members) = wgsl_layout(&$module, $wgsl);
        assert_eq!(std::mem::size_of::<$rust>() as u32, span, "size of {} vs WGSL {}", stringify!($rust), $wgsl);
        $(
            let wgsl_offset = members.iter().find(|(n, _)| n == stringify!($field))
                .unwrap_or_else(|| panic!("WGSL {} has no member {}", $wgsl, stringify!($field))).1;
            assert_eq!(std::mem::offset_of!($rust, $field) as u32, wgsl_offset, "offset of {}.{}", $wgsl, stringify!($field));
        )*
    }};
}

#[test]
fn uniform_structs_match_their_wgsl_twins() {
    let density = validate("density", &shaders::density_module());
    check_layout!(
        density,
        cloudscape::density::DensityUniforms,
        "DensityUniforms",
        [
            domain_min,
            domain_size,
            octave_offset,
            seed_offset,
            wind_offset,
            size,
            octaves,
            detail_octaves,
            use_weather_map,
            seed,
            frequency,
            gain,
            lacunarity,
            coverage,
            coverage_frequency,
            alpha,
            detail_frequency,
            detail_strength,
            density_max,
            worley_mix,
            worley_frequency,
            curl_strength,
            curl_frequency,
            cloud_type,
            z_begin,
            z_end,
        ]
    );
    let cloud = validate("cloud", &shaders::cloud_module());
    check_layout!(cloud, cloudscape::cloud::GpuLight, "GpuLight", [vector, radiance]);
    check_layout!(
        cloud,
        cloudscape::cloud::CloudUniforms,
        "CloudUniforms",
        [
            inv_view_proj,
            shadow_view_proj,
            prev_view_proj,
            camera_pos,
            domain_min,
            domain_max,
            volume_offset,
            cloud_motion,
            sky_zenith,
            sky_horizon,
            sky_ground,
            ambient,
            viewport,
            cloud_viewport,
            air_rayleigh,
            air_mie,
            lights,
            light_count,
            primary_steps,
            light_steps,
            surface_mode,
            debug_view,
            energy_conserving,
            draw_sky,
            shadow_light,
            temporal,
            use_light_volume,
            use_skipping,
            grid_cell,
            cloud_absorption,
            light_absorption,
            forward_scattering,
            jitter,
            light_march_distance,
            background_depth,
            sun_disk_cos,
            sun_disk_intensity,
            host_shadow,
            transmittance_cutoff,
            shadow_texel,
            slice_height,
            albedo,
            back_scattering,
            lobe_blend,
            powder,
            ambient_occlusion,
            ms_octaves,
            ms_contribution,
            ms_extinction,
            ms_eccentricity,
            sky_model,
            air_altitude,
        ]
    );
    let volume = validate("cloud_volume", &shaders::cloud_volume_module());
    check_layout!(
        volume,
        cloudscape::cloud::VolumeUniforms,
        "VolumeUniforms",
        [domain_min, domain_max, light_dirs, light_steps, grid_cell, light_march_distance]
    );
    let gbuffer = validate("gbuffer", &shaders::gbuffer_module());
    check_layout!(gbuffer, cloudscape::gbuffer::CameraUniforms, "CameraUniforms", [view_proj]);
    check_layout!(gbuffer, cloudscape::gbuffer::InstanceUniforms, "InstanceUniforms", [model, normal_matrix, albedo]);
    let terrain = validate("terrain", &shaders::terrain_module());
    check_layout!(
        terrain,
        cloudscape::terrain::TerrainUniforms,
        "TerrainUniforms",
        [seed_offset, resolution, octaves, size, amplitude, frequency, base_height,]
    );
    let tonemap = validate("tonemap", &shaders::tonemap_module());
    check_layout!(tonemap, cloudscape::tonemap::TonemapUniforms, "TonemapUniforms", [exposure, encode_srgb]);
}
