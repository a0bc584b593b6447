use crate::progress::spinner;
use anyhow::Context;
use bridgerecon_recon::{reconstruct_with_progress, ObbMode, Progress, ReconOptions};
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    long_about = "Reconstructs a component-level model from a COLMAP workspace (real or synthetic): \
sphere filter, oriented box (learned networks or the classical estimate), crop to the bridge-local frame, \
views + masks, encoder, level-by-level tree decoding, assembly, export.\n\n\
Writes DIR/model.glb, DIR/tree.json, DIR/components.csv, DIR/viewer.html and DIR/report.json (timings per stage, \
the box, counts, warnings). Nothing appears in DIR unless the run completes.\n\n\
Points: WORKSPACE/dense/fused.ply when present, else --points FILE (PLY/LAS/LAZ), else the sparse points (with a warning)."
)]
pub struct ReconstructArgs {
    /// A COLMAP workspace folder (images/, sparse/0/ or sparse/, optional dense/fused.ply).
    pub workspace: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Model bundle folder (docs/model-bundle.md); default: models/default beside the binary's project.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Number of photographs fed to the encoder (default: the bundle's).
    #[arg(long)]
    pub views: Option<usize>,
    /// A point cloud (PLY/LAS/LAZ) to use when the workspace has no dense/fused.ply.
    #[arg(long)]
    pub points: Option<PathBuf>,
    /// Oriented box: `learned` (the bundle's networks), `classical` (roi's estimate), or
    /// a box JSON file to use as given (tx ty rz dx dy tz dz, e.g. a surveyed box or a
    /// synthetic sample's labels/obb.json).
    #[arg(long, default_value = "learned", value_name = "learned|classical|FILE")]
    pub obb: String,
    /// Seed of the point sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Keep the decoder's numbers: skip the fit of the tree to the cropped cloud (the
    /// fit keeps the decoded structure and changes positions, sizes, copy counts and
    /// steps only where that brings the model closer to the points).
    #[arg(long)]
    pub no_fit: bool,
    /// Keep the estimated box as the networks (or the classical estimate) gave it:
    /// skip shrinking it to the 0.5 % / 99.5 % quantiles of the points inside it.
    #[arg(long)]
    pub no_tighten: bool,
    /// Keep the estimated box's yaw and its tightened width: skip turning it (±0.06
    /// rad) to where the points above the ground are most concentrated across the bridge and
    /// setting its width to them (a yaw a few hundredths off makes the box of a long
    /// bridge tens of metres too wide).
    #[arg(long)]
    pub no_refine_box: bool,
    /// Keep the estimated box's length: skip growing it along the bridge to where the
    /// deck's points end (slices at deck level that hold points within the box's
    /// width and few beside it; the box networks' boxes are often short, which cuts
    /// the abutments out of the crop).
    #[arg(long)]
    pub no_refine_length: bool,
    /// Keep the estimated box's axis: skip turning a box that lies across the long
    /// axis of the points above the ground onto it (a box network can take a
    /// short, wide bridge's width for its length).
    #[arg(long)]
    pub no_refine_axis: bool,
    /// Keep the decoder's panel row with a given box (--obb FILE) too: by default it
    /// gets the panel count and length that the deck's strip of points shows (a
    /// period along the half deck, in phase at mid-span, the deck ending 6 m inside
    /// a cable-stayed bridge's box, 42 m inside a suspension bridge's;
    /// `report.json`: `deck_panels`).
    #[arg(long)]
    pub no_deck_panels: bool,
    /// Set the panel row from the deck's strip with an estimated box too (learned or
    /// classical), the deck ending where its panels are last seen (off by default:
    /// no closer on the 20 table bridges).
    #[arg(long, conflicts_with = "no_deck_panels")]
    pub deck_panels_estimated: bool,
    /// Keep the decoder's cable-stayed fans with a given box (--obb FILE) too: by
    /// default each gets the count, first anchor and step of the deck anchors that
    /// the points above the deck show (each point projected from its tower anchor
    /// onto the deck), and its tower anchors where those points gather best
    /// (`report.json`: `cable_fans`); then its stays are laid in the plane across
    /// the bridge that the points along them show (`report.json`: `fan_planes`).
    #[arg(long)]
    pub no_cable_fans: bool,
    /// Set the cable fans from the points above the deck with an estimated box too
    /// (off by default: no closer on the 20 table bridges).
    #[arg(long, conflicts_with = "no_cable_fans")]
    pub cable_fans_estimated: bool,
    /// Leave a box girder's segment to the fit: by default, where the deck's panels
    /// are set, the panel row's segment is made one panel long, level, and as deep
    /// and wide as the deck's band and strip show, and the fit keeps it
    /// (`report.json`: `deck_panels.segment`).
    #[arg(long)]
    pub no_box_girder: bool,
    /// Keep the decoder's row of auxiliary piers and its abutment with a given box
    /// (--obb FILE) too: by default the row gets the count, first place and step of
    /// the piers that the points under the deck show beyond the outermost tower,
    /// standing evenly from it (a tree without a row gets one put in before its
    /// abutment; a row where the cloud shows no pier is taken out), and the abutment
    /// is set upright under the deck's end, 1 m in under it to 7 m on or the box's
    /// end and 1 m wider than the deck each side (where the panels placed the deck's
    /// end; else where the points under the deck show it ending) (`report.json`:
    /// `pier_rows` with each row's `edit`: set, added or removed; `abutment`, its
    /// `faces_from`).
    #[arg(long)]
    pub no_pier_rows: bool,
    /// Keep the decoder's mirror planes: by default the tree's reflections across the
    /// bridge near its middle are set onto the box's mid-plane, those along it onto the
    /// plane about which the cloud is its own mirror image, and the fit keeps them
    /// (`report.json`: `mirror_planes`, each plane's `plane_m` decoded and set).
    #[arg(long)]
    pub no_mirror_planes: bool,
    /// Leave the decoded towers' heights to the fit: by default every irregular leaf
    /// reaching over half the box's height (a tower) is stretched to stand on the
    /// box's floor and reach its top, and the fit keeps its height (`report.json`:
    /// `tower_heights`, each tower's foot and top as decoded, metres from the box's
    /// middle).
    #[arg(long)]
    pub no_tower_heights: bool,
    /// Let every point of the model's surface count in full in the fit: by default
    /// the points that no two registered cameras see (facing away from them, or
    /// outside their images) count at half weight on the model's side of its cost.
    #[arg(long)]
    pub no_visibility: bool,
    /// Set the row of piers and the abutment from the points under the deck with an
    /// estimated box too (off by default: no closer on the 20 table bridges).
    #[arg(long, conflicts_with = "no_pier_rows")]
    pub pier_rows_estimated: bool,
    /// Keep the estimated box's top at the 99.5 % quantile of the heights inside it:
    /// skip setting it to the highest column of points over its footprint (each
    /// column's 4th highest point, up to two box heights above; a tower's top holds
    /// too few points for the quantile).
    #[arg(long)]
    pub no_refine_top: bool,
    /// Make the model for the refined box only: skip also running views → search for
    /// the tightened box and keeping the model closer to the cloud (about halves the
    /// time of those stages when the refinement turned the box).
    #[arg(long)]
    pub one_box: bool,
    /// Cost evaluations the fit may make (more: slower, closer).
    #[arg(long, default_value_t = bridgerecon_tree::FitOptions::default().max_evaluations)]
    pub fit_evaluations: usize,
    /// The fit's price of a component, in cloud points at the full truncation (higher:
    /// fewer copies added; 0: copies cost nothing).
    #[arg(long, default_value_t = bridgerecon_tree::FitOptions::default().component_cost)]
    pub fit_component_cost: f64,
    /// The largest spacing of the model's surface points in the fit (local units, 1 =
    /// the box height): a model of many components gets more points rather than a
    /// coarser spacing.
    #[arg(long, default_value_t = bridgerecon_tree::FitOptions::default().max_spacing)]
    pub fit_max_spacing: f64,
    /// The fit weighs the model's surface points by the area each stands for (a
    /// member's few points stand for all of its surface): `true` or `false`.
    #[arg(long, default_value_t = bridgerecon_tree::FitOptions::default().area_weighted, action = clap::ArgAction::Set)]
    pub fit_area_weighted: bool,
    /// How many times its decoded size a member's section may grow in the fit (and
    /// then never wider than the box); `inf`: unbounded.
    #[arg(long, default_value_t = bridgerecon_tree::FitOptions::default().max_section_growth)]
    pub fit_max_section_growth: f64,
    /// The fit truncates the model's distances to the cloud at this (local units, 1 =
    /// the box height) rather than at its final τ of 0.03, so members in the air cost
    /// their distance (when τ is smaller); 0: at τ.
    #[arg(long, default_value_t = bridgerecon_tree::FitOptions::default().model_truncate)]
    pub fit_model_truncate: f64,
    /// The least a row of copies may fill in the fit: its step over its copy's extent
    /// along it (1: copies end to end; under 1 they overlap), or the decoded row's
    /// fill where that is lower; 0: no limit (the fit may pile copies into one another).
    #[arg(long, default_value_t = bridgerecon_tree::FitOptions::default().min_row_fill)]
    pub fit_min_row_fill: f64,
    /// Fit the kept box's decoded tree a second time (the same options but the
    /// section growth and model truncation below), search both and keep the model
    /// closer to the cloud: on the synthetic test bridges a little closer on
    /// average, and about 1.6 times the time.
    #[arg(long)]
    pub second_fit: bool,
    /// The second fit's section growth (`inf`: unbounded).
    #[arg(long, default_value_t = 4.0)]
    pub second_fit_max_section_growth: f64,
    /// The second fit's model truncation (local units; 0: at τ).
    #[arg(long, default_value_t = bridgerecon_tree::FitOptions::default().model_truncate)]
    pub second_fit_model_truncate: f64,
    /// Keep the decoded structure: skip trying the node classifier's runner-up type
    /// where it was unsure (each try decodes that subtree again, fits it and keeps
    /// it only when the model comes closer to the points). Needs the fit. The cuboids
    /// for unexplained points come after it (`--no-fill`).
    #[arg(long)]
    pub no_search: bool,
    /// Alternatives the structure search may try.
    #[arg(long, default_value_t = bridgerecon_tree::SearchOptions::default().max_tries)]
    pub search_tries: usize,
    /// Fit evaluations of each alternative the search tries.
    #[arg(long, default_value_t = bridgerecon_tree::SearchOptions::default().evaluations)]
    pub search_evaluations: usize,
    /// A node is tried with its runner-up type when the classifier gave that type at
    /// least this probability.
    #[arg(long, default_value_t = bridgerecon_tree::SearchOptions::default().min_prob)]
    pub search_min_prob: f32,
    /// Add nothing for the cloud the model leaves unexplained: skip giving each group
    /// of points farther than the fit's truncation from the model (at least 0.2 % of
    /// the cloud, 26-connected cells) a cuboid, fitted and kept only where the model
    /// comes closer to the points (parts the decoder left out, such as an abutment).
    #[arg(long)]
    pub no_fill: bool,
    /// The most cuboids added for unexplained points.
    #[arg(long, default_value_t = bridgerecon_tree::FillOptions::default().max_parts)]
    pub fill_parts: usize,
    /// The smallest group of unexplained points given a cuboid, as a fraction of the
    /// fit's cloud.
    #[arg(long, default_value_t = bridgerecon_tree::FillOptions::default().min_fraction)]
    pub fill_min_fraction: f64,
    /// Keep every part of the tree: skip removing the parts that explain no points
    /// (a child of a split whose removal brings the model closer to the points).
    #[arg(long)]
    pub no_prune: bool,
    /// The truncation, in box heights, of the plain two-sided distance (no price
    /// per component) that must fall for the search to keep an alternative or
    /// remove a part.
    #[arg(long, default_value_t = bridgerecon_tree::SearchOptions::default().plain_truncate)]
    pub search_truncate: f64,
    /// Pruning removes a part only when the parts removed explain at most this
    /// fraction of the cloud (points within the fit's final truncation of the model
    /// before, farther after): 0 removes only parts far from every point, 1 lets the
    /// plain distance alone decide.
    #[arg(long, default_value_t = bridgerecon_tree::SearchOptions::default().prune_support)]
    pub prune_support: f64,
    /// Fit the model to every cropped point: do not leave out the points that lie in
    /// a thin layer on the lowest points of the box's bottom (the terrain under the
    /// bridge). The encoder always sees all of them.
    #[arg(long)]
    pub keep_ground: bool,
    /// Triangles of the mesh each irregular shape (a tower) is given from its
    /// occupancy grid (marching cubes, then simplified); 0 keeps the grids (16³
    /// numbers each in the data size).
    #[arg(long, default_value_t = bridgerecon_tree::MeshOptions::default().max_faces)]
    pub irregular_faces: usize,
    /// Decoded translation directions and reflection normals within this many
    /// radians of the box's axes (along, across, up) are turned onto them before the
    /// tree is clamped to the box; 0 keeps them as decoded.
    #[arg(long, default_value_t = ReconOptions::default().snap_angle)]
    pub snap_angle: f64,
    /// The same for reflection normals alone: a bridge's mirror planes are its box's
    /// mid-planes or planes across it, so a normal may be turned from further off
    /// (0.96 = acos(1/√3) or more: every normal onto its nearest axis); 0 keeps them.
    #[arg(long, default_value_t = ReconOptions::default().snap_reflect_angle)]
    pub snap_reflect_angle: f64,
    /// A decoded leaf repeated at least 4 times in its split group within this (local
    /// units, 1 = the box height: both endpoints, and the section within it or a
    /// quarter) keeps one copy before the fit (a decoder that does not close a chain
    /// repeats one member up to its depth limit); 0 keeps all.
    #[arg(long, default_value_t = ReconOptions::default().duplicate_tolerance)]
    pub duplicate_tolerance: f64,
    /// Print report.json to stdout.
    #[arg(long)]
    pub json: bool,
}

/// `models/default` of the project this binary was built in, when it exists.
fn default_model() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    exe.ancestors()
        .map(|a| a.join("models").join("default"))
        .find(|p| p.join("manifest.json").is_file())
}

pub fn run(a: ReconstructArgs) -> anyhow::Result<()> {
    let model = a.model.clone().or_else(default_model);
    let fit = (!a.no_fit).then(|| bridgerecon_tree::FitOptions {
        max_evaluations: a.fit_evaluations,
        component_cost: a.fit_component_cost,
        max_spacing: a.fit_max_spacing,
        area_weighted: a.fit_area_weighted,
        max_section_growth: a.fit_max_section_growth,
        model_truncate: a.fit_model_truncate,
        min_row_fill: a.fit_min_row_fill,
        ..bridgerecon_tree::FitOptions::default()
    });
    let opts = ReconOptions {
        model,
        views: a.views,
        points: a.points.clone(),
        obb: a
            .obb
            .parse::<ObbMode>()
            .map_err(|e| anyhow::anyhow!("--obb: {e}"))?,
        seed: a.seed,
        fit: fit.clone(),
        second_fit: fit
            .filter(|_| a.second_fit)
            .map(|f| bridgerecon_tree::FitOptions {
                max_section_growth: a.second_fit_max_section_growth,
                model_truncate: a.second_fit_model_truncate,
                ..f
            }),
        search: (!a.no_search).then_some(bridgerecon_tree::SearchOptions {
            min_prob: a.search_min_prob,
            max_tries: a.search_tries,
            evaluations: a.search_evaluations,
            prune: !a.no_prune,
            plain_truncate: a.search_truncate,
            prune_support: a.prune_support,
        }),
        fill: (!a.no_fill && a.fill_parts > 0).then_some(bridgerecon_tree::FillOptions {
            max_parts: a.fill_parts,
            min_fraction: a.fill_min_fraction,
            plain_truncate: a.search_truncate,
            ..bridgerecon_tree::FillOptions::default()
        }),
        ground: if a.keep_ground {
            None
        } else {
            ReconOptions::default().ground
        },
        tighten_box: if a.no_tighten {
            None
        } else {
            ReconOptions::default().tighten_box
        },
        mesh: (a.irregular_faces > 0).then_some(bridgerecon_tree::MeshOptions {
            max_faces: a.irregular_faces,
            ..bridgerecon_tree::MeshOptions::default()
        }),
        compare_boxes: !a.one_box,
        snap_angle: a.snap_angle,
        snap_reflect_angle: a.snap_reflect_angle,
        duplicate_tolerance: a.duplicate_tolerance,
        refine_box: if a.no_refine_box {
            None
        } else {
            ReconOptions::default().refine_box
        },
        refine_length: if a.no_refine_length {
            None
        } else {
            ReconOptions::default().refine_length
        },
        refine_axis: if a.no_refine_axis {
            None
        } else {
            ReconOptions::default().refine_axis
        },
        deck_panels: if a.no_deck_panels {
            None
        } else {
            ReconOptions::default().deck_panels
        },
        deck_panels_estimated: a.deck_panels_estimated,
        cable_fans: !a.no_cable_fans,
        cable_fans_estimated: a.cable_fans_estimated,
        box_girder: !a.no_box_girder,
        pier_rows: !a.no_pier_rows,
        mirror_planes: !a.no_mirror_planes,
        tower_heights: !a.no_tower_heights,
        visibility: if a.no_visibility {
            None
        } else {
            ReconOptions::default().visibility
        },
        pier_rows_estimated: a.pier_rows_estimated,
        refine_top: if a.no_refine_top {
            None
        } else {
            ReconOptions::default().refine_top
        },
        ..ReconOptions::default()
    };
    let mut bar = None;
    let quiet = a.json;
    let report = reconstruct_with_progress(&a.workspace, &a.out, &opts, &mut |p| match p {
        Progress::Start {
            stage,
            index,
            total,
        } => {
            bar = Some(spinner(format!("[{}/{total}] {stage}", index + 1), quiet));
        }
        Progress::Done { .. } => {
            if let Some(b) = bar.take() {
                b.finish_and_clear();
            }
        }
    })
    .with_context(|| format!("reconstructing {}", a.workspace.display()))?;
    if a.json {
        println!("{}", report.to_json_string());
        return Ok(());
    }
    println!(
        "reconstructed {} → {}",
        a.workspace.display(),
        a.out.display()
    );
    println!(
        "  points: {}   box: {} {:?}",
        report.point_source,
        report.obb_source,
        report.obb.map(|v| (v * 1000.0).round() / 1000.0)
    );
    if let Some(t) = &report.obb_axis {
        println!(
            "  box turned by {:.2} rad onto the long axis of the points above the ground",
            t.yaw_change
        );
    }
    if let Some(l) = &report.obb_length {
        println!(
            "  box grown along the bridge by {:.1} m and {:.1} m to the deck's ends",
            l.grown[0], l.grown[1]
        );
    }
    if let Some(t) = &report.obb_top {
        println!(
            "  box top set from {:.1} m to {:.1} m (the highest column of points)",
            t.top_before, t.top_after
        );
    }
    println!(
        "  model:  {} ({})",
        report.model_name,
        report.model.display()
    );
    for s in &report.stages {
        println!("  {:<10} {:>8.3} s", s.stage, s.seconds);
    }
    println!("  total      {:>8.3} s", report.total_seconds);
    if let Some(f) = &report.fit {
        println!(
            "  fit:    cost {:.4} → {:.4} ({} of {} moves kept), components {} → {}",
            f.cost_before,
            f.cost_after,
            f.accepted,
            f.evaluations,
            f.components_before,
            f.components_after
        );
    }
    if let Some(r) = &report.search {
        let kept: Vec<String> = r
            .tries
            .iter()
            .filter(|t| t.accepted)
            .map(|t| format!("{} {}→{}", t.path, t.from, t.to))
            .collect();
        println!(
            "  search: cost {:.4} → {:.4}, {} of {} alternatives kept{}, components {} → {}",
            r.cost_before,
            r.cost_after,
            kept.len(),
            r.tries.len(),
            if kept.is_empty() {
                String::new()
            } else {
                format!(" ({})", kept.join(", "))
            },
            r.components_before,
            r.components_after
        );
        if !r.pruned.is_empty() {
            println!(
                "  pruned: {} subtrees ({} components) that explain no points",
                r.pruned.len(),
                r.pruned_components
            );
        }
    }
    if report.truncated {
        println!("  warning: the decoded tree hit a decoder limit and was truncated");
    }
    for w in &report.warnings {
        println!("  warning: {w}");
    }
    for f in &report.files {
        println!("  wrote {}", a.out.join(f).display());
    }
    Ok(())
}
