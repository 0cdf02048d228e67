// Cloudscape TerrainPass: generates a heightfield terrain mesh on the GPU (the report's idea
// 4.2: "using another compute shader, I could even generate some terrain"), one invocation
// per vertex of a square grid. Height: ridged fractal noise (Musgrave, "Texturing and
// Modeling: A Procedural Approach", ch. 16), 1 - |simplex| squared per octave, normalized and
// scaled by `amplitude`. Normals from central differences of the height function.
// Vertex layout matches the G-buffer's: position, normal, uv (8 f32).
// Requires common.wgsl and noise.wgsl.

// Twin of `TerrainUniforms` in crates/cloudscape/src/terrain.rs.
struct TerrainUniforms {
    seed_offset: vec4<f32>,
    resolution: u32,
    octaves: u32,
    _pad0: u32,
    _pad1: u32,
    origin: vec4<f32>,
    size: f32,
    amplitude: f32,
    frequency: f32,
    base_height: f32,
}

@group(0) @binding(0) var<uniform> u: TerrainUniforms;
@group(0) @binding(1) var<storage, read_write> vertices: array<f32>;

// Height at a world position: tiles a tile apart sample the same function and join exactly.
fn height(xz: vec2<f32>) -> f32 {
    let q = vec3<f32>(xz.x, 0.0, xz.y) / u.size * u.frequency + u.seed_offset.xyz;
    var sum = 0.0;
    var amplitude = 1.0;
    var frequency = 1.0;
    var norm = 0.0;
    for (var i = 0u; i < u.octaves; i++) {
        let n = 1.0 - abs(simplex3(q * frequency + f32(i) * vec3<f32>(1.7, 9.2, 4.3)));
        sum += n * n * amplitude;
        norm += amplitude;
        amplitude *= 0.5;
        frequency *= 2.0;
    }
    return u.base_height + u.amplitude * sum / max(norm, 1.0e-6);
}

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= u.resolution || id.y >= u.resolution {
        return;
    }
    let uv = vec2<f32>(id.xy) / f32(u.resolution - 1u);
    // World position: the tile's center plus the grid (exact at shared edges for origins on a
    // grid of the tile's size).
    let xz = u.origin.xy + (uv - 0.5) * u.size;
    let step = u.size / f32(u.resolution - 1u);
    let h = height(xz);
    let dx = height(xz + vec2<f32>(step, 0.0)) - height(xz - vec2<f32>(step, 0.0));
    let dz = height(xz + vec2<f32>(0.0, step)) - height(xz - vec2<f32>(0.0, step));
    let n = normalize(vec3<f32>(-dx, 2.0 * step, -dz));
    let base = (id.y * u.resolution + id.x) * 8u;
    vertices[base + 0u] = xz.x;
    vertices[base + 1u] = h;
    vertices[base + 2u] = xz.y;
    vertices[base + 3u] = n.x;
    vertices[base + 4u] = n.y;
    vertices[base + 5u] = n.z;
    vertices[base + 6u] = uv.x;
    vertices[base + 7u] = uv.y;
}
