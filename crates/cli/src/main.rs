//! `bridgerecon-cli`: UAV photogrammetry of long-span bridges → component models.
//!
//! Exit codes: 0 success, 1 failure (bad input, I/O), 2 usage error (from clap).

mod eval;
mod export;
mod info;
mod progress;
mod reconstruct;
mod synth;
mod train;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "bridgerecon-cli", version, about = "UAV photographs of a long-span bridge → a component-level, topology-aware 3D model", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Chamfer distance, F-score and Hausdorff between two models (point clouds or meshes).
    Eval(eval::EvalArgs),
    /// Report what a COLMAP workspace holds and what is missing.
    Info(info::InfoArgs),
    /// Reconstruct a component model (model.glb, tree.json, components.csv, viewer, report) from a COLMAP workspace.
    Reconstruct(reconstruct::ReconstructArgs),
    /// Generate synthetic bridges with simulated UAV photogrammetry (COLMAP workspaces + ground truth).
    Synth(synth::SynthArgs),
    /// Train / evaluate / export the networks (runs `python -m bridgerecon.cli` in the project's .venv).
    Train(train::TrainArgs),
    /// Convert a parse tree (tree.json + OBB) into .glb / .obj / .ply / components.csv / viewer page.
    Export(export::ExportArgs),
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Eval(a) => eval::run(a),
        Command::Info(a) => info::run(a),
        Command::Reconstruct(a) => reconstruct::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Export(a) => export::run(a),
        Command::Train(a) => train::run(a),
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
