//! Renders a glTF model standing on the ground under clouds, to PNG and/or EXR.
//!
//! ```text
//! cargo run --release --example gltf_scene                    # a generated tower
//! cargo run --release --example gltf_scene -- path/to/model.glb --out model.png
//! ```
//! The camera frames the model's bounds and the cloud layer is placed above it, scaled to its
//! size; the camera flags (`--camera-position`, `--camera-target`, `--fov-y-degrees`) override the framing.

use clap::Parser;
use cloudscape::Preset;
use cloudscape_suite::cli::{exit_on_error, StillArgs};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    version,
    about = "Render a glTF model under volumetric clouds",
    after_help = "Examples:\n  cargo run --release --example gltf_scene                          # a generated tower\n  cargo run --release --example gltf_scene -- path/to/model.glb --out model.png"
)]
struct Args {
    /// A .gltf or .glb file; without one, a generated tower is used.
    model: Option<PathBuf>,
    #[command(flatten)]
    still: StillArgs,
}

fn main() -> std::process::ExitCode {
    cloudscape_suite::cli::init_logging();
    let args = Args::parse();
    exit_on_error((|| {
        let path = match args.model.clone() {
            Some(p) => p,
            None => {
                let dir = std::env::temp_dir().join("cloudscape-generated");
                std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
                let path = dir.join("tower.glb");
                std::fs::write(&path, cloudscape_suite::gltf_gen::tower_model().to_glb()).map_err(|e| e.to_string())?;
                path
            }
        };
        let base = args.still.base_preset(Preset::default())?;
        let preset = args.still.apply(cloudscape_suite::scenes::scene_for_model(base, path)?)?;
        args.still.render(&preset, "gltf_scene")
    })())
}
