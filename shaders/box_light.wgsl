// The light march of the box domain's precomputations: the light volume (cloud_volume.wgsl)
// and the diffusion solve's source (cloud_diffusion.wgsl). Each of them defines
// `density_at(p)`, the density at world-space point p, and includes this file after
// common.wgsl (light_step_end, ray_box).

// The optical depth per unit extinction from p toward `dir` to the boundary of the box
// [lo, hi]: `steps` samples spaced by light_step_end (fine near p), each weighing its interval.
fn box_optical_depth(p: vec3<f32>, dir: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>, steps: u32) -> f32 {
    let r = ray_box(p, dir, lo, hi);
    let t0 = max(r.x, 0.0);
    let len = max(r.y - t0, 0.0);
    var sum = 0.0;
    var prev = 0.0;
    for (var j = 0u; j < steps; j++) {
        let end = light_step_end(j, steps);
        sum += density_at(p + dir * (t0 + 0.5 * (prev + end) * len)) * (end - prev);
        prev = end;
    }
    return sum * len;
}
