use anyhow::Context;
use bridgerecon_export as export;
use bridgerecon_tree::{AssembleOptions, LocalFrame, TreeDoc};
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    long_about = "Converts a parse tree (tree.json) into component models: .glb (one node per component, \
shared unit meshes, z-up world under a y-up root), .obj, .ply, components.csv and a self-contained viewer page. \
The bridge-local frame is placed in the world by --obb (an obb.json with tx ty rz dx dy tz dz), else by the tree's own \"obb\"."
)]
pub struct ExportArgs {
    /// The tree JSON (bridgerecon-tree format).
    pub tree: PathBuf,
    /// The 7-DoF box (obb.json) placing the tree in the world.
    #[arg(long)]
    pub obb: Option<PathBuf>,
    /// Output folder: model.glb, model.obj, model.ply, components.csv, viewer.html.
    #[arg(long)]
    pub out: PathBuf,
    /// Which files to write (comma-separated: glb,obj,ply,csv,html).
    #[arg(long, value_delimiter = ',', default_values_t = vec!["glb".to_string(), "csv".to_string(), "html".to_string()])]
    pub formats: Vec<String>,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.tree)
        .with_context(|| format!("reading {}", a.tree.display()))?;
    let doc = TreeDoc::from_json_str(&text).with_context(|| format!("{}", a.tree.display()))?;
    let frame = match &a.obb {
        Some(p) => Some(
            LocalFrame::from_json_str(
                &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
            )
            .with_context(|| format!("{}: expected tx ty rz dx dy tz dz", p.display()))?,
        ),
        None => None,
    };
    let comps = export::world_components(
        &doc,
        frame,
        &AssembleOptions::default(),
        &a.tree.display().to_string(),
    )?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut written = Vec::new();
    // Built once: written as model.glb and embedded in the viewer page.
    let glb = export::glb_bytes(&comps, &export::GlbOptions::default())?;
    for f in &a.formats {
        let path = match f.as_str() {
            "glb" => {
                let p = a.out.join("model.glb");
                bridgerecon_geom::colmap::write_atomic(&p, &glb)?;
                p
            }
            "obj" => {
                let p = a.out.join("model.obj");
                export::write_obj(&p, &comps, 24)?;
                p
            }
            "ply" => {
                let p = a.out.join("model.ply");
                export::write_ply(&p, &comps, 24)?;
                p
            }
            "csv" => {
                let p = a.out.join("components.csv");
                export::write_components_csv(&p, &comps)?;
                p
            }
            "html" => {
                let p = a.out.join("viewer.html");
                export::write_viewer_html(&p, &glb, Some(&text), "bridgerecon model")?;
                p
            }
            other => anyhow::bail!("unknown format {other:?}: expected glb, obj, ply, csv or html"),
        };
        written.push(path);
    }
    if a.json {
        println!(
            "{}",
            serde_json::json!({"components": comps.len(), "files": written})
        );
    } else {
        println!("{} components", comps.len());
        for p in &written {
            println!("  wrote {}", p.display());
        }
    }
    Ok(())
}
