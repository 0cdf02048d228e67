//! `cargo run --release -p cloudscape-editor [-- --preset FILE.ron]`
//! Smoke test: `--frames N --screenshot PATH` renders N viewport frames, writes a screenshot of
//! the window and exits.

use clap::Parser;
use cloudscape_editor::{EditorApp, EditorOptions};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    version,
    about = "Tune Cloudscape's volumetric clouds live",
    after_help = "Examples:\n  cargo run --release -p cloudscape-editor\n  cargo run --release -p cloudscape-editor -- --preset my.ron --budget-ms 50\n  cargo run --release -p cloudscape-editor -- --frames 3 --screenshot shot.png"
)]
struct Args {
    /// A preset to open.
    #[arg(long, value_name = "FILE.ron")]
    preset: Option<PathBuf>,
    /// Exit after rendering this many viewport frames.
    #[arg(long, value_name = "N")]
    frames: Option<u64>,
    /// With --frames: write a PNG screenshot of the window before exiting.
    #[arg(long, value_name = "PATH", requires = "frames")]
    screenshot: Option<PathBuf>,
    /// Window width in points.
    #[arg(long, default_value_t = 1280.0, value_name = "POINTS", value_parser = cloudscape_editor::args::window_size)]
    width: f32,
    /// Window height in points.
    #[arg(long, default_value_t = 800.0, value_name = "POINTS", value_parser = cloudscape_editor::args::window_size)]
    height: f32,
    /// Interactive mode's budget for the cloud work, milliseconds of GPU time a frame.
    #[arg(long, default_value_t = 33.0, value_name = "MS", value_parser = cloudscape_editor::args::budget)]
    budget_ms: f64,
    /// Start in Still mode (the preset's own quality) instead of Interactive.
    #[arg(long)]
    still: bool,
    /// Viewport resolution as a fraction of its pixels (0.25 to 1).
    #[arg(long, default_value_t = 0.5, value_name = "FRACTION", value_parser = cloudscape_editor::args::render_scale)]
    render_scale: f32,
}

fn main() -> std::process::ExitCode {
    // The library's warnings (what it changes or drops) on stderr; RUST_LOG picks the level.
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn"))
        .format_timestamp(None)
        .try_init()
        .ok();
    let args = Args::parse();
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
