//! `corridor-annotator DIR [--annotator NAME] [--mode annotate|judge]`

use clap::Parser;
use corridor_annotator::{AnnotatorApp, Mode};
use std::path::PathBuf;

/// Mark corridor images for the corridor labeler, or judge the unreliable ones LEFT/RIGHT.
///
/// Annotate mode: click the vanishing point, then a point of the median line below it (or press
/// M and click the ends of floor–wall edges, left and right). x_v, θ_v and ω show as you go.
/// Every confirmed change is appended to DIR/annotations.jsonl and fsync'd; reopening DIR
/// restores everything, undo/redo history included. Press F1 for all keys.
///
/// Judge mode: the images marked unreliable, three passes each freshly shuffled; ← LEFT,
/// → RIGHT, ↓ unsure. Answers go to DIR/judgments.csv at once; reopening resumes.
///
/// Example: corridor-annotator sample_data --annotator alice
///          corridor-annotator sample_data --annotator alice --mode judge
#[derive(Parser, Debug)]
#[command(version, verbatim_doc_comment)]
struct Args {
    /// Folder of .jpg/.png images (searched recursively); the journal lives here.
    dir: PathBuf,
    /// Your name, written into every record.
    #[arg(long, default_value_t = default_annotator())]
    annotator: String,
    #[arg(long, value_enum, default_value_t = Mode::Annotate)]
    mode: Mode,
    /// Judge mode: seed for the pass shuffles (default: fresh random seeds, stored per row).
    #[arg(long)]
    seed: Option<u64>,
}

fn default_annotator() -> String {
    std::env::var("USER").ok().filter(|u| !u.is_empty()).unwrap_or_else(|| "annotator".into())
}

fn main() {
    let args = Args::parse();
    let app = match AnnotatorApp::open(&args.dir, &args.annotator, args.mode, args.seed) {
        Ok(app) => app,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    };
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 820.0]).with_title("corridor-annotator"),
        ..Default::default()
    };
    if let Err(e) = eframe::run_native("corridor-annotator", options, Box::new(|_cc| Ok(Box::new(app)))) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
