//! Renders a still of the clouds to PNG (tonemapped sRGB) and/or EXR (linear radiance).
//!
//! ```text
//! cargo run --release --example still                     # clouds.png + clouds.exr
//! cargo run --release --example still -- --out sky.exr --sun-dir 0.3,0.2,1 --seed 7
//! cargo run --release --example still -- --print-preset > my.ron
//! cargo run --release --example still -- --preset my.ron
//! ```

use clap::Parser;
use cloudscape_suite::cli::{exit_on_error, StillArgs};

#[derive(Parser, Debug)]
#[command(
    version,
    about = "Render volumetric clouds over a ground plane to a PNG and/or a linear EXR",
    after_help = "Examples:\n  cargo run --release --example still                                   # clouds.png + clouds.exr\n  cargo run --release --example still -- --out sky.exr --sun-dir 0.3,0.2,1 --seed 7\n  cargo run --release --example still -- --builtin sunset --exposure 3\n  cargo run --release --example still -- --light directional:0.3,0.5,0.8:1,0.9,0.8:12 --time 60\n  cargo run --release --example still -- --print-preset > my.ron\n  cargo run --release --example still -- --preset my.ron --quality reference"
)]
struct Args {
    #[command(flatten)]
    still: StillArgs,
}

fn main() -> std::process::ExitCode {
    cloudscape_suite::cli::init_logging();
    let args = Args::parse().still;
    exit_on_error((|| {
        let preset = args.apply(args.base_preset(cloudscape::Preset::default())?)?;
        args.render(&preset, "clouds")
    })())
}
