//! Seeded mutation fuzzing of every loader that takes a user file: preset RON, glTF / GLB,
//! `.npy` and `.vdb` density grids and weather-map PNGs. Each starts from valid files and applies
//! `CLOUDSCAPE_FUZZ_ITERATIONS` (10,000 by default) mutations with a fixed seed: bit flips,
//! random and extreme bytes, truncations, repeated chunks, length fields and numbers made huge.
//! A loader may accept or refuse a mutant, but must not panic (a panic is caught and reported
//! with the mutant's seed and index) and must not abort (an allocation from a huge length field
//! would). No GPU: the loaders parse on the CPU.
//! `CLOUDSCAPE_FUZZ_ITERATIONS=1000000 cargo test --release --test fuzz` is the longer run.

use cloudscape::{DensityGrid, NoiseTextures, Preset};

/// xorshift64*: a small deterministic generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One mutant of `seed`: one to four random edits.
fn mutate(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        if v.is_empty() {
            v.push(rng.next() as u8);
        }
        let at = rng.below(v.len());
        match rng.below(8) {
            0 => v[at] ^= 1 << rng.below(8),
            1 => v[at] = rng.next() as u8,
            2 => v[at] = [0x00, 0xff, 0x7f, 0x80][rng.below(4)],
            3 => v.truncate(at),
            4 => {
                // Repeat a chunk.
                let len = 1 + rng.below(64.min(v.len() - at));
                let chunk: Vec<u8> = v[at..at + len].to_vec();
                for _ in 0..1 + rng.below(8) {
                    v.splice(at..at, chunk.iter().copied());
                }
            }
            5 => {
                // A length field made huge (little-endian u32 / u16).
                let huge = [u32::MAX, 0x7fff_ffff, 0x4000_0000, 0x0001_0000][rng.below(4)].to_le_bytes();
                for (k, b) in huge.iter().enumerate() {
                    if at + k < v.len() {
                        v[at + k] = *b;
                    }
                }
            }
            6 => {
                // A number in text made huge, negative or not a number.
                let text: &[u8] =
                    [&b"99999999999999999999"[..], b"-1e39", b"NaN", b"1e308", b"-0", b"4294967296"][rng.below(6)];
                v.splice(at..at, text.iter().copied());
            }
            _ => {
                v.remove(at);
            }
        }
    }
    v
}

fn iterations() -> usize {
    std::env::var("CLOUDSCAPE_FUZZ_ITERATIONS").ok().and_then(|s| s.parse().ok()).unwrap_or(10_000)
}

/// Runs `load` on `iterations()` mutants of the seeds; returns (accepted, refused).
fn fuzz(name: &str, seeds: &[Vec<u8>], load: impl Fn(&[u8]) -> bool) -> (usize, usize) {
    // One loader at a time: the panic hook is process-wide (the library's own guard catches the
    // gltf crate's internal panics, and the hook keeps them quiet).
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ name.len() as u64);
    let (mut accepted, mut refused) = (0, 0);
    // The seeds themselves load.
    for s in seeds {
        assert!(load(s), "{name}: a seed file does not load");
    }
    let quiet = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut panics = Vec::new();
    for i in 0..iterations() {
        let seed = &seeds[i % seeds.len()];
        let mutant = mutate(&mut rng, seed);
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| load(&mutant))) {
            Ok(true) => accepted += 1,
            Ok(false) => refused += 1,
            Err(e) => {
                let what =
                    e.downcast_ref::<String>().cloned().or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()));
                panics.push(format!("mutant {i}: {}", what.unwrap_or_default()));
            }
        }
    }
    std::panic::set_hook(quiet);
    assert!(panics.is_empty(), "{name}: {} panics, first: {:?}", panics.len(), &panics[..panics.len().min(5)]);
    eprintln!("{name}: {} mutants, {accepted} accepted, {refused} refused, no panic", iterations());
    (accepted, refused)
}

#[test]
fn preset_ron_never_panics() {
    let seeds = vec![
        Preset::default().to_ron().into_bytes(),
        cloudscape::builtin_preset("stormy").unwrap().to_ron().into_bytes(),
        b"(layer: (layers: [(bottom: 1000.0, top: 2000.0)]), lights: [])".to_vec(),
    ];
    let (_, refused) = fuzz("preset", &seeds, |b| Preset::from_ron(&String::from_utf8_lossy(b)).is_ok());
    assert!(refused > 0);
}

#[test]
fn gltf_never_panics() {
    let tower = cloudscape_suite::gltf_gen::tower_model();
    let seeds = vec![tower.to_glb(), {
        let b = cloudscape_suite::gltf_gen::box_primitive([1.0; 3], [1.0; 4], None);
        cloudscape_suite::gltf_gen::GenModel {
            primitives: vec![b],
            nodes: vec![cloudscape_suite::gltf_gen::GenNode { mesh: Some(0), scale: 1.0, ..Default::default() }],
            roots: vec![0],
        }
        .to_glb()
    }];
    let (_, refused) = fuzz("glTF", &seeds, |b| cloudscape::load_gltf_bytes(b, "fuzz.glb").is_ok());
    assert!(refused > 0);
}

#[test]
fn npy_never_panics() {
    let grid =
        |n: u32| DensityGrid::new([n, n + 1, n + 2], (0..n * (n + 1) * (n + 2)).map(|i| (i % 7) as f32).collect());
    let seeds = vec![grid(3).unwrap().to_npy(), grid(5).unwrap().to_npy()];
    let (_, refused) = fuzz("npy", &seeds, |b| DensityGrid::from_npy(b).is_ok());
    assert!(refused > 0);
}

#[test]
fn vdb_never_panics() {
    // OpenVDB's own files (tools/vdb/make_fixtures.py): tiles, Blosc, half floats.
    let dir = cloudscape_suite::repo_root().join("tests/references/vdb");
    let seeds: Vec<Vec<u8>> =
        ["sparse.vdb", "offset_half.vdb"].iter().map(|n| std::fs::read(dir.join(n)).unwrap()).collect();
    let (_, refused) = fuzz("vdb", &seeds, |b| DensityGrid::from_vdb(b).is_ok());
    assert!(refused > 0);
}

#[test]
fn weather_png_never_panics() {
    let png = |side: u32| {
        let img = image::RgbaImage::from_fn(side, side, |x, y| image::Rgba([(x * 9) as u8, (y * 5) as u8, 200, 255]));
        let mut bytes = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).unwrap();
        bytes
    };
    let seeds = vec![png(16), png(24)];
    let path = std::path::Path::new("fuzz.png");
    let (_, refused) = fuzz("weather PNG", &seeds, |b| NoiseTextures::decode_weather_png(b, path).is_ok());
    assert!(refused > 0);
}
