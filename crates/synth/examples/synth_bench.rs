//! Benchmark: samples/s in the training form (4–8 views at 256²) and seconds per
//! full workspace (24 views at 1024 × 768).
//!
//! `cargo run --release -p bridgerecon-synth --example synth_bench -- [N_TRAIN] [N_FULL] [N_SHARDED]`
//!
//! `N_SHARDED` (default 0) also writes that many training samples as shards of 64
//! into a temporary folder (2200 = the paper's training set) and times it.

use bridgerecon_synth::{
    generate_sample, training_sample, write_workspace, Preset, SynthOptions, TrainingOptions,
};
use rayon::prelude::*;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let n_train = args.first().copied().unwrap_or(8);
    let n_full = args.get(1).copied().unwrap_or(2);
    let threads = rayon::current_num_threads();

    let t = Instant::now();
    let topts = TrainingOptions::default();
    let pts: Vec<usize> = (0..n_train as u64)
        .into_par_iter()
        .map(|s| training_sample(s, &topts).map(|x| x.points.len()))
        .collect::<Result<_, _>>()?;
    let dt = t.elapsed().as_secs_f64();
    println!("| form | samples | threads | seconds | samples/s | s/sample |");
    println!("|---|---|---|---|---|---|");
    println!(
        "| training (4-8 views, 256², {}-{} pts) | {} | {} | {:.2} | {:.2} | {:.3} |",
        topts.points[0],
        topts.points[1],
        pts.len(),
        threads,
        dt,
        n_train as f64 / dt,
        dt / n_train as f64
    );

    let opts = SynthOptions::preset(Preset::Test);
    let dir = std::env::temp_dir().join("bridgerecon_synth_bench");
    let t = Instant::now();
    for s in 0..n_full as u64 {
        let sample = generate_sample(s, &opts)?;
        write_workspace(&sample, &dir.join(format!("s{s}")))?;
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "| workspace (24 views, 1024x768, written) | {} | {} | {:.2} | {:.3} | {:.2} |",
        n_full,
        threads,
        dt,
        n_full as f64 / dt,
        dt / n_full as f64
    );
    let _ = std::fs::remove_dir_all(&dir);

    let n_sharded = args.get(2).copied().unwrap_or(0);
    if n_sharded > 0 {
        let t = Instant::now();
        let sdir = std::env::temp_dir().join("bridgerecon_synth_bench_shards");
        let _ = std::fs::remove_dir_all(&sdir);
        bridgerecon_synth::generate_shards(&sdir, n_sharded, 1, 64, &topts, &|_| {})?;
        let dt = t.elapsed().as_secs_f64();
        let bytes: u64 = std::fs::read_dir(&sdir)?
            .filter_map(|e| e.ok()?.metadata().ok())
            .map(|m| m.len())
            .sum();
        println!(
            "| training shards (written, {:.0} MB) | {} | {} | {:.2} | {:.2} | {:.3} |",
            bytes as f64 / 1e6,
            n_sharded,
            threads,
            dt,
            n_sharded as f64 / dt,
            dt / n_sharded as f64
        );
        let _ = std::fs::remove_dir_all(&sdir);
    }
    Ok(())
}
