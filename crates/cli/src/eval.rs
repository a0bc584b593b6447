use crate::progress::spinner;
use anyhow::Context;
use bridgerecon_geom::chamfer::{chamfer, ChamferOptions, Precision};
use bridgerecon_geom::{io, sample};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
#[command(
    long_about = "Symmetric Chamfer distance (Euclidean, not squared: mean_a min_b |a-b| + mean_b min_a |a-b|), \
its two directional means, the squared variant, Hausdorff and F-score@tau between two models.\n\n\
Inputs: point clouds (.ply without faces, .las, .laz) are used as they are; meshes (.ply with faces, .obj, .glb, .gltf) \
are sampled uniformly by area (--samples, --seed) or, with --vertices, represented by their vertices as the paper does."
)]
pub struct EvalArgs {
    /// The evaluated model (PLY, LAS, LAZ, OBJ, GLB, glTF).
    pub a: PathBuf,
    /// The reference model.
    pub b: PathBuf,
    /// Use mesh vertices instead of surface samples.
    #[arg(long)]
    pub vertices: bool,
    /// Surface samples per mesh.
    #[arg(long, default_value_t = 1_000_000)]
    pub samples: usize,
    /// Seed of the surface sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// F-score thresholds, in the models' units (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.05, 0.1, 0.25])]
    pub tau: Vec<f64>,
    /// KD-tree precision: f32 (default; neighbours chosen in f32, distances measured in f64) or f64.
    #[arg(long, default_value = "f32", value_parser = ["f32", "f64"])]
    pub precision: String,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn load(path: &Path, a: &EvalArgs, seed: u64) -> anyhow::Result<(Vec<[f64; 3]>, String)> {
    let pb = spinner(format!("reading {}", path.display()), a.json);
    let mesh = if io::is_mesh_format(path) {
        Some(io::read_mesh(path)?)
    } else if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ply"))
    {
        let d = io::ply::read_ply(path)?;
        if d.faces.is_empty() {
            pb.finish_and_clear();
            return Ok((d.cloud.positions, "points".into()));
        }
        Some(bridgerecon_geom::TriMesh {
            vertices: d.cloud.positions,
            faces: d.faces,
        })
    } else {
        None
    };
    let out = match mesh {
        None => (io::read_points(path)?.positions, "points".to_string()),
        Some(m) if a.vertices => (m.vertices, "mesh vertices".to_string()),
        Some(m) => {
            pb.set_message(format!(
                "sampling {} ({} faces)",
                path.display(),
                m.faces.len()
            ));
            (
                sample::sample_surface(&m, a.samples, seed)
                    .with_context(|| format!("sampling {}", path.display()))?,
                "surface samples".to_string(),
            )
        }
    };
    pb.finish_and_clear();
    Ok(out)
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let (pa, ka) = load(&a.a, &a, a.seed)?;
    let (pb_, kb) = load(&a.b, &a, a.seed.wrapping_add(1))?;
    let precision = if a.precision == "f64" {
        Precision::F64
    } else {
        Precision::F32
    };
    let sp = spinner(
        format!("Chamfer {} × {} points", pa.len(), pb_.len()),
        a.json,
    );
    let r = chamfer(
        &pa,
        &pb_,
        &ChamferOptions {
            thresholds: a.tau.clone(),
            precision,
        },
    )?;
    sp.finish_and_clear();
    if a.json {
        let v = serde_json::json!({"a": a.a, "b": a.b, "a_input": ka, "b_input": kb, "report": r});
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("A: {} ({} {ka})", a.a.display(), r.n_a);
        println!("B: {} ({} {kb})", a.b.display(), r.n_b);
        println!("{:<28} {:>14}", "metric", "value");
        println!("{:<28} {:>14.6}", "chamfer (A→B + B→A)", r.chamfer);
        println!("{:<28} {:>14.6}", "accuracy  mean A→B", r.accuracy);
        println!("{:<28} {:>14.6}", "completeness mean B→A", r.completeness);
        println!("{:<28} {:>14.6}", "chamfer squared", r.chamfer_squared);
        println!("{:<28} {:>14.6}", "hausdorff", r.hausdorff);
        for f in &r.fscores {
            println!(
                "{:<28} {:>14.4}   (precision {:.4}, recall {:.4})",
                format!("F-score @ {}", f.tau),
                f.fscore,
                f.precision,
                f.recall
            );
        }
        println!("{:<28} {:>14.3}", "KD-tree build s", r.build_seconds);
        println!("{:<28} {:>14.3}", "queries s", r.query_seconds);
    }
    Ok(())
}
