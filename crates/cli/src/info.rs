use anyhow::Context;
use bridgerecon_geom::Workspace;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct InfoArgs {
    /// A COLMAP workspace folder (images/, sparse/0/ or sparse/, optional dense/fused.ply).
    pub workspace: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: InfoArgs) -> anyhow::Result<()> {
    let ws = Workspace::open(&a.workspace)
        .with_context(|| format!("opening workspace {}", a.workspace.display()))?;
    if a.json {
        let v = serde_json::json!({
            "root": ws.root,
            "sparse_dir": ws.sparse_dir,
            "sparse_format": ws.sparse_format,
            "images_dir": ws.images_dir,
            "dense_ply": ws.dense_ply,
            "cameras": ws.reconstruction.cameras.len(),
            "images": ws.reconstruction.images.len(),
            "points3d": ws.reconstruction.points3d.len(),
            "report": ws.report,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("workspace {}", ws.root.display());
        for f in &ws.report.found {
            println!("  found:   {f}");
        }
        for m in &ws.report.missing {
            println!("  missing: {m}");
        }
        for w in &ws.report.warnings {
            println!("  warning: {w}");
        }
    }
    Ok(())
}
