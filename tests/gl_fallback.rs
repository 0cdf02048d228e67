//! The GL fallback: wgpu's GL backend binds only the first slice of a 3D storage texture, so
//! `DensityPass` writes through a buffer there. Its volume must match the Vulkan one.
//! A machine without a GL adapter fails it (`scripts/test` installs Mesa's EGL and software GL);
//! `CLOUDSCAPE_SKIP_GL=1` skips it, saying so.

use cloudscape::{HeadlessGpu, Renderer, RendererDescriptor};

fn volume(gpu: &HeadlessGpu) -> Vec<f32> {
    let p = cloudscape_suite::test_preset();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(16, 16)).unwrap();
    r.regenerate_density(&gpu.device, &gpu.queue).unwrap();
    let bytes = r.read_density(&gpu.device, &gpu.queue).unwrap();
    bytemuck::cast_slice::<u8, u16>(&bytes).iter().map(|t| cloudscape::f16_to_f32(*t)).collect()
}

#[test]
fn gl_backend_generates_the_same_volume() {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::GL,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let Some(adapter) = cloudscape::block_on(instance.enumerate_adapters(wgpu::Backends::GL)).into_iter().next() else {
        if std::env::var_os("CLOUDSCAPE_SKIP_GL").is_some() {
            eprintln!("skipped (CLOUDSCAPE_SKIP_GL): no GL adapter on this machine");
            return;
        }
        panic!(
            "no GL adapter: install Mesa's EGL and software GL (apt-get install libegl1 libegl-mesa0 \
             libgl1-mesa-dri; scripts/test does), or set CLOUDSCAPE_SKIP_GL=1 to skip this test"
        );
    };
    let gl = HeadlessGpu::from_adapter(adapter).unwrap();
    eprintln!("GL adapter: {}", gl.adapter_description());
    let gl_volume = volume(&gl);
    let reference = volume(&cloudscape_suite::gpu());
    assert_eq!(gl_volume.len(), reference.len());
    let max_diff = gl_volume.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    let filled = reference.iter().filter(|&&d| d > 0.05).count();
    assert!(filled > 100, "the reference volume is nearly empty");
    let mean_diff = gl_volume.iter().zip(&reference).map(|(a, b)| (a - b).abs()).sum::<f32>() / reference.len() as f32;
    // Same math through two shader compilers (GLSL vs SPIR-V: fused multiply-adds, pow),
    // stored as half floats and amplified by the coverage remap: a few thousandths at most.
    // The bug this guards against leaves whole slices empty, a difference of the order of 1.
    assert!(max_diff < 0.02, "GL and primary volumes differ by up to {max_diff}");
    assert!(mean_diff < 1.0e-4, "GL and primary volumes differ by {mean_diff} on average");
    assert!(gl.uncaptured.lock().unwrap().is_empty());
}
