//! `cargo run --release -p cloudscape-editor [-- --preset FILE.ron]`
//! Smoke test: `--frames N --screenshot PATH` renders N viewport frames, writes a screenshot of
//! the window and exits.

use clap::Parser;
use cloudscape_editor::{EditorApp, EditorOptions};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(about = "Tune Cloudscape's volumetric clouds live")]
struct Args {
    /// A preset to open.
    #[arg(long)]
    preset: Option<PathBuf>,
    /// Exit after rendering this many viewport frames.
    #[arg(long)]
    frames: Option<u64>,
    /// With --frames: write a PNG screenshot of the window before exiting.
    #[arg(long)]
    screenshot: Option<PathBuf>,
    /// Window width in points.
    #[arg(long, default_value_t = 1280.0)]
    width: f32,
    /// Window height in points.
    #[arg(long, default_value_t = 800.0)]
    height: f32,
    /// Interactive mode's budget for the cloud work, milliseconds of GPU time a frame.
    #[arg(long, default_value_t = 33.0)]
    budget_ms: f64,
    /// Start in Still mode (the preset's own quality) instead of Interactive.
    #[arg(long)]
    still: bool,
    /// Viewport resolution as a fraction of its pixels (0.25 to 1).
    #[arg(long, default_value_t = 0.5)]
    render_scale: f32,
}

fn main() -> std::process::ExitCode {
    // The library's warnings (what it changes or drops) on stderr; RUST_LOG picks the level.
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn"))
        .format_timestamp(None)
        .try_init()
        .ok();
    let args = Args::parse();
    if args.screenshot.is_some() && args.frames.is_none() {
        eprintln!("error: --screenshot needs --frames N");
        return std::process::ExitCode::FAILURE;
    }
    if !(args.budget_ms.is_finite() && args.budget_ms > 0.0) {
        eprintln!("error: --budget-ms must be a positive number of milliseconds, got {}", args.budget_ms);
        return std::process::ExitCode::FAILURE;
    }
    for (name, v) in [("--width", args.width), ("--height", args.height)] {
        if !(v.is_finite() && (200.0..=16384.0).contains(&v)) {
            eprintln!("error: {name} must be a window size in points between 200 and 16384, got {v}");
            return std::process::ExitCode::FAILURE;
        }
    }
    if !(0.25..=1.0).contains(&args.render_scale) {
        eprintln!("error: --render-scale must be between 0.25 and 1, got {}", args.render_scale);
        return std::process::ExitCode::FAILURE;
    }
    let options = cloudscape_editor::native_options("Cloudscape editor", [args.width, args.height]);
    let failed = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let editor = EditorOptions {
        failed: failed.clone(),
        preset: args.preset,
        frames: args.frames,
        screenshot: args.screenshot,
        budget_ms: args.budget_ms,
        still: args.still,
        render_scale: args.render_scale,
    };
    let result =
        eframe::run_native("Cloudscape editor", options, Box::new(move |cc| Ok(Box::new(EditorApp::new(cc, editor)))));
    match result {
        Ok(()) if failed.load(std::sync::atomic::Ordering::SeqCst) => std::process::ExitCode::FAILURE,
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
