//! The embedding path of `examples/embed.rs`: a host's own color and depth, clouds added by
//! `DensityPass` + `CloudPass` in host mode.

#[path = "../examples/embed.rs"]
mod embed;

#[test]
fn clouds_composite_over_the_host_frame_and_respect_its_depth() {
    let gpu = cloudscape_suite::gpu();
    let frame = embed::render_embedded(&gpu.device, &gpu.queue, 160, 90).unwrap();
    let clear = [0.2f32, 0.35, 0.65];
    let is_clear = |p: &[f32; 4]| (0..3).all(|c| (p[c] - clear[c]).abs() < 2.0e-3);
    let (mut tower, mut changed_sky) = (0, 0);
    for (host, out) in frame.host.pixels.iter().zip(&frame.composited.pixels) {
        if is_clear(host) {
            if (0..3).any(|c| (out[c] - host[c]).abs() > 0.02) {
                changed_sky += 1;
            }
        } else {
            tower += 1;
            // The tower stands in front of the cloud domain: no cloud may be drawn over it.
            // Its color may only darken (cloud shadows, host_shadow = 1).
            for c in 0..3 {
                assert!(
                    out[c] <= host[c] * 1.002 + 1.0e-4,
                    "cloud light drawn over the host's geometry: {out:?} over {host:?}"
                );
            }
        }
    }
    let total = frame.host.pixels.len();
    assert!(tower > total / 20, "the host's tower covers only {tower} pixels");
    assert!(changed_sky > total / 20, "clouds changed only {changed_sky} background pixels");
    assert!(gpu.uncaptured.lock().unwrap().is_empty());
}
