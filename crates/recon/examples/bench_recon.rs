//! Per-stage timing of [`bridgerecon_recon::reconstruct`] on a large workspace:
//! a synthetic bridge (24 views of 1024 × 768) whose dense cloud is padded to
//! `--points N` (default 5,000,000) by jittered copies of its points.
//!
//! ```text
//! cargo run --release -p bridgerecon-recon --example bench_recon -- \
//!     [--points 5000000] [--model crates/nn/tests/data/tiny] [--keep DIR] \
//!     [--obb classical|learned|both] [--second-fit]
//! ```
//!
//! `--second-fit` turns the second fit on ([`ReconOptions::second_fit`]).
//!
//! The network stages depend on the bundle (the default is the tiny random test
//! bundle: its encoder and heads cost next to nothing; pass a trained bundle for
//! real figures).

use bridgerecon_geom::io::ply::{write_ply_cloud, PlyWriteOptions};
use bridgerecon_geom::PointCloud;
use bridgerecon_recon::{reconstruct, ObbMode, ReconOptions};
use rand::{Rng, SeedableRng};
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let n: usize = arg("--points").map_or(Ok(5_000_000), |s| s.parse())?;
    let model = arg("--model").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../nn/tests/data/tiny"),
        PathBuf::from,
    );
    let keep = arg("--keep").map(PathBuf::from);
    let boxes = match arg("--obb").as_deref().unwrap_or("both") {
        "classical" => vec![ObbMode::Classical],
        "learned" => vec![ObbMode::Learned],
        "both" => vec![ObbMode::Classical, ObbMode::Learned],
        other => return Err(format!("--obb: classical, learned or both, got {other:?}").into()),
    };
    let two_fits = args.iter().any(|a| a == "--second-fit");
    let tmp = tempfile::tempdir()?;
    let ws = keep.clone().unwrap_or_else(|| tmp.path().join("ws"));
    let t = Instant::now();
    if !ws.join("dense/fused.ply").is_file() {
        let mut o = bridgerecon_synth::SynthOptions::preset(bridgerecon_synth::Preset::Demo);
        o.image_size = (1024, 768);
        o.views = 24;
        let s = bridgerecon_synth::generate_sample(11, &o)?;
        bridgerecon_synth::write_workspace(&s, &ws)?;
        let base = s.dense.positions;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut pos = Vec::with_capacity(n);
        for i in 0..n {
            let p = base[i % base.len()];
            if i < base.len() {
                pos.push(p);
            } else {
                pos.push([
                    p[0] + rng.random_range(-0.02..0.02),
                    p[1] + rng.random_range(-0.02..0.02),
                    p[2] + rng.random_range(-0.02..0.02),
                ]);
            }
        }
        write_ply_cloud(
            &ws.join("dense/fused.ply"),
            &PointCloud::from_positions(pos),
            PlyWriteOptions::default(),
        )?;
    }
    eprintln!(
        "workspace {} ready in {:.1} s",
        ws.display(),
        t.elapsed().as_secs_f64()
    );
    for obb in boxes {
        let out = tmp.path().join(format!("out-{obb:?}"));
        let r = reconstruct(
            &ws,
            &out,
            &ReconOptions {
                model: Some(model.clone()),
                obb,
                second_fit: if two_fits {
                    ReconOptions::default().bounded_second_fit()
                } else {
                    None
                },
                ..ReconOptions::default()
            },
        )?;
        println!(
            "\n{obb:?} box, {}, {} input points, {} cropped, {} views, {} components ({} threads)",
            if two_fits { "two fits" } else { "one fit" },
            r.counts.input_points,
            r.counts.cropped_points,
            r.counts.views,
            r.counts.components,
            rayon::current_num_threads()
        );
        println!("| stage | seconds |\n|---|---|");
        for s in &r.stages {
            println!("| {} | {:.3} |", s.stage, s.seconds);
        }
        println!("| **total** | **{:.3}** |", r.total_seconds);
    }
    Ok(())
}
