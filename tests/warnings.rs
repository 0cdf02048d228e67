//! What the library changes or drops without an error is logged, once: step counts past
//! llvmpipe's loop cap (the GL backend's disabled accelerations need a GL adapter, and the glTF
//! warnings are in `Model::warnings`, tested in tests/gltf.rs).

use std::sync::Mutex;

static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());

struct Capture;

impl log::Log for Capture {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            LOG.lock().unwrap().push(r.args().to_string());
        }
    }
    fn flush(&self) {}
}

#[test]
fn steps_past_the_loop_cap_warn_once() {
    log::set_logger(&Capture).ok();
    log::set_max_level(log::LevelFilter::Warn);
    let gpu = cloudscape_suite::gpu();
    if !gpu.adapter_description().contains("llvmpipe") {
        panic!("this test runs on lavapipe (scripts/test selects it); adapter: {}", gpu.adapter_description());
    }
    let mut p = cloudscape_suite::test_preset();
    p.quality.primary_steps = 700;
    p.quality.light_steps = 100;
    let desc = cloudscape::RendererDescriptor::new(8, 8);
    let mut r = cloudscape::Renderer::new(&gpu.device, &gpu.queue, &p, &desc).unwrap();
    for _ in 0..3 {
        r.render(&gpu.device, &gpu.queue).unwrap();
    }
    let count = |needle: &str| LOG.lock().unwrap().iter().filter(|m| m.contains(needle)).count();
    assert_eq!(count("loop iterations"), 1, "{:?}", LOG.lock().unwrap());
    // Within the cap: no warning.
    LOG.lock().unwrap().clear();
    let mut ok = cloudscape_suite::test_preset();
    ok.quality.primary_steps = 384;
    ok.quality.light_steps = 96;
    let mut r = cloudscape::Renderer::new(&gpu.device, &gpu.queue, &ok, &desc).unwrap();
    r.render(&gpu.device, &gpu.queue).unwrap();
    assert_eq!(count("loop iterations"), 0, "{:?}", LOG.lock().unwrap());
}
