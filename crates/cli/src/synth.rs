use crate::progress::bar;
use anyhow::Context;
use bridgerecon_synth::{
    generate_dataset, generate_shards, Preset, SparseFormat, SynthOptions, TrainingOptions,
};
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    long_about = "Generates procedural long-span bridges and simulates their UAV photogrammetry. \
Each sample is a COLMAP workspace (images/, sparse/0/, dense/fused.ply) with its ground truth in labels/ \
(tree.json, obb.json, components.json, gt_mesh.ply, gt_points.ply). Samples are written to a temporary folder \
and renamed when complete; re-running with the same arguments resumes. Same seed, same bytes."
)]
pub struct SynthArgs {
    /// Output folder (created); samples go to DIR/sample_NNNNNN/.
    #[arg(long)]
    pub out: PathBuf,
    /// Number of samples.
    #[arg(long, default_value_t = 1)]
    pub count: usize,
    /// Dataset seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Parameter preset: train, test (disjoint seeds) or demo (one mid-size bridge).
    #[arg(long, default_value = "demo", value_parser = ["train", "test", "demo"])]
    pub preset: String,
    /// Image size W H in pixels (default: the preset's).
    #[arg(long, num_args = 2, value_names = ["W", "H"])]
    pub image_size: Option<Vec<u32>>,
    /// Number of views (images) per sample (default: the preset's).
    #[arg(long)]
    pub views: Option<usize>,
    /// sparse/0 encoding.
    #[arg(long, default_value = "binary", value_parser = ["binary", "text"])]
    pub sparse: String,
    /// Output form: `workspace` (COLMAP workspaces + labels/) or `shards` (the compact
    /// training form: sparse cloud, square views with masks at --image-size W, labels;
    /// DIR/shard_NNNNNN.brs, see docs/synth.md).
    #[arg(long, default_value = "workspace", value_parser = ["workspace", "shards"])]
    pub format: String,
    /// Samples per shard (--format shards).
    #[arg(long, default_value_t = 64)]
    pub per_shard: usize,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: SynthArgs) -> anyhow::Result<()> {
    let preset = match a.preset.as_str() {
        "train" => Preset::Train,
        "test" => Preset::Test,
        _ => Preset::Demo,
    };
    let mut opts = SynthOptions::preset(preset);
    if let Some(s) = &a.image_size {
        opts.image_size = (s[0], s[1]);
    }
    if let Some(v) = a.views {
        opts.views = v;
    }
    opts.sparse_format = if a.sparse == "text" {
        SparseFormat::Text
    } else {
        SparseFormat::Binary
    };
    let pb = bar(a.count as u64, "synth", a.json);
    let t = std::time::Instant::now();
    let progress = |n: usize| pb.set_position(n as u64);
    let written = if a.format == "shards" {
        let mut t = TrainingOptions {
            preset,
            ..TrainingOptions::default()
        };
        if let Some(s) = &a.image_size {
            anyhow::ensure!(
                s[0] == s[1],
                "--format shards takes square views: --image-size {} {} is not square",
                s[0],
                s[1]
            );
            t.size = s[0];
        }
        if let Some(v) = a.views {
            t.views = [v, v];
        }
        generate_shards(&a.out, a.count, a.seed, a.per_shard, &t, &progress)
    } else {
        generate_dataset(&a.out, a.count, a.seed, &opts, &progress)
    }
    .with_context(|| format!("generating samples into {}", a.out.display()))?;
    pb.finish_and_clear();
    let secs = t.elapsed().as_secs_f64();
    let unit = if a.format == "shards" {
        "shards"
    } else {
        "samples"
    };
    let total = if a.format == "shards" {
        a.count.div_ceil(a.per_shard.max(1))
    } else {
        a.count
    };
    if a.json {
        println!(
            "{}",
            serde_json::json!({"out": a.out, "format": a.format, "samples": a.count, "unit": unit,
                "written": written, "skipped": total - written, "seconds": secs})
        );
    } else {
        println!(
            "{} samples in {} ({written} {unit} written, {} already there) in {secs:.1} s",
            a.count,
            a.out.display(),
            total - written
        );
    }
    Ok(())
}
