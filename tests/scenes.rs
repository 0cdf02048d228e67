//! GPU tests of scenes: glTF models, shadows both ways, occlusion, the camera inside clouds,
//! terrain. Tolerances as in tests/render.rs (same metric, same reasons).

use cloudscape::{DebugView, Light, Preset, Primitive, Shape};
use cloudscape_suite::{check_reference, luminance_at, render, test_preset, Tolerance};

const TOL: Tolerance = Tolerance { flip_mean: 0.01, rel_rmse: 0.02, cloud_rmse: 0.02 };

fn tower_path() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("cloudscape-scenes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tower.glb");
    std::fs::write(&path, cloudscape_suite::gltf_gen::tower_model().to_glb()).unwrap();
    path
}

fn gltf_preset() -> Preset {
    let mut p = cloudscape_suite::scenes::scene_for_model(test_preset(), tower_path()).unwrap();
    p.quality.shadow_map_resolution = 512;
    p
}

#[test]
fn reference_gltf_scene() {
    let p = gltf_preset();
    check_reference("gltf_scene", &p, &render(&p, DebugView::Final), TOL);
}

#[test]
fn reference_terrain() {
    let mut p = cloudscape_suite::scenes::terrain_preset();
    let q = test_preset().quality;
    p.quality = cloudscape::QualityParams { shadow_map_resolution: 512, ..q };
    p.scene.terrain.as_mut().unwrap().resolution = 96;
    check_reference("terrain", &p, &render(&p, DebugView::Final), TOL);
}

fn box_at(position: [f32; 3], half_extents: [f32; 3], albedo: [f32; 3]) -> Primitive {
    Primitive { shape: Shape::Box { half_extents }, position, albedo }
}

#[test]
fn a_box_shadows_the_ground_behind_it_along_the_sun() {
    let mut p = test_preset();
    p.density.density_max = 0.0; // no clouds: only the solid shadow
    p.lights = vec![Light::directional([1.0, 1.0, 0.0], [1.0, 1.0, 1.0], 14.0)];
    p.scene.primitives = vec![box_at([0.0, 30.0, 0.0], [20.0, 30.0, 20.0], [0.5, 0.5, 0.5])];
    p.camera.position = [0.0, 400.0, -300.0];
    p.camera.target = [0.0, 0.0, 0.0];
    p.quality.shadow_map_resolution = 1024;
    let img = render(&p, DebugView::Final);
    // The sun is up and toward +x: the shadow falls toward -x.
    let shadowed = luminance_at(&img, &p, [-45.0, 0.0, 0.0], 1);
    let lit = luminance_at(&img, &p, [45.0, 0.0, 0.0], 1);
    let open = luminance_at(&img, &p, [0.0, 0.0, -80.0], 1);
    assert!(shadowed < 0.5 * lit && shadowed < 0.5 * open, "shadowed {shadowed}, lit {lit}, open {open}");
    // Without the shadow map the same point is lit.
    p.quality.shadow_map_resolution = 0;
    let unshadowed = luminance_at(&render(&p, DebugView::Final), &p, [-45.0, 0.0, 0.0], 1);
    assert!(unshadowed > 0.9 * open, "with shadows off: {unshadowed} vs open {open}");
}

#[test]
fn a_box_in_front_of_a_cloud_shows_the_box_not_the_cloud() {
    let base = test_preset();
    let mut p = base.clone();
    // A wall in front of the cloud domain (which starts at z = -1500), facing the camera.
    p.scene.primitives = vec![box_at([0.0, 650.0, -1700.0], [250.0, 150.0, 10.0], [0.6, 0.2, 0.2])];
    let with_clouds = render(&p, DebugView::Final);
    let mut clear = p.clone();
    clear.density.density_max = 0.0;
    let without_clouds = render(&clear, DebugView::Final);
    // Pixels of the wall: there are clouds behind it (in the view without the wall) ...
    let behind = render(&base, DebugView::Density);
    let (x0, y0) = cloudscape_suite::project(&p, with_clouds.width, with_clouds.height, [200.0, 760.0, -1710.0]);
    let (x1, y1) = cloudscape_suite::project(&p, with_clouds.width, with_clouds.height, [-200.0, 540.0, -1710.0]);
    let (mut wall, mut cloud_behind) = (0, 0);
    for y in y0.min(y1)..=y0.max(y1) {
        for x in x0.min(x1)..=x0.max(x1) {
            let i = (y * with_clouds.width + x) as usize;
            wall += 1;
            if behind.pixels[i][0] > 0.3 {
                cloud_behind += 1;
            }
            // ... and the wall shows its own shading, the same with or without clouds
            // (its visible face is turned away from the sun, so no cloud shadow changes it).
            for c in 0..3 {
                let (a, b) = (with_clouds.pixels[i][c], without_clouds.pixels[i][c]);
                assert!((a - b).abs() <= 1.0e-3 + 0.01 * b, "cloud drawn over the wall at ({x}, {y}): {a} vs {b}");
            }
        }
    }
    assert!(wall > 50 && cloud_behind > wall / 10, "{wall} wall pixels, {cloud_behind} with cloud behind");
}

#[test]
fn inside_the_cloud_transmittance_falls_with_distance() {
    let mut p = test_preset();
    // A thick, even layer around the camera: a weather map of full coverage (red 255) and
    // cumulonimbus type (green 255), no erosion.
    let map = std::env::temp_dir().join(format!("cloudscape-overcast-{}.png", std::process::id()));
    cloudscape::write_png(&map, 4, 4, &[255, 255, 0, 255].repeat(16)).unwrap();
    p.density.weather_map = Some(map.clone());
    p.density.worley_mix = 0.0;
    p.density.detail_strength = 0.0;
    p.lighting.cloud_absorption = 0.01;
    p.camera.position = [0.0, 1000.0, 0.0];
    p.camera.target = [0.0, 1000.0, 100.0];
    // A small near post and a large far wall behind it, both inside the cloud.
    p.scene.primitives = vec![
        box_at([0.0, 1000.0, 60.0], [3.0, 3.0, 3.0], [0.5, 0.5, 0.5]),
        box_at([0.0, 1000.0, 300.0], [200.0, 200.0, 5.0], [0.5, 0.5, 0.5]),
    ];
    let t = render(&p, DebugView::Transmittance);
    std::fs::remove_file(&map).ok();
    let near = luminance_at(&t, &p, [0.0, 1000.0, 57.0], 0);
    let far = luminance_at(&t, &p, [40.0, 1000.0, 295.0], 0);
    let sky = luminance_at(&t, &p, [0.0, 1190.0, 100.0], 0);
    assert!(near < 0.999, "no cloud between the camera and the near post: T = {near}");
    assert!(far < near * 0.8, "T to the far wall {far} is not below T to the near post {near}");
    assert!(sky <= far + 1.0e-3, "T toward the top of the layer {sky} vs far wall {far}");
    // The post fades into the cloud but still shows.
    assert!(near > 0.2, "the near post is hidden: T = {near}");
}

#[test]
fn a_missing_model_is_an_error_naming_it() {
    let mut p = test_preset();
    p.scene.models = vec![cloudscape::ModelParams {
        path: "/nonexistent/house.glb".into(),
        translation: [0.0; 3],
        rotation_degrees: [0.0; 3],
        scale: [1.0; 3],
    }];
    let gpu = cloudscape_suite::gpu();
    let err = cloudscape::Renderer::new(&gpu.device, &gpu.queue, &p, &cloudscape::RendererDescriptor::new(16, 16))
        .err()
        .expect("a missing model must fail");
    assert!(err.to_string().contains("/nonexistent/house.glb"), "{err}");
}

#[test]
fn the_terrain_mesh_has_the_requested_shape() {
    let gpu = cloudscape_suite::gpu();
    let params = cloudscape::TerrainParams { resolution: 33, ..Default::default() };
    let terrain = cloudscape::TerrainPass::new(&gpu.device, &cloudscape::TerrainDescriptor { resolution: 33 }).unwrap();
    terrain.prepare(&gpu.queue, &params).unwrap();
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    terrain.record(&mut encoder);
    gpu.queue.submit([encoder.finish()]);
    let bytes = cloudscape::read_buffer(&gpu.device, &gpu.queue, terrain.vertex_buffer()).unwrap();
    let v: &[f32] = bytemuck::cast_slice(&bytes);
    let b = params.bounds();
    let heights: Vec<f32> = v.chunks(8).map(|c| c[1]).collect();
    let (lo, hi) = heights.iter().fold((f32::MAX, f32::MIN), |(l, h), &y| (l.min(y), h.max(y)));
    assert!(lo >= b.min.y - 1e-3 && hi <= b.max.y + 1e-3, "heights {lo}..{hi} outside {b:?}");
    assert!(hi - lo > 0.2 * params.amplitude, "a flat terrain: {lo}..{hi}");
    for c in v.chunks(8) {
        let n = glam::Vec3::new(c[3], c[4], c[5]);
        assert!((n.length() - 1.0).abs() < 1e-3 && n.y > 0.0, "normal {n}");
        assert!(c[0].abs() <= params.size * 0.5 + 1e-2 && c[2].abs() <= params.size * 0.5 + 1e-2);
    }
}

#[test]
fn a_solid_between_the_sun_and_the_cloud_casts_a_dark_shaft_into_it() {
    let mut p = test_preset();
    // The sun behind the clouds (+z); a tall wall beyond them, between them and the sun.
    p.lights = vec![Light::directional([0.0, 0.35, 1.0], [1.0, 1.0, 1.0], 14.0)];
    p.scene.primitives = vec![box_at([0.0, 700.0, 1700.0], [900.0, 700.0, 20.0], [0.3, 0.3, 0.3])];
    p.quality.shadow_map_resolution = 512;
    let mask: Vec<bool> = render(&p, DebugView::Density).pixels.iter().map(|px| px[0] > 0.3).collect();
    let shadowed = render(&p, DebugView::Final);
    p.quality.shadow_map_resolution = 0;
    let unshadowed = render(&p, DebugView::Final);
    let lum = |px: &[f32; 4]| 0.2126 * px[0] + 0.7152 * px[1] + 0.0722 * px[2];
    let (mut sum_on, mut sum_off, mut n, mut darker) = (0.0, 0.0, 0, 0);
    for ((a, b), &m) in shadowed.pixels.iter().zip(&unshadowed.pixels).zip(&mask) {
        if m {
            let (la, lb) = (lum(a), lum(b));
            assert!(la <= lb * 1.001 + 1.0e-4, "a solid's shadow brightened a cloud: {la} > {lb}");
            sum_on += la;
            sum_off += lb;
            n += 1;
            if la < 0.9 * lb {
                darker += 1;
            }
        }
    }
    assert!(n > 50, "only {n} cloud pixels");
    assert!(darker > n / 20, "only {darker} of {n} cloud pixels are in the wall's shaft");
    assert!(sum_on < 0.97 * sum_off, "clouds not darkened by the wall: {sum_on} vs {sum_off}");
}

#[test]
fn several_models_each_with_its_transform() {
    let path = tower_path();
    let mut p = test_preset();
    let model = |x: f32, scale: f32| cloudscape::ModelParams {
        path: path.clone(),
        translation: [x, 0.0, 0.0],
        rotation_degrees: [0.0, 45.0, 0.0],
        scale: [scale; 3],
    };
    p.scene.models = vec![model(-500.0, 1.0), model(500.0, 0.5)];
    let gpu = cloudscape_suite::gpu();
    let r =
        cloudscape::Renderer::new(&gpu.device, &gpu.queue, &p, &cloudscape::RendererDescriptor::new(16, 16)).unwrap();
    let b = r.gbuffer_pass().caster_bounds();
    // The first tower is 240 m tall, the second half that; one at x = -500, one at x = +500.
    assert!((b.max.y - 240.0).abs() < 1.0, "{b:?}");
    assert!(b.min.x < -520.0 && b.min.x > -600.0 && b.max.x > 510.0 && b.max.x < 560.0, "{b:?}");
}

#[test]
fn a_failed_scene_change_changes_nothing() {
    // A model that fails to load is an error, and the scene stays as it was: the ground and the
    // box are still drawn (before the fix the G-buffer was already cleared).
    let mut p = test_preset();
    p.scene.primitives = vec![box_at([0.0, 150.0, 0.0], [200.0, 150.0, 200.0], [0.8, 0.2, 0.2])];
    let gpu = cloudscape_suite::gpu();
    let desc = cloudscape::RendererDescriptor::new(cloudscape_suite::TEST_WIDTH, cloudscape_suite::TEST_HEIGHT);
    let mut r = cloudscape::Renderer::new(&gpu.device, &gpu.queue, &p, &desc).unwrap();
    r.render(&gpu.device, &gpu.queue).unwrap();
    let before = r.read_hdr(&gpu.device, &gpu.queue).unwrap();
    let mut broken = p.clone();
    broken.scene.models = vec![cloudscape::ModelParams {
        path: "/nonexistent/house.glb".into(),
        translation: [0.0; 3],
        rotation_degrees: [0.0; 3],
        scale: [1.0; 3],
    }];
    broken.scene.primitives.clear();
    let err = r.set_preset(&gpu.device, &gpu.queue, &broken).expect_err("a missing model must fail");
    assert!(err.to_string().contains("/nonexistent/house.glb"), "{err}");
    assert_eq!(r.preset(), &p, "the preset is the old one");
    r.render(&gpu.device, &gpu.queue).unwrap();
    let after = r.read_hdr(&gpu.device, &gpu.queue).unwrap();
    let diff = before.pixels.iter().zip(&after.pixels).map(|(a, b)| (a[0] - b[0]).abs()).fold(0.0f32, f32::max);
    assert!(diff < 1.0e-6, "the image changed after a failed set_preset (max difference {diff})");
}

#[test]
fn host_meshes_survive_scene_changes_and_only_moving_casters_redraw_the_shadow_map() {
    let gpu = cloudscape_suite::gpu();
    let (device, queue) = (&gpu.device, &gpu.queue);
    let mut p = test_preset();
    p.quality.shadow_map_resolution = 256;
    let mut r = cloudscape::Renderer::new(device, queue, &p, &cloudscape::RendererDescriptor::new(64, 36)).unwrap();
    let cube = r.add_host_mesh(device, queue, &cloudscape::Mesh::cuboid([200.0; 3])).unwrap();
    let place = |x: f32, casts_shadow: bool| cloudscape::MeshInstance {
        mesh: cube,
        transform: glam::Mat4::from_translation(glam::Vec3::new(x, 200.0, 0.0)),
        albedo: [0.8; 3],
        casts_shadow,
    };
    let frame = |r: &mut cloudscape::Renderer| r.render(device, queue).unwrap().shadow_ms.is_some();
    r.set_host_instances(device, queue, &[place(0.0, true)]).unwrap();
    assert!(frame(&mut r), "a new caster draws the shadow map");
    assert!(!frame(&mut r), "nothing moved: the shadow map is reused");
    r.set_host_instances(device, queue, &[place(0.0, true), place(100.0, false)]).unwrap();
    frame(&mut r);
    r.set_host_instances(device, queue, &[place(0.0, true), place(150.0, false)]).unwrap();
    assert!(!frame(&mut r), "a moving instance that casts no shadow redrew the shadow map");
    r.set_host_instances(device, queue, &[place(50.0, true), place(150.0, false)]).unwrap();
    assert!(frame(&mut r), "a moving caster must redraw the shadow map");
    // A scene change rebuilds the preset's meshes; the host's stay and are still drawn.
    let before = r.read_hdr(device, queue).unwrap();
    let mut q = p.clone();
    q.scene.ground_albedo = [0.3, 0.3, 0.3];
    r.set_preset(device, queue, &q).unwrap();
    r.set_preset(device, queue, &p).unwrap();
    r.render(device, queue).unwrap();
    assert_eq!(r.read_hdr(device, queue).unwrap(), before, "the host's meshes did not survive the scene rebuild");
    // A bad instance is an error and the placement stays.
    let bad =
        cloudscape::MeshInstance { transform: glam::Mat4::from_scale(glam::Vec3::splat(f32::NAN)), ..place(0.0, true) };
    assert!(r.set_host_instances(device, queue, &[bad]).is_err());
    r.render(device, queue).unwrap();
    assert_eq!(r.read_hdr(device, queue).unwrap(), before);
    // And the host's cube is in the picture.
    r.set_host_instances(device, queue, &[]).unwrap();
    r.render(device, queue).unwrap();
    assert_ne!(r.read_hdr(device, queue).unwrap(), before, "the host's cube is not in the view");
}
