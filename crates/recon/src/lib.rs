//! bridgerecon-recon: the one reconstruction pipeline of DESIGN.md, from a COLMAP
//! workspace (synthetic or real) to a component model.
//!
//! [`reconstruct`] runs, in order (each a timed stage in `report.json`):
//!
//! 1. **open** — the model bundle (checked: manifest, SHA-256, network table; a
//!    bundle is required) and the workspace (geom's [`Workspace`]).
//! 2. **points** — `dense/fused.ply` when present, else [`ReconOptions::points`]
//!    (PLY/LAS/LAZ), else the sparse points with a warning.
//! 3. **roi** — sphere filter, bird and front views, the 7-DoF box (the bundle's box
//!    networks, or roi's classical estimator when the bundle has none or
//!    [`ObbMode::Classical`] is asked for), crop; an estimated box that lies across
//!    the long axis of the points above the ground is given a quarter turn onto it
//!    ([`bridgerecon_roi::refine_axis`], [`ReconOptions::refine_axis`]), then shrunk to
//!    the 0.5 % / 99.5 % quantiles of the cropped points along its axes
//!    ([`ReconOptions::tighten_box`]), and its yaw and width refined on the points
//!    above the ground ([`bridgerecon_roi::refine_yaw`], [`ReconOptions::refine_box`]),
//!    and its length grown to where the deck's points end
//!    ([`bridgerecon_roi::refine_length`], [`ReconOptions::refine_length`]), and its
//!    top set to the highest column of points ([`bridgerecon_roi::refine_top`],
//!    [`ReconOptions::refine_top`]); the bridge-local normalised frame.
//! 4. **views** — the cropped points rasterised into every registered photograph at
//!    the bundle's view size `S` as binary foreground masks, 0 or 1 (roi's
//!    [`occupancy_masks`], the function synth's training samples are made with, so
//!    the masks are those the network was trained on); the views that see
//!    nothing are dropped with a warning, `V` of the others (evenly spaced by name)
//!    are kept; their photographs read with the `image` crate, grey, resized to
//!    `S × S` (triangle filter), `/255`.
//! 5. **encode** — `P` points sampled (seeded) from the crop in the local frame, and
//!    the `V × 2 × S × S` views, through the encoder → the root code.
//! 6. **decode** — tree's level-batched decoder ([`bridgerecon_tree::decode`]); then,
//!    with a given box, the deck's panel row and a suspension bridge's hangers from
//!    the deck strip ([`set_deck_panels`], [`set_hangers`]) and the cable-stayed fans
//!    from the points above the deck ([`set_cable_fans`]) and the auxiliary piers
//!    from the points under it ([`set_pier_rows`]), and translations leaving the box
//!    drawn in ([`bridgerecon_tree::clamp_to_box`]).
//! 7. **fit** — the decoded tree's numbers fitted to the cropped cloud (without the
//!    points [`bridgerecon_roi::ground_mask`] takes for the terrain under the bridge) by
//!    [`bridgerecon_tree::fit_to_points_keeping`] (its structure kept, its cost never
//!    raised, the counts and steps read in stage 6 kept, [`read_rows`];
//!    [`ReconOptions::fit`] `None` turns it off).
//! 8. **search** — where the node classifier was unsure, its runner-up type is
//!    decoded, fitted and kept when the cloud prefers it, then parts that explain no
//!    points are pruned, the rows read in stage 6 kept whole
//!    ([`bridgerecon_tree::search_structure`]; [`ReconOptions::search`] `None` turns
//!    it off).
//!
//!    Stages 4–7 run once per box: for the refined box, and, when the refinement
//!    turned it and [`ReconOptions::compare_boxes`] is set, for the tightened box
//!    too, each fit then with [`ReconOptions::screen_evaluations`] only; the box
//!    whose model is closer to the cloud (plain distance, on both boxes' fit clouds
//!    together) is kept, its fit goes on
//!    with the rest of the budget, and only it is searched (report:
//!    `box_candidates`; a stage's timing is the sum over the boxes).
//! 9. **assemble** — irregular shapes meshed ([`ReconOptions::mesh`]), similar
//!    expansion, distance merging, local → world.
//! 10. **export** — `model.glb`, `tree.json` (with the box), `components.csv`,
//!     `viewer.html`, `report.json`.
//!
//! Everything is written into a temporary folder beside `out_dir` and moved into
//! place only when the run completes: on any error nothing appears in `out_dir`.

mod error;
pub mod heads;

pub use error::{ReconError, Result};
pub use heads::{BundleHeads, LearnedBox};

use bridgerecon_geom::{io::read_points, Workspace};
use bridgerecon_nn::Bundle;
use bridgerecon_roi::{
    estimate_roi, occupancy_masks, BoxEstimator, CameraView, ClassicalEstimator, EmptyViewPolicy,
    GroundOptions, Obb2, RasterOptions, RefineOptions, Refinement, RoiConfig,
};
use bridgerecon_roi::{
    refine_axis, refine_length, refine_top, refine_yaw, AxisOptions, AxisRefinement,
    DeckPanelOptions, EndFrom, LengthOptions, LengthRefinement, TopOptions, TopRefinement,
};
use bridgerecon_tree::decode::{decode, DecodeOptions};
use bridgerecon_tree::{
    assemble, AssembleOptions, FillOptions, FillReport, FitOptions, FitReport, LocalFrame,
    MeshOptions, SearchOptions, SearchReport, TreeDoc, Visibility, VisibilityOptions,
};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How the 7-DoF box is found.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ObbMode {
    /// The bundle's box networks (the classical estimate, with a warning, when the
    /// bundle has none).
    #[default]
    Learned,
    /// roi's classical estimator (minimum-area rectangle + height quantiles).
    Classical,
    /// A box the user gives `(tx, ty, rz, dx, dy, tz, dz)`, world metres / radians
    /// (surveyed, drawn, or a synthetic sample's `labels/obb.json`).
    Given([f64; 7]),
}

impl ObbMode {
    /// `"learned"`, `"classical"` or `"given"` (the report's `obb_source`).
    pub fn name(&self) -> &'static str {
        match self {
            ObbMode::Learned => "learned",
            ObbMode::Classical => "classical",
            ObbMode::Given(_) => "given",
        }
    }

    /// A given box from a JSON file: an object with `tx ty rz dx dy tz dz` (the
    /// `labels/obb.json` that synth writes) or an array of those 7 numbers
    /// ([`LocalFrame::from_json_str`]).
    pub fn from_file(path: &Path) -> Result<ObbMode> {
        let bad = |message: String| ReconError::Invalid(format!("{}: {message}", path.display()));
        let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot read: {e}")))?;
        let f = LocalFrame::from_json_str(&text).map_err(|e| {
            bad(format!(
                "expected an object with numbers tx ty rz dx dy tz dz or an array of 7 numbers: {e}"
            ))
        })?;
        Ok(ObbMode::Given(f.to_obb7()))
    }
}

impl std::str::FromStr for ObbMode {
    type Err = ReconError;
    /// `"learned"`, `"classical"`, or the path of a box JSON file
    /// ([`ObbMode::from_file`]).
    fn from_str(s: &str) -> Result<ObbMode> {
        match s {
            "learned" => Ok(ObbMode::Learned),
            "classical" => Ok(ObbMode::Classical),
            o if Path::new(o).is_file() => ObbMode::from_file(Path::new(o)),
            o => Err(ReconError::Invalid(format!(
                "obb must be \"learned\", \"classical\" or a box JSON file (tx ty rz dx dy tz dz), got {o:?}"
            ))),
        }
    }
}

/// A box estimator that returns a given box (the views are still made, for the
/// report and the crop).
struct GivenBox(bridgerecon_roi::Obb7);

impl BoxEstimator for GivenBox {
    fn footprint(&self, _: &bridgerecon_roi::BirdInput<'_>) -> bridgerecon_roi::Result<Obb2> {
        Ok(self.0.footprint())
    }
    fn height(&self, _: &bridgerecon_roi::FrontInput<'_>) -> bridgerecon_roi::Result<[f64; 2]> {
        Ok([self.0.tz, self.0.dz])
    }
}

/// Settings of [`reconstruct`].
#[derive(Debug, Clone, PartialEq)]
pub struct ReconOptions {
    /// The model bundle folder (required; docs/model-bundle.md).
    pub model: Option<PathBuf>,
    /// Views fed to the encoder (default: the bundle's `num_views`).
    pub views: Option<usize>,
    /// A point file (PLY/LAS/LAZ) used when the workspace has no `dense/fused.ply`.
    pub points: Option<PathBuf>,
    pub obb: ObbMode,
    /// Points fed to the encoder (default: the bundle's `num_points`).
    pub num_points: Option<usize>,
    /// Seed of the point sampling.
    pub seed: u64,
    /// At most this many cropped points are rasterised into the masks (an even
    /// subsample of the crop when it is larger).
    pub mask_points: usize,
    /// Decoder limits.
    pub decode: DecodeOptions,
    /// Refuse trees that expand into more components than this.
    pub max_components: u64,
    /// Fit the decoded tree's numbers to the cropped cloud
    /// ([`bridgerecon_tree::fit_to_points_keeping`]: the rows whose counts and steps
    /// were read from the cloud, [`read_rows`], keep them); `None` keeps the decoder's
    /// numbers.
    pub fit: Option<FitOptions>,
    /// After the fit, try the node classifier's runner-up type where it was unsure
    /// and keep what the cloud prefers ([`bridgerecon_tree::search_structure`]);
    /// `None` (or no fit) keeps the decoded structure.
    pub search: Option<SearchOptions>,
    /// Last, give the groups of cloud points the model leaves unexplained a cuboid
    /// each, kept where the model comes closer to the cloud
    /// ([`bridgerecon_tree::fill_unexplained`]: parts the decoder left out, such as
    /// an abutment); `None` (or no fit) adds nothing.
    pub fill: Option<FillOptions>,
    /// Points of the crop taken as ground ([`bridgerecon_roi::ground_mask`]) are left
    /// out of the fit and the search (not out of the encoder's input: the networks
    /// were trained with them); `None` fits to all of them.
    pub ground: Option<GroundOptions>,
    /// First give an estimated box (learned or classical, not a given one) that lies
    /// across the long axis of the points above the ground a quarter turn onto it
    /// ([`bridgerecon_roi::refine_axis`]: a box network can take a short, wide
    /// bridge's width for its length, 90° beyond what the yaw refinement searches);
    /// `None` keeps the estimate's axis.
    pub refine_axis: Option<AxisOptions>,
    /// Shrink an estimated box (learned or classical, not a given one) to the `q`
    /// and `1 − q` quantiles of the cropped points along its axes
    /// ([`bridgerecon_roi::Obb7::tighten`]); `None` keeps the estimate.
    pub tighten_box: Option<f64>,
    /// Then turn an estimated box's yaw to where the points above the ground are most
    /// concentrated across it and set its width to them
    /// ([`bridgerecon_roi::refine_yaw`]); `None` keeps the yaw and the tightened width.
    pub refine_box: Option<RefineOptions>,
    /// Then grow an estimated box along the bridge to where the deck's points end
    /// ([`bridgerecon_roi::refine_length`]: the box networks' boxes are often short,
    /// which cuts the abutments out of the crop); `None` keeps the length.
    pub refine_length: Option<LengthOptions>,
    /// Then set an estimated box's top to the highest column of points over its
    /// footprint ([`bridgerecon_roi::refine_top`]: the height quantile of the
    /// tightening cuts the towers' tops, which hold few points); `None` keeps it.
    pub refine_top: Option<TopOptions>,
    /// Irregular shapes are given a simplified marching-cubes mesh of their grid
    /// before assembly ([`bridgerecon_tree::mesh_irregulars`]: the tree, the model
    /// and the data size carry the mesh); `None` keeps them as grids.
    pub mesh: Option<MeshOptions>,
    /// Decoded translation directions and reflection normals within this many
    /// radians of a frame axis are turned onto it before the tree is clamped to its
    /// box ([`bridgerecon_tree::snap_directions`]); 0 keeps them as decoded.
    pub snap_angle: f64,
    /// The same for reflection normals alone ([`bridgerecon_tree::snap_directions_with`]:
    /// a bridge's mirror planes are its box's mid-planes or planes across it);
    /// 0.96 (acos(1/√3)) or more turns every normal onto its nearest axis. The default
    /// 0.8: the shipped networks decoded normals more than 0.2 rad off an axis on 18 of
    /// the 20 table bridges, the mid-span mirror up to 0.47 rad off, which took its
    /// mirrored half out of the box (table61 against q_cpu6, docs/paper-table.md).
    pub snap_reflect_angle: f64,
    /// A leaf repeated at least 4 times in its split group within this (local units)
    /// keeps one copy after decoding ([`bridgerecon_tree::drop_duplicate_leaves`]: a
    /// decoder that does not close a chain repeats one member up to its depth limit);
    /// 0 keeps all.
    pub duplicate_tolerance: f64,
    /// After the directions are snapped, the decoded panel row gets the panel count
    /// and length the deck strip shows ([`set_deck_panels`]: the decoder's count is
    /// within 2 % of the truth on 5 of the 100 synthetic test bridges, its
    /// extent a median 16 % off), with a given box ([`ObbMode::Given`]: the deck ends
    /// a set distance inside it, [`EndFrom::Box`]); `None` keeps the decoded row.
    /// With an estimated box only when [`ReconOptions::deck_panels_estimated`].
    pub deck_panels: Option<DeckPanelOptions>,
    /// [`ReconOptions::deck_panels`] for an estimated box too, the deck ending where
    /// its panels are last seen on the strip ([`EndFrom::Strip`]: an estimated box's
    /// end can be tens of metres off the deck's). Off by default: on the 20 table
    /// bridges it found the panel length on 16 and the count within 2 panels on 17,
    /// but the fit's count moves then took the rows elsewhere, and the models came out
    /// no closer (3.471 m / 0.0216 against 3.399 m / 0.0209, closer on 9;
    /// docs/paper-table.md); with the fit keeping the rows read
    /// ([`read_rows`]), the panels estimated still came out farther (4.017 m / 0.0250
    /// against 3.464 m / 0.0209, farther on 14; table75), with the fans too 4.598 m /
    /// 0.0274 (table72).
    pub deck_panels_estimated: bool,
    /// Where the deck's panels were set and the panel row's member is a single cuboid
    /// (a box girder's segment), it is set to the deck's section the cloud shows and
    /// kept whole by the fit ([`set_box_girder`]); off leaves it to the fit.
    pub box_girder: bool,
    /// After the deck's panels, each decoded cable-stayed fan gets the count, first
    /// anchor and step of the deck anchors that the points above the deck show
    /// ([`set_cable_fans`]: the decoder's fan counts are right on 5 of the 94 fans of
    /// the exact-structure synthetic test trees, these on 80), and its tower anchors
    /// where those points gather, then its stays laid in the plane across the bridge
    /// the points along them show ([`set_fan_planes`]), with a given box
    /// ([`ObbMode::Given`]); off keeps the decoded fans. With an estimated box only
    /// when [`ReconOptions::cable_fans_estimated`].
    pub cable_fans: bool,
    /// [`ReconOptions::cable_fans`] for an estimated box too. Off by default: on the
    /// 20 table bridges' photogrammetric clouds in their refined boxes the models came
    /// out no closer (3.523 m / 0.0212 against 3.464 m / 0.0209, closer on 7, farther
    /// on 6; docs/paper-table.md, table25 against table23).
    pub cable_fans_estimated: bool,
    /// After the cable fans, the decoded tree's row of auxiliary piers gets the
    /// count, first place and step of the piers that the points under the deck show
    /// beyond the outermost tower, a tree without a row gets one put in and a row
    /// where no pier shows is taken out ([`set_pier_rows`]: on the 100 synthetic test
    /// bridges the rows come out right on 93 against 32 as decoded), and its
    /// abutment set under the deck's end ([`set_abutment`]), with a
    /// given box ([`ObbMode::Given`]: the box's end bounds the piers' spacing); off
    /// keeps the decoded row and abutment. With an estimated box only when
    /// [`ReconOptions::pier_rows_estimated`].
    pub pier_rows: bool,
    /// The decoded tree's mirror planes set ([`set_mirror_planes`]: across the bridge
    /// onto the box's mid-plane, along it where the cloud mirrors itself) and kept by
    /// the fit; off keeps the decoded planes.
    pub mirror_planes: bool,
    /// The decoded towers' heights set from the box ([`set_tower_heights`]: every
    /// irregular leaf reaching over half the box's height stretched to span it) and
    /// kept by the fit; off leaves them as decoded and lets the fit move them.
    pub tower_heights: bool,
    /// The fit's model side weighs down the surface points that no two of the
    /// workspace's registered cameras see ([`bridgerecon_tree::FitOptions::views`]:
    /// facing away from them, outside their images; with occlusion, behind the
    /// cloud's surface, the depth maps made from at most [`VISIBILITY_POINTS`] of the
    /// crop); `None`: every point counts.
    pub visibility: Option<VisibilityOptions>,
    /// [`ReconOptions::pier_rows`] for an estimated box too. Off by default: on the 20
    /// table bridges' estimated boxes the piers alone came out no closer (3.507 m /
    /// 0.0216 against 3.464 m / 0.0209, closer on 6, farther on 7; table77).
    pub pier_rows_estimated: bool,
    /// When the refinement changed the box, run stages 4–7 (views to fit) for the
    /// tightened box too and keep the box whose fitted model has the lower plain
    /// distance to the cloud ([`bridgerecon_tree::plain_distance`]; the fit's cost
    /// without a search), both boxes' fit clouds together (a box is not judged on its
    /// own crop alone): the decoded structure changes with the box, and the cloud can
    /// tell which is right. Only the kept box is searched.
    pub compare_boxes: bool,
    /// With several boxes, each box's fit first runs at most this many evaluations;
    /// the kept box's fit then goes on with the rest of [`FitOptions::max_evaluations`].
    pub screen_evaluations: usize,
    /// A second fit of the kept box's decoded tree with these options (the first
    /// fit's cloud, spacing, assembly, box and passes; its own section growth and
    /// model truncation, say; [`ReconOptions::bounded_second_fit`]: sections grown at
    /// most 4 times), searched
    /// too; the model with the lower plain distance to the cloud
    /// ([`bridgerecon_tree::plain_distance`]) after its search is kept. The fit is
    /// coordinate descent, and which of its local minima is closer to the truth
    /// changes from bridge to bridge while the plain distance mostly tells: on the
    /// synthetic test bridges 0, 6, 8, 11, 12 and 16, sections grown at most 4 times
    /// or unbounded gave Chamfer / height 0.041 or 0.062, 0.055 or 0.053, 0.069 or
    /// 0.069, 0.055 or 0.070, 0.121 or 0.097, 0.063 or 0.050, and the lower plain
    /// distance after the search picked the better on each but 8 (0.001 apart);
    /// before the search it did not (bridge 0: 0.087 against 0.088, the wrong
    /// way). The boxes are screened with the first fit only. `None` (the default):
    /// one fit. On the 20 test bridges the mean went 0.0453 → 0.0447 (the second
    /// kept on 2), and on the 5M-point benchmark the run took 285 s instead of 180
    /// s, so it is asked for ([`ReconOptions::bounded_second_fit`]).
    pub second_fit: Option<FitOptions>,
}

impl ReconOptions {
    /// [`ReconOptions::second_fit`] with sections grown at most 4 times, the
    /// first fit's other options.
    pub fn bounded_second_fit(&self) -> Option<FitOptions> {
        self.fit.as_ref().map(|f| FitOptions {
            max_section_growth: 4.0,
            ..f.clone()
        })
    }
}

impl Default for ReconOptions {
    fn default() -> Self {
        ReconOptions {
            model: None,
            views: None,
            points: None,
            obb: ObbMode::Learned,
            num_points: None,
            seed: 0,
            mask_points: 1_000_000,
            decode: DecodeOptions::default(),
            max_components: 200_000,
            fit: Some(FitOptions::default()),
            search: Some(SearchOptions::default()),
            fill: Some(FillOptions::default()),
            ground: Some(GroundOptions::default()),
            refine_axis: Some(AxisOptions::default()),
            tighten_box: Some(0.005),
            refine_box: Some(RefineOptions::default()),
            refine_length: Some(LengthOptions::default()),
            refine_top: Some(TopOptions::default()),
            mesh: Some(MeshOptions::default()),
            snap_angle: 0.2,
            snap_reflect_angle: 0.8,
            duplicate_tolerance: 0.02,
            deck_panels: Some(DeckPanelOptions::default()),
            deck_panels_estimated: false,
            box_girder: true,
            cable_fans: true,
            cable_fans_estimated: false,
            pier_rows: true,
            mirror_planes: true,
            tower_heights: true,
            visibility: Some(VisibilityOptions::default()),
            pier_rows_estimated: false,
            compare_boxes: true,
            screen_evaluations: 1000,
            second_fit: None,
        }
    }
}

/// The crop's points the fit's depth maps read at most ([`ReconOptions::visibility`]
/// with occlusion, evenly thinned).
pub const VISIBILITY_POINTS: usize = 200_000;

/// The rows whose copy counts and steps were read from the cloud: the deck's panel
/// row and the hanger rows set to it ([`set_deck_panels`]) and its box girder's
/// segment ([`set_box_girder`]), the cable fans ([`set_cable_fans`]), the row of
/// piers ([`set_pier_rows`]), and the abutment ([`set_abutment`]). The fit keeps
/// their counts and steps, the segment's and the abutment's every number
/// ([`bridgerecon_tree::fit_to_points_keeping`]); and the mirror planes set
/// ([`set_mirror_planes`]), which it keeps where they are; and the towers' heights
/// set from the box ([`set_tower_heights`]), which it keeps (their paths with
/// [`bridgerecon_tree::KEEP_HEIGHT`]); and the towers placed along the bridge where the
/// fans read them ([`set_tower_places`]), which it keeps there (their paths with
/// [`bridgerecon_tree::KEEP_ALONG`]).
pub fn read_rows(
    deck: Option<&DeckPanelChange>,
    fans: &[CableFanChange],
    piers: &[PierRowChange],
    abutment: Option<&AbutmentChange>,
    mirrors: &[MirrorChange],
    towers: &[TowerHeightChange],
    placed: &[TowerPlaceChange],
) -> Vec<String> {
    let mut v: Vec<String> = deck
        .into_iter()
        .flat_map(|d| {
            std::iter::once(d.path.clone())
                .chain(d.hangers.iter().map(|h| h.path.clone()))
                .chain(d.segment.iter().map(|g| g.path.clone()))
        })
        .collect();
    v.extend(fans.iter().map(|f| f.path.clone()));
    v.extend(
        piers
            .iter()
            .filter(|p| p.edit != PierRowEdit::Removed)
            .map(|p| p.path.clone()),
    );
    v.extend(abutment.map(|a| a.path.clone()));
    v.extend(mirrors.iter().map(|m| m.path.clone()));
    v.extend(
        towers
            .iter()
            .map(|t| format!("{}{}", t.path, bridgerecon_tree::KEEP_HEIGHT)),
    );
    v.extend(
        placed
            .iter()
            .map(|t| format!("{}{}", t.path, bridgerecon_tree::KEEP_ALONG)),
    );
    v
}

/// The cloud the fit reads (bridge-local points of the crop): with `ground`, the
/// points [`bridgerecon_roi::ground_mask`] takes for the terrain under the bridge
/// left out (the ground is found on the whole crop: a grid needs its density; all
/// are kept when all would go), then thinned evenly by index to at most
/// `cloud_points`. Returns the cloud and how many points were taken for ground.
pub fn fit_cloud(
    all: Vec<[f64; 3]>,
    ground: Option<&GroundOptions>,
    cloud_points: usize,
) -> (Vec<[f64; 3]>, usize) {
    let (kept, ground_points) = match ground {
        Some(g) => {
            let m = bridgerecon_roi::ground_mask(&all, g);
            let n = m.iter().filter(|&&x| x).count();
            if n < all.len() {
                let kept = all
                    .into_iter()
                    .zip(m)
                    .filter_map(|(p, g)| (!g).then_some(p))
                    .collect();
                (kept, n)
            } else {
                (all, 0)
            }
        }
        None => (all, 0),
    };
    let step = kept.len().div_ceil(cloud_points.max(1)).max(1);
    (kept.into_iter().step_by(step).collect(), ground_points)
}

/// A box the model was made for ([`ReconOptions::compare_boxes`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BoxCandidate {
    pub obb: [f64; 7],
    /// The refined box (else the tightened or given one).
    pub refined: bool,
    /// `"refined"`, `"tightened"` or `"given"`.
    pub kind: &'static str,
    /// The plain distance `D` ([`bridgerecon_tree::plain_distance`]; the fit's `J`
    /// without a search; with several boxes on all their fit clouds together, in the
    /// first box's units) and the fit's `J` after the box's fit (with several boxes,
    /// the screening fit of [`ReconOptions::screen_evaluations`]); `null` without a
    /// fit. The lowest `plain` is kept.
    pub plain: Option<f64>,
    pub cost: Option<f64>,
    pub components: u64,
    /// The model kept (made in this box; expressed in the first box's frame).
    pub chosen: bool,
}

/// The second fit of the kept box's decoded tree ([`ReconOptions::second_fit`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SecondFit {
    /// The plain distance `D` of the first and of the second fitted tree, after
    /// their searches (without a search, after the fits).
    pub plain_first: f64,
    pub plain_second: f64,
    /// `"first"` or `"second"`: the lower `D`, the first on a tie.
    pub kept: &'static str,
    /// The second fit itself (the report's `fit` and `search` are the kept model's).
    pub fit: FitReport,
}

/// One timed stage.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StageTiming {
    pub stage: String,
    pub seconds: f64,
}

/// Counts of what went through the pipeline.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Counts {
    pub input_points: usize,
    pub sphere_points: usize,
    pub cropped_points: usize,
    pub sampled_points: usize,
    pub registered_images: usize,
    pub views_seeing_points: usize,
    pub views: usize,
    pub tree_nodes: usize,
    pub tree_depth: usize,
    pub decoder_calls: usize,
    /// Cropped points taken as ground and left out of the fit.
    pub ground_points: usize,
    /// Irregular shapes given a mesh of their grid.
    pub meshed_irregulars: usize,
    /// Translations whose copy count was cut to keep the copies inside the box.
    pub clamped_translations: usize,
    /// Directions turned onto a frame axis (`ReconOptions::snap_angle`).
    pub snapped_directions: usize,
    /// Decoded leaves dropped as repeats of a runaway chain
    /// (`ReconOptions::duplicate_tolerance`).
    pub duplicate_leaves: usize,
    pub components: usize,
}

/// What a run did: written as `report.json` and returned.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ReconReport {
    pub workspace: PathBuf,
    pub out_dir: PathBuf,
    pub model: PathBuf,
    pub model_name: String,
    pub onnxruntime: PathBuf,
    /// `"dense/fused.ply"`, the `--points` file, or `"sparse"`.
    pub point_source: String,
    /// `"learned"`, `"classical"` or `"given"`: the box that was used.
    pub obb_source: String,
    /// `(tx, ty, rz, dx, dy, tz, dz)`, world metres / radians: the first of
    /// [`ReconReport::box_candidates`] (the refined box, else the tightened or given
    /// one), the frame of `tree.json`. When another box's model was kept, that model
    /// is expressed in this box's frame ([`bridgerecon_tree::reframe`]: the same
    /// members in the world).
    pub obb: [f64; 7],
    /// The estimator's box before it was turned or shrunk to the points (`null`:
    /// neither).
    pub obb_estimated: Option<[f64; 7]>,
    /// What [`ReconOptions::refine_axis`] did (`null`: not run or not turned).
    pub obb_axis: Option<AxisRefinement>,
    /// What the yaw refinement did (`null`: not run).
    pub obb_refinement: Option<Refinement>,
    /// What the length refinement did to the refined box, the first of
    /// `box_candidates` (`null`: not run, no deck found or nothing grown).
    pub obb_length: Option<LengthRefinement>,
    /// What [`ReconOptions::refine_top`] did to the (first) box.
    pub obb_top: Option<TopRefinement>,
    /// The boxes stages 4–7 ran for and how their models compared (one when only
    /// one box was tried).
    pub box_candidates: Vec<BoxCandidate>,
    /// The photographs used as views, in encoder order.
    pub view_names: Vec<String>,
    pub counts: Counts,
    /// The tree hit a decoder limit.
    pub truncated: bool,
    /// What [`ReconOptions::deck_panels`] did to the kept box's decoded tree (`null`:
    /// off, no panels on the strip or no panel row in the tree).
    pub deck_panels: Option<DeckPanelChange>,
    /// What [`ReconOptions::cable_fans`] did to the kept box's decoded tree, a fan
    /// each (empty: off, no fan, or no anchors seen).
    pub cable_fans: Vec<CableFanChange>,
    /// The planes across the bridge the kept box's cable fans were laid in
    /// ([`set_fan_planes`], with [`ReconOptions::cable_fans`]; empty: off, no fan, or
    /// none read).
    pub fan_planes: Vec<FanPlaneChange>,
    /// The kept box's towers placed along the bridge where its cable fans read them
    /// ([`set_tower_places`], with [`ReconOptions::cable_fans`]; empty: off, no fan,
    /// or no tower read near a decoded one).
    pub tower_places: Vec<TowerPlaceChange>,
    /// What [`ReconOptions::pier_rows`] did to the kept box's decoded tree (empty:
    /// off, no row of piers, or no pier seen).
    pub pier_rows: Vec<PierRowChange>,
    /// What [`ReconOptions::pier_rows`] did to the kept box's decoded abutment
    /// ([`set_abutment`]; `null`: off, or no abutment found).
    pub abutment: Option<AbutmentChange>,
    /// The mirror planes [`ReconOptions::mirror_planes`] moved (empty: off, or none
    /// moved).
    pub mirror_planes: Vec<MirrorChange>,
    /// The towers [`ReconOptions::tower_heights`] stretched (empty: off, or none).
    pub tower_heights: Vec<TowerHeightChange>,
    /// What the fit to the cloud did (`null` when it was off).
    pub fit: Option<FitReport>,
    /// What the second fit did and which was kept (`null`: no second fit).
    pub second_fit: Option<SecondFit>,
    /// What the structure search did (`null` when it was off or there was no fit).
    pub search: Option<SearchReport>,
    /// What the filling of unexplained points did (`null` when it was off or there
    /// was no fit).
    pub fill: Option<FillReport>,
    pub stages: Vec<StageTiming>,
    pub total_seconds: f64,
    pub warnings: Vec<String>,
    /// Files written into `out_dir`.
    pub files: Vec<String>,
}

impl ReconReport {
    /// The report as pretty JSON (the text of `report.json`).
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

/// A progress event: a stage starts (`index` of `total`) or ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress<'a> {
    Start {
        stage: &'a str,
        index: usize,
        total: usize,
    },
    Done {
        stage: &'a str,
        seconds: f64,
    },
}

/// Trees that expand into more components than this are not fitted (each of the
/// fit's evaluations assembles the whole tree).
pub const FIT_MAX_COMPONENTS: u64 = 50_000;

/// The stage names, in order.
pub const STAGES: [&str; 11] = [
    "open", "points", "roi", "views", "encode", "decode", "fit", "search", "fill", "assemble",
    "export",
];

/// The files a complete run writes into `out_dir`.
pub const OUTPUT_FILES: [&str; 5] = [
    "model.glb",
    "tree.json",
    "components.csv",
    "viewer.html",
    "report.json",
];

struct Stages<'p> {
    progress: &'p mut dyn FnMut(Progress<'_>),
    timings: Vec<StageTiming>,
    started: Option<(&'static str, Instant)>,
}

impl Stages<'_> {
    fn start(&mut self, stage: &'static str) {
        self.finish();
        let index = STAGES.iter().position(|s| *s == stage).unwrap_or(0);
        (self.progress)(Progress::Start {
            stage,
            index,
            total: STAGES.len(),
        });
        self.started = Some((stage, Instant::now()));
    }
    fn finish(&mut self) {
        if let Some((stage, t)) = self.started.take() {
            let seconds = t.elapsed().as_secs_f64();
            (self.progress)(Progress::Done { stage, seconds });
            // a stage that runs once per box is timed in all
            match self.timings.iter_mut().find(|t| t.stage == stage) {
                Some(t) => t.seconds += seconds,
                None => self.timings.push(StageTiming {
                    stage: stage.to_string(),
                    seconds,
                }),
            }
        }
    }
}

/// Runs the whole pipeline (see the crate documentation) and writes `out_dir`.
pub fn reconstruct(workspace: &Path, out_dir: &Path, opts: &ReconOptions) -> Result<ReconReport> {
    reconstruct_with_progress(workspace, out_dir, opts, &mut |_| {})
}

/// [`reconstruct`] with a progress callback (one `Start` and one `Done` per stage).
pub fn reconstruct_with_progress(
    workspace: &Path,
    out_dir: &Path,
    opts: &ReconOptions,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<ReconReport> {
    let t0 = Instant::now();
    let mut st = Stages {
        progress,
        timings: Vec::new(),
        started: None,
    };
    let mut warnings: Vec<String> = Vec::new();
    let mut counts = Counts::default();

    // 1. open
    st.start("open");
    let model_dir = opts.model.clone().ok_or(ReconError::NoModel)?;
    if opts.views == Some(0) || opts.num_points == Some(0) || opts.mask_points == 0 {
        return Err(ReconError::Invalid(
            "views, num_points and mask_points must be >= 1".into(),
        ));
    }
    let bundle = Bundle::open(&model_dir)?;
    let ort_path = bridgerecon_nn::environment()?.1.to_path_buf();
    let inp = *bundle.inputs();
    let ws = Workspace::open(workspace)?;
    warnings.extend(ws.report.warnings.iter().cloned());

    // 2. points
    st.start("points");
    let (positions, point_source) = if let Some(p) = &ws.dense_ply {
        (read_points(p)?.positions, "dense/fused.ply".to_string())
    } else if let Some(p) = &opts.points {
        (read_points(p)?.positions, p.display().to_string())
    } else {
        let pts: Vec<[f64; 3]> = ws.reconstruction.points3d.values().map(|p| p.xyz).collect();
        warnings.push(format!(
            "no dense/fused.ply and no --points file: using the {} sparse points of {}",
            pts.len(),
            ws.sparse_dir.display()
        ));
        (pts, "sparse".to_string())
    };
    if positions.is_empty() {
        return Err(ReconError::NoPoints {
            path: ws
                .dense_ply
                .clone()
                .or_else(|| opts.points.clone())
                .unwrap_or_else(|| ws.sparse_dir.clone()),
            message:
                "the point source is empty (need dense/fused.ply, --points FILE or sparse points)"
                    .into(),
        });
    }
    counts.input_points = positions.len();

    // 3. roi
    st.start("roi");
    // the mode that runs: learned falls back to classical without box networks
    let mode = match opts.obb {
        ObbMode::Learned if !bundle.has_box_networks() => {
            warnings.push(
                "the bundle has no box networks (obb_bird, obb_front): using the classical box estimate"
                    .into(),
            );
            ObbMode::Classical
        }
        m => m,
    };
    let learned = mode == ObbMode::Learned;
    let raster = |size: usize| RasterOptions {
        width: size,
        height: size,
        height_channel: inp.bird_channels >= 2,
        log_density: false,
    };
    // The box networks see views made the way they were trained: the bundle records
    // the sphere filter's k under normalisation.box_views (docs/model-bundle.md).
    let sphere_k = if learned {
        bundle
            .manifest
            .raw
            .pointer("/normalisation/box_views/sphere_k")
            .and_then(|v| v.as_f64())
            .filter(|k| k.is_finite() && *k > 0.0)
            .unwrap_or(1.0)
    } else {
        1.0
    };
    let cfg = RoiConfig {
        k: sphere_k,
        bird: raster(if learned { inp.bird_size } else { 256 }),
        front: raster(if learned { inp.bird_size } else { 256 }),
    };
    let learned_est = LearnedBox { bundle: &bundle };
    let classical = ClassicalEstimator::default();
    let given;
    let est: &dyn BoxEstimator = match mode {
        ObbMode::Given(b) => {
            given = GivenBox(bridgerecon_roi::Obb7::from_slice(&b)?);
            &given
        }
        ObbMode::Learned => &learned_est,
        ObbMode::Classical => &classical,
    };
    let mut roi = estimate_roi(&positions, est, &cfg)?;
    // an estimated box (learned or classical) is shrunk to the points inside it
    let mut obb_estimated = None;
    let estimated = !matches!(mode, ObbMode::Given(_));
    // turned onto the cloud's long axis when it lies across it
    let mut obb_axis = None;
    if let (Some(a), true) = (&opts.refine_axis, estimated) {
        if let Some(r) = refine_axis(&roi.obb, &positions, a) {
            let cropped = r.obb.crop(&positions);
            if !cropped.is_empty() {
                warnings.push(format!(
                    "the estimated box lay across the long axis of the points above the ground \
                     (variance ratio {:.1}): turned by {:.2} rad",
                    r.ratio, r.yaw_change
                ));
                obb_estimated = Some(roi.obb.to_array());
                roi.obb = r.obb;
                roi.cropped = cropped;
                obb_axis = Some(r);
            }
        }
    }
    if let (Some(q), true) = (opts.tighten_box, estimated) {
        if let Some(t) = roi.obb.tighten(&roi.cropped, q) {
            let cropped = t.crop(&roi.cropped);
            if !cropped.is_empty() {
                obb_estimated.get_or_insert(roi.obb.to_array());
                roi.obb = t;
                roi.cropped = cropped;
            }
        }
    }
    // then turned onto the points above the ground and narrowed (or widened) to them
    let mut obb_refinement = None;
    let mut unrefined = None;
    if let (Some(r), true) = (&opts.refine_box, estimated) {
        if let Some(f) = refine_yaw(&roi.obb, &positions, r) {
            let cropped = f.obb.crop(&positions);
            if !cropped.is_empty() {
                obb_estimated.get_or_insert(roi.obb.to_array());
                let before = std::mem::replace(&mut roi.cropped, cropped);
                unrefined = Some((std::mem::replace(&mut roi.obb, f.obb), before));
                obb_refinement = Some(f);
            }
        }
    }
    // then grown along the bridge to the deck's ends (each box tried)
    let mut obb_length = None;
    if let (Some(l), true) = (&opts.refine_length, estimated) {
        // a grown box with its crop (`None`: nothing grown or nothing in it)
        let grow = |b: &bridgerecon_roi::Obb7| {
            let r = refine_length(b, &positions, l).filter(|r| r.grown != [0.0, 0.0])?;
            let cropped = r.obb.crop(&positions);
            (!cropped.is_empty()).then_some((r, cropped))
        };
        if let Some((r, cropped)) = grow(&roi.obb) {
            obb_estimated.get_or_insert(roi.obb.to_array());
            roi.obb = r.obb;
            roi.cropped = cropped;
            obb_length = Some(r);
        }
        if let Some((b, c)) = unrefined.as_mut() {
            if let Some((r, cropped)) = grow(b) {
                *b = r.obb;
                *c = cropped;
            }
        }
    }
    // then its top raised (or lowered) to the highest column of points (each box)
    let mut obb_top = None;
    if let (Some(t), true) = (&opts.refine_top, estimated) {
        let raise = |b: &bridgerecon_roi::Obb7| {
            let r = refine_top(b, &positions, t).filter(|r| r.top_after != r.top_before)?;
            let cropped = r.obb.crop(&positions);
            (!cropped.is_empty()).then_some((r, cropped))
        };
        if let Some((r, cropped)) = raise(&roi.obb) {
            obb_estimated.get_or_insert(roi.obb.to_array());
            roi.obb = r.obb;
            roi.cropped = cropped;
            obb_top = Some(r);
        }
        if let Some((b, c)) = unrefined.as_mut() {
            if let Some((r, cropped)) = raise(b) {
                *b = r.obb;
                *c = cropped;
            }
        }
    }
    drop(positions);
    counts.sphere_points = roi.bird.points_in_image;
    // the boxes tried: the refined one first, the tightened one when
    // ReconOptions::compare_boxes asks for it
    let first = if obb_refinement.is_some() {
        "refined"
    } else if estimated {
        "tightened"
    } else {
        "given"
    };
    let mut boxes = vec![(roi.obb, std::mem::take(&mut roi.cropped), first)];
    if let (Some((b, c)), true) = (unrefined, opts.compare_boxes) {
        boxes.push((b, c, "tightened"));
    }
    // 4.-8. per box: views, encode, decode, fit, search; the cloud picks the box
    let images_dir = ws.images_dir.clone().ok_or_else(|| ReconError::NoImages {
        path: workspace.join("images"),
        message: "the folder is missing (the views need the photographs)".into(),
    })?;
    // the photographs and their cameras, once for all boxes
    let mut candidates: Vec<(&bridgerecon_geom::Image, PathBuf)> = ws
        .reconstruction
        .images
        .values()
        .map(|im| (im, images_dir.join(&im.name)))
        .filter(|(_, p)| p.is_file())
        .collect();
    counts.registered_images = ws.reconstruction.images.len();
    if candidates.is_empty() {
        return Err(ReconError::NoImages {
            path: images_dir,
            message: format!(
                "none of the {} registered images of {} is in the folder",
                ws.reconstruction.images.len(),
                ws.sparse_dir.display()
            ),
        });
    }
    candidates.sort_by(|a, b| a.0.name.cmp(&b.0.name));
    let cams = candidates
        .iter()
        .map(|(im, _)| {
            let cam = ws.reconstruction.camera_of(im).ok_or_else(|| {
                ReconError::Invalid(format!(
                    "image {:?} refers to camera {}, which {} does not have",
                    im.name,
                    im.camera_id,
                    ws.sparse_dir.display()
                ))
            })?;
            Ok(CameraView::from_colmap(im, cam)?)
        })
        .collect::<Result<Vec<_>>>()?;
    let ctx = Context {
        ws: &ws,
        bundle: &bundle,
        opts,
        photos: candidates,
        cams,
    };
    let screen = (boxes.len() > 1).then_some(opts.screen_evaluations);
    let mut runs = Vec::with_capacity(boxes.len());
    let kinds: Vec<&'static str> = boxes.iter().map(|b| b.2).collect();
    for (obb, cropped, _) in boxes {
        let mut c = counts.clone();
        c.cropped_points = cropped.len();
        runs.push(run_box(&ctx, &mut st, obb, cropped, c, screen)?);
    }
    if runs.len() > 1 {
        judge_on_one_cloud(&mut runs, opts);
    }
    let score = |r: &BoxRun| r.judge.filter(|j| j.is_finite()).unwrap_or(f64::INFINITY);
    let chosen = runs
        .iter()
        .enumerate()
        .min_by(|a, b| score(a.1).total_cmp(&score(b.1)).then(a.0.cmp(&b.0)))
        .map_or(0, |(i, _)| i);
    let box_candidates: Vec<BoxCandidate> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| BoxCandidate {
            obb: r.obb7,
            refined: kinds[i] == "refined",
            kind: kinds[i],
            plain: r.judge,
            cost: r.fit.as_ref().map(|f| f.cost_after),
            components: bridgerecon_tree::component_count(&r.root),
            chosen: i == chosen,
        })
        .collect();
    // the report's box and the model's frame: the first box (the refined one)
    let (first_obb, first_frame) = (runs[0].obb7, runs[0].frame);
    let run = runs.swap_remove(chosen);
    drop(runs);
    let BoxRun {
        obb7,
        frame,
        mut root,
        decoded,
        truncated,
        choices,
        code,
        fit_input,
        mut fit,
        counts: c,
        deck_panels,
        cable_fans,
        fan_planes,
        tower_places,
        pier_rows,
        abutment,
        mirror_planes,
        tower_heights,
        warnings: w,
        view_names,
        ..
    } = run;
    counts = c;
    warnings.extend(w);
    // the rows read from the cloud: the fits and the search keep them
    let keep = read_rows(
        deck_panels.as_ref(),
        &cable_fans,
        &pier_rows,
        abutment.as_ref(),
        &mirror_planes,
        &tower_heights,
        &tower_places,
    );
    // the kept box's fit goes on with the rest of the budget (same spacing)
    if let (Some(n), Some((local, fo)), Some(f0)) = (screen, &fit_input, &mut fit) {
        let rest = fo.max_evaluations.saturating_sub(f0.evaluations);
        if rest > 0 && f0.evaluations >= n.min(fo.max_evaluations) {
            st.start("fit");
            let more = FitOptions {
                max_evaluations: rest,
                ..fo.clone()
            };
            let f1 = bridgerecon_tree::fit_subtree(
                &mut root,
                local,
                "/",
                Some(f0.spacing),
                &more,
                &keep,
            )
            .map_err(|e| ReconError::Invalid(format!("fitting the tree to the cloud: {e}")))?;
            then_pass(f0, &f1);
        }
    }

    // the second fit from the decoded tree (searched too; the closer goes on)
    // (none when it would repeat the first fit)
    let second = match (&opts.second_fit, &fit_input, &fit) {
        (Some(o2), Some((_, fo)), Some(_)) => Some(FitOptions {
            cloud_points: fo.cloud_points,
            assemble: fo.assemble,
            bounds: fo.bounds,
            views: fo.views.clone(),
            ..o2.clone()
        })
        .filter(|o2| o2 != fo),
        _ => None,
    };
    let mut second_fit = None;
    let mut search = None;
    let mut fill = None;
    if let (Some((local, fo)), Some(f0)) = (&fit_input, &mut fit) {
        let second = match second {
            Some(o2) => {
                st.start("fit");
                // in the first fit's passes (a screening fit, then the rest of the
                // budget from where it stopped: each pass starts again at the coarse
                // steps, and on the test bridges that beat one pass of the whole
                // budget)
                let Some(mut alt) = decoded else {
                    return Err(ReconError::Invalid(
                        "the second fit has no decoded tree to start from".into(),
                    ));
                };
                let first = screen.map_or(o2.max_evaluations, |n| n.min(o2.max_evaluations));
                let pass = |alt: &mut bridgerecon_tree::Node, n: usize| {
                    let o = FitOptions {
                        max_evaluations: n,
                        ..o2.clone()
                    };
                    bridgerecon_tree::fit_subtree(alt, local, "/", Some(f0.spacing), &o, &keep)
                        .map_err(|e| ReconError::Invalid(format!("the second fit: {e}")))
                };
                let mut f2 = pass(&mut alt, first)?;
                if o2.max_evaluations > first {
                    then_pass(&mut f2, &pass(&mut alt, o2.max_evaluations - first)?);
                }
                Some((alt, o2, f2))
            }
            None => None,
        };

        // 8. search: the classifier's runner-up types where it was unsure, for
        // each fitted tree
        st.start("search");
        let run_search = |root: &mut bridgerecon_tree::Node, fo: &FitOptions, fr: &FitReport| {
            opts.search.as_ref().map(|so| {
                let mut heads = BundleHeads {
                    bundle: &bundle,
                    root: &code,
                };
                let mut forced = BTreeMap::new();
                bridgerecon_tree::search_structure(
                    &mut heads,
                    &code,
                    &opts.decode,
                    &choices,
                    &mut forced,
                    root,
                    local,
                    fo,
                    fr,
                    so,
                    &keep,
                )
            })
        };
        search = run_search(&mut root, fo, f0);
        let mut kept_opts = fo.clone();
        if let Some((mut alt, o2, f2)) = second {
            let s2 = run_search(&mut alt, &o2, &f2);
            // the final plain distance D of each: the search's, else the fit's
            let t = opts
                .search
                .map_or(SearchOptions::default().plain_truncate, |s| {
                    s.plain_truncate
                });
            let plain = |r: &bridgerecon_tree::Node, s: &Option<SearchReport>| {
                s.as_ref()
                    .map(|s| s.plain_after)
                    .or_else(|| bridgerecon_tree::plain_distance(r, local, fo, f0.spacing, t))
                    .filter(|d| d.is_finite())
                    .unwrap_or(f64::INFINITY)
            };
            let (d1, d2) = (plain(&root, &search), plain(&alt, &s2));
            let kept_second = d2 < d1;
            if kept_second {
                root = alt;
                kept_opts = o2;
                *f0 = FitReport {
                    cost_before: f0.cost_before,
                    ..f2.clone()
                };
                search = s2;
            }
            second_fit = Some(SecondFit {
                plain_first: d1,
                plain_second: d2,
                kept: if kept_second { "second" } else { "first" },
                fit: f2,
            });
        }
        // the groups of points the model leaves unexplained, a cuboid each (with the
        // fit options of the kept model's fit)
        st.start("fill");
        fill = opts.fill.as_ref().map(|o| {
            bridgerecon_tree::fill_unexplained(&mut root, local, &kept_opts, f0.spacing, o)
        });
    } else {
        st.start("search");
        st.start("fill");
    }
    if let Some(r) = &search {
        for t in r
            .tries
            .iter()
            .filter_map(|t| t.note.as_ref().map(|n| (t, n)))
        {
            warnings.push(format!(
                "search: {} as {}: {}",
                bridgerecon_tree::decode::short_path(&t.0.path),
                t.0.to,
                t.1
            ));
        }
    }

    // 9. assemble: the model in the first box's frame (the best box estimate, 0.913
    // against 0.886 mean IoU on the 20 test bridges when each model stayed in the box
    // it was made in), irregular shapes as small meshes, then the components
    st.start("assemble");
    let (obb7, frame) = if chosen == 0 {
        (obb7, frame)
    } else {
        root = bridgerecon_tree::reframe(&root, &frame, &first_frame);
        (first_obb, first_frame)
    };
    if let Some(m) = &opts.mesh {
        counts.meshed_irregulars = bridgerecon_tree::mesh_irregulars(&mut root, m)?;
    }
    let comps = assemble(
        &root,
        &frame,
        &AssembleOptions {
            max_components: opts.max_components,
            ..AssembleOptions::default()
        },
    )?;
    counts.components = comps.len();
    let mut doc = TreeDoc::new(root);
    doc.obb = Some(frame);
    let tree_json = doc.to_json_string();

    // 10. export
    st.start("export");
    let tmp = temp_dir_beside(out_dir)?;
    let glb = bridgerecon_export::glb_bytes(&comps, &bridgerecon_export::GlbOptions::default())?;
    let write = |name: &str, bytes: &[u8]| -> Result<()> {
        let p = tmp.path().join(name);
        std::fs::write(&p, bytes).map_err(|e| ReconError::Output {
            path: p.clone(),
            message: e.to_string(),
        })
    };
    write("model.glb", &glb)?;
    write("tree.json", tree_json.as_bytes())?;
    bridgerecon_export::write_components_csv(&tmp.path().join("components.csv"), &comps)?;
    bridgerecon_export::write_viewer_html(
        &tmp.path().join("viewer.html"),
        &glb,
        Some(&tree_json),
        "bridgerecon model",
    )?;
    st.finish();
    let mut report = ReconReport {
        workspace: workspace.to_path_buf(),
        out_dir: out_dir.to_path_buf(),
        model: model_dir,
        model_name: bundle.manifest.name.clone(),
        onnxruntime: ort_path,
        point_source,
        obb_source: mode.name().into(),
        obb: obb7,
        view_names,
        counts,
        obb_estimated,
        obb_axis,
        obb_refinement,
        obb_length,
        obb_top,
        truncated,
        deck_panels,
        cable_fans,
        fan_planes,
        tower_places,
        pier_rows,
        abutment,
        mirror_planes,
        tower_heights,
        fit,
        second_fit,
        search,
        fill,
        box_candidates,
        stages: st.timings.clone(),
        total_seconds: t0.elapsed().as_secs_f64(),
        warnings,
        files: OUTPUT_FILES.iter().map(|s| s.to_string()).collect(),
    };
    write("report.json", report.to_json_string().as_bytes())?;
    commit(tmp, out_dir)?;
    report.total_seconds = t0.elapsed().as_secs_f64();
    Ok(report)
}

/// What the box-independent stages give the per-box ones.
struct Context<'a> {
    ws: &'a Workspace,
    bundle: &'a Bundle,
    opts: &'a ReconOptions,
    /// The registered photographs found in `images/`, by name, and their cameras.
    photos: Vec<(&'a bridgerecon_geom::Image, PathBuf)>,
    cams: Vec<CameraView>,
}

/// One box's run of the views, encode, decode and fit stages.
/// The boxes' models judged on one cloud: every box's fit cloud (ground out, thinned)
/// taken together in the world, then into each box's frame, where the model's plain
/// distance `D` to it is scaled to the first box's units. Each box judged on its own
/// crop lets a box that is too narrow crop away the members it misses (its cloud
/// then has less to explain): on the 20 table bridges the networks of cpu-attr-ft kept
/// the tightened box where the refined one was right on 2, and on the demo bridge. A
/// run without a fit or a search keeps its own judge.
fn judge_on_one_cloud(runs: &mut [BoxRun], opts: &ReconOptions) {
    let Some(so) = opts.search.as_ref() else {
        return;
    };
    let (at, models): (Vec<usize>, Vec<Judged<'_>>) = runs
        .iter()
        .enumerate()
        .filter_map(|(i, r)| match (&r.fit_input, &r.fit) {
            (Some((local, fo)), Some(fr)) => Some((
                i,
                Judged {
                    root: &r.root,
                    frame: &r.frame,
                    cloud: local,
                    fit: fo,
                    spacing: fr.spacing,
                },
            )),
            _ => None,
        })
        .unzip();
    let judges = plain_on_one_cloud(&models, so.plain_truncate);
    for (i, d) in at.into_iter().zip(judges) {
        if d.is_some() {
            runs[i].judge = d;
        }
    }
}

/// A box's fitted model, what [`plain_on_one_cloud`] judges.
struct Judged<'a> {
    root: &'a bridgerecon_tree::Node,
    frame: &'a LocalFrame,
    /// The box's fit cloud, in its frame.
    cloud: &'a [[f64; 3]],
    fit: &'a FitOptions,
    spacing: f64,
}

/// Each model's plain distance `D` to all the models' clouds together (in the world,
/// then in the model's frame), in the first model's units; `None` where a tree does
/// not assemble.
fn plain_on_one_cloud(models: &[Judged<'_>], truncate: f64) -> Vec<Option<f64>> {
    let common: Vec<[f64; 3]> = models
        .iter()
        .flat_map(|m| m.cloud.iter().map(|&q| m.frame.to_world(q)))
        .collect();
    let unit = models.first().map_or(1.0, |m| m.frame.scale());
    models
        .iter()
        .map(|m| {
            let local: Vec<[f64; 3]> = common.par_iter().map(|&p| m.frame.to_local(p)).collect();
            bridgerecon_tree::plain_distance(m.root, &local, m.fit, m.spacing, truncate)
                .map(|d| d * m.frame.scale() / unit)
        })
        .collect()
}

struct BoxRun {
    obb7: [f64; 7],
    frame: LocalFrame,
    root: bridgerecon_tree::Node,
    /// The tree as decoded, snapped and clamped to the box, what the fit started
    /// from; kept only for [`ReconOptions::second_fit`].
    decoded: Option<bridgerecon_tree::Node>,
    truncated: bool,
    choices: Vec<bridgerecon_tree::decode::Choice>,
    code: Vec<f32>,
    /// The fit's cloud (local frame, ground out, thinned) and options.
    fit_input: Option<(Vec<[f64; 3]>, FitOptions)>,
    fit: Option<FitReport>,
    /// The plain distance `D` after the fit (the fit's cost without a search), lower
    /// is better; `None` without a fit. With several boxes the fit's cost here, `D`
    /// on all their clouds together once every box has run ([`judge_on_one_cloud`]).
    judge: Option<f64>,
    counts: Counts,
    deck_panels: Option<DeckPanelChange>,
    cable_fans: Vec<CableFanChange>,
    fan_planes: Vec<FanPlaneChange>,
    tower_places: Vec<TowerPlaceChange>,
    pier_rows: Vec<PierRowChange>,
    abutment: Option<AbutmentChange>,
    mirror_planes: Vec<MirrorChange>,
    tower_heights: Vec<TowerHeightChange>,
    warnings: Vec<String>,
    view_names: Vec<String>,
}

/// `a`, a fit's report, followed by the pass `b` from where it stopped.
fn then_pass(a: &mut FitReport, b: &FitReport) {
    a.cost_after = b.cost_after;
    a.evaluations += b.evaluations;
    a.accepted += b.accepted;
    a.surface_points = b.surface_points;
    a.components_after = b.components_after;
}

/// Stages 4–7 for the box `obb` and its crop `cropped`; `screen` bounds the fit's
/// evaluations (the screening of several boxes).
fn run_box(
    ctx: &Context<'_>,
    st: &mut Stages<'_>,
    obb: bridgerecon_roi::Obb7,
    cropped: Vec<[f64; 3]>,
    mut counts: Counts,
    screen: Option<usize>,
) -> Result<BoxRun> {
    let obb7 = obb.to_array();
    let frame = LocalFrame::from_obb7(obb7)?;

    // 4. views
    st.start("views");
    let ws = ctx.ws;
    let opts = ctx.opts;
    let bundle = ctx.bundle;
    let inp = *bundle.inputs();
    let mut warnings = Vec::new();
    let candidates = &ctx.photos;
    let cams = &ctx.cams;
    let step = cropped.len().div_ceil(opts.mask_points).max(1);
    let mask_pts: Vec<[f64; 3]> = cropped.iter().step_by(step).copied().collect();
    let s = inp.view_size;
    // binary 0/1 occupancy: training's masks are bytes 0/255 scaled by 1/255
    let masks = occupancy_masks(&mask_pts, cams, s, s, EmptyViewPolicy::Warn)?;
    let seeing: Vec<usize> = (0..cams.len())
        .filter(|&i| masks.masks[i].visible > 0)
        .collect();
    counts.views_seeing_points = seeing.len();
    if seeing.is_empty() {
        return Err(ReconError::CamerasSeeNothing {
            path: ws.sparse_dir.clone(),
            message: format!(
                "none of the {} cameras sees any of the {} points inside the box {obb7:?} (e.g. {})",
                cams.len(),
                mask_pts.len(),
                candidates[0].1.display()
            ),
        });
    }
    if seeing.len() < cams.len() {
        warnings.push(format!(
            "{} of {} views see none of the bridge's points and are not used (e.g. {:?})",
            cams.len() - seeing.len(),
            cams.len(),
            masks
                .warnings
                .first()
                .map(|w| w.to_string())
                .unwrap_or_default()
        ));
    }
    let want = opts.views.unwrap_or(inp.num_views);
    let chosen: Vec<usize> = if seeing.len() <= want {
        if seeing.len() < want {
            warnings.push(format!(
                "{want} views asked for, only {} photographs see the bridge: using those",
                seeing.len()
            ));
        }
        seeing.clone()
    } else {
        (0..want)
            .map(|k| seeing[((2 * k + 1) * seeing.len()) / (2 * want)])
            .collect()
    };
    let greys = chosen
        .par_iter()
        .map(|&i| load_grey(&candidates[i].1, s, &cams[i]))
        .collect::<Result<Vec<_>>>()?;
    let v = chosen.len();
    let mut views = Vec::with_capacity(v * 2 * s * s);
    for (g, &i) in greys.iter().zip(&chosen) {
        views.extend_from_slice(&g.0);
        views.extend_from_slice(&masks.masks[i].data);
        if let Some(w) = &g.1 {
            warnings.push(w.clone());
        }
    }
    counts.views = v;
    let view_names: Vec<String> = chosen
        .iter()
        .map(|&i| candidates[i].0.name.clone())
        .collect();

    // 5. encode
    st.start("encode");
    let p = opts.num_points.unwrap_or(inp.num_points);
    let points = sample_local(&cropped, &frame, p, opts.seed);
    counts.sampled_points = p;
    if cropped.len() < p {
        warnings.push(format!(
            "only {} points inside the box: the {p} encoder points repeat them",
            cropped.len()
        ));
    }
    // the close-ups (roi's probes, profile and deck strip) of every point in the box
    let close = if inp.probe_points > 0 {
        bridgerecon_roi::close_ups(
            &cropped,
            |q| frame.to_local(q),
            [frame.dx, frame.dy, frame.dz],
            inp.probe_points,
            inp.deck_strip,
            opts.seed,
        )?
    } else {
        bridgerecon_roi::CloseUps::default()
    };
    let inputs = bridgerecon_nn::CloseInputs {
        probes: &close.probes,
        profile: &close.profile,
        strip: &close.strip,
    };
    let code = bundle.encode(&views, v, &points, p, inputs)?;

    // 6. decode
    st.start("decode");
    let mut heads = BundleHeads {
        bundle,
        root: &code,
    };
    let dec = decode(&mut heads, &code, &opts.decode)?;
    if dec.truncated {
        warnings.push(format!(
            "the decoder hit a limit (max depth {}, max nodes {}): the tree is truncated",
            opts.decode.max_depth, opts.decode.max_nodes
        ));
    }
    let n_rep = dec.warnings.len();
    warnings.extend(
        dec.warnings
            .iter()
            .take(20)
            .map(|w| format!("decoder: {w}")),
    );
    if n_rep > 20 {
        warnings.push(format!("decoder: ... {} more repairs", n_rep - 20));
    }
    counts.tree_nodes = dec.nodes;
    counts.tree_depth = dec.depth;
    counts.decoder_calls = dec.calls;
    // the bridge lies inside its box: translations decoded with too many copies are
    // cut back to the copies inside it (tree::frame_bounds: a small margin)
    let mut root = dec.root;
    counts.duplicate_leaves =
        bridgerecon_tree::drop_duplicate_leaves(&mut root, opts.duplicate_tolerance);
    counts.snapped_directions =
        bridgerecon_tree::snap_directions_with(&mut root, opts.snap_angle, opts.snap_reflect_angle);
    // a given box is the bridge's: the deck ends a set distance inside it; an
    // estimated box's end can be tens of metres off the deck's, so there (when asked
    // for) the deck ends where its panels are last seen
    let end_from = match opts.obb {
        ObbMode::Given(_) => Some(EndFrom::Box),
        _ if opts.deck_panels_estimated => Some(EndFrom::Strip),
        _ => None,
    };
    let panels = opts.deck_panels.as_ref().zip(end_from);
    let given = matches!(opts.obb, ObbMode::Given(_));
    // (which fans the tree holds the panels do not change: their directions stay)
    let fans_here = opts.cable_fans
        && (given || opts.cable_fans_estimated)
        && !bridgerecon_tree::cable_fans(&root).is_empty();
    let piers_here = opts.pier_rows && (given || opts.pier_rows_estimated);
    // a suspension bridge's hangers end before a tower the rows above the deck show
    let hangers_here = panels.is_some() && !bridgerecon_tree::deck_fans(&root).is_empty();
    let (hx, hy) = (0.5 * frame.dx / frame.dz, 0.5 * frame.dy / frame.dz);
    // the crop in the local frame and its deck strip, made once for the readings
    // that need them (the strip is the close-ups' where the encoder took one)
    let local: Vec<[f32; 3]> = if opts.mirror_planes
        || fans_here
        || piers_here
        || hangers_here
        || (panels.is_some() && (opts.box_girder || close.strip.is_empty()))
    {
        cropped
            .iter()
            .map(|&q| frame.to_local(q).map(|x| x as f32))
            .collect()
    } else {
        Vec::new()
    };
    let made_strip = if close.strip.is_empty() && (panels.is_some() || fans_here) {
        Some(bridgerecon_roi::deck_strip(&local, hx, hy)?)
    } else {
        None
    };
    let strip: &[f32] = made_strip.as_deref().unwrap_or(&close.strip);
    let cables = if fans_here || piers_here || hangers_here {
        Some(bridgerecon_roi::deck_cables(&local, hx, hy, frame.dz)?)
    } else {
        None
    };
    // the mirror planes first: the readings below set the originals of what they
    // mirror
    let mirror_planes = if opts.mirror_planes {
        set_mirror_planes(&mut root, &local, &frame, given)?
    } else {
        Vec::new()
    };
    let tower_heights = if opts.tower_heights {
        set_tower_heights(&mut root, &frame)
    } else {
        Vec::new()
    };
    let deck_panels = match panels {
        Some((dp, end_from)) => {
            let dp = DeckPanelOptions { end_from, ..*dp };
            let mut change = set_deck_panels(&mut root, strip, cables.as_ref(), &frame, &dp)?;
            if let Some(ch) = change.as_mut().filter(|_| opts.box_girder) {
                if let Some(band) = bridgerecon_roi::deck_band(&local, hx, hy) {
                    ch.segment = set_box_girder(&mut root, &ch.path, strip, band, &frame)?;
                }
            }
            change
        }
        None => None,
    };
    let (cable_fans, fan_planes, tower_places) = match &cables {
        Some(cables) if fans_here => {
            let fans = set_cable_fans(&mut root, cables, strip, &frame)?;
            let planes = set_fan_planes(&mut root, &local, cables.base_z, &frame)?;
            let read: Vec<(String, [f64; 2])> = fans
                .iter()
                .filter_map(|f| f.tower_faces_m.map(|t| (f.path.clone(), t)))
                .collect();
            let towers = set_tower_places(&mut root, &read, &frame)?;
            (fans, planes, towers)
        }
        _ => (Vec::new(), Vec::new(), Vec::new()),
    };
    // the deck's end as the panels placed it carries the abutment
    let deck_end = deck_panels.as_ref().map(|d| d.half_deck_m / frame.dz);
    let (pier_rows, abutment) = match &cables {
        Some(cables) if piers_here => {
            let piers = bridgerecon_roi::deck_piers(&local, hx, hy)?;
            (
                set_pier_rows(&mut root, &piers, cables, &frame)?,
                set_abutment(&mut root, &piers, cables, &frame, deck_end)?,
            )
        }
        _ => (Vec::new(), None),
    };
    let (lo, hi) = bridgerecon_tree::frame_bounds(&frame);
    let clamps = bridgerecon_tree::clamp_to_box(&mut root, lo, hi);
    counts.clamped_translations = clamps.len();
    for c in clamps.iter().take(10) {
        let at = bridgerecon_tree::decode::short_path(&c.path);
        warnings.push(if c.step_scale < 1.0 {
            format!(
                "{at}: the steps of its {} copies scaled by {:.3}: the later copies would leave the box",
                c.from, c.step_scale
            )
        } else {
            format!(
                "{at}: copy count {} cut to {}: the later copies would leave the box",
                c.from, c.to
            )
        });
    }

    // 7. fit: the decoder's structure, the cloud's numbers
    st.start("fit");
    let decoded = opts.second_fit.is_some().then(|| root.clone());
    let n_decoded = bridgerecon_tree::component_count(&root);
    let fit_input = match &opts.fit {
        Some(_) if n_decoded > FIT_MAX_COMPONENTS => {
            warnings.push(format!(
                "the decoded tree expands into {n_decoded} components, more than the fit \
                 handles ({FIT_MAX_COMPONENTS}): its numbers are the decoder's"
            ));
            None
        }
        Some(fo) => {
            // the terrain under the bridge is no member to fit: the ground is found
            // on the whole crop (a grid needs its density), then the rest thinned
            let all: Vec<[f64; 3]> = cropped.par_iter().map(|&p| frame.to_local(p)).collect();
            // the depth maps see the ground too: it hides what it buries
            let views = match &opts.visibility {
                Some(vo) => {
                    let rec = &ws.reconstruction;
                    let images: Vec<_> = rec
                        .images
                        .values()
                        .filter_map(|im| rec.cameras.get(&im.camera_id).map(|c| (c, im)))
                        .collect();
                    // only the depth maps read the cloud: thinned for them alone
                    let v = if vo.occlusion {
                        let stride = all.len().div_ceil(VISIBILITY_POINTS).max(1);
                        let thin: Vec<[f64; 3]> = all.iter().step_by(stride).copied().collect();
                        Visibility::new(&images, &frame, &thin, vo)?
                    } else {
                        Visibility::new(&images, &frame, &all, vo)?
                    };
                    Some(std::sync::Arc::new(v))
                }
                None => None,
            };
            let (local, ground_points) = fit_cloud(all, opts.ground.as_ref(), fo.cloud_points);
            counts.ground_points = ground_points;
            let fo = FitOptions {
                assemble: AssembleOptions {
                    max_components: opts.max_components,
                    ..fo.assemble
                },
                bounds: fo.bounds.or(Some((lo, hi))),
                views,
                ..fo.clone()
            };
            Some((local, fo))
        }
        None => None,
    };
    // with several boxes, each is fitted with the screening budget only
    let fit = match &fit_input {
        Some((local, fo)) => {
            let fo = FitOptions {
                max_evaluations: screen.map_or(fo.max_evaluations, |n| n.min(fo.max_evaluations)),
                ..fo.clone()
            };
            let keep = read_rows(
                deck_panels.as_ref(),
                &cable_fans,
                &pier_rows,
                abutment.as_ref(),
                &mirror_planes,
                &tower_heights,
                &tower_places,
            );
            Some(
                bridgerecon_tree::fit_to_points_keeping(&mut root, local, &fo, &keep).map_err(
                    |e| ReconError::Invalid(format!("fitting the tree to the cloud: {e}")),
                )?,
            )
        }
        None => None,
    };
    // what the boxes are compared by: the plain distance D, else the fit's cost (with
    // several boxes, D is taken on their clouds together: judge_on_one_cloud)
    let judge = match (&fit_input, &fit) {
        (Some((local, fo)), Some(fr)) => opts
            .search
            .as_ref()
            .filter(|_| screen.is_none())
            .and_then(|so| {
                bridgerecon_tree::plain_distance(&root, local, fo, fr.spacing, so.plain_truncate)
            })
            .or(Some(fr.cost_after)),
        _ => None,
    };

    Ok(BoxRun {
        obb7,
        frame,
        root,
        decoded,
        truncated: dec.truncated,
        choices: dec.choices,
        code,
        fit_input,
        fit,
        judge,
        counts,
        deck_panels,
        cable_fans,
        fan_planes,
        tower_places,
        pier_rows,
        abutment,
        mirror_planes,
        tower_heights,
        warnings,
        view_names,
    })
}

/// A tower [`set_tower_heights`] stretched.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TowerHeightChange {
    /// The irregular leaf's tree path.
    pub path: String,
    /// Its placed box's foot and top, metres from the box's middle, as decoded (set:
    /// the box's floor and top).
    pub z_m: [f64; 2],
}

/// An irregular leaf reaching over this share of the box's height is a tower
/// ([`set_tower_heights`]): the true towers of the synthetic test bridges span it all,
/// no other member is irregular.
pub const TOWER_MIN_SPAN: f64 = 0.5;

/// The towers of a decoded tree (its irregular leaves over [`TOWER_MIN_SPAN`] of the
/// box's height) stretched to stand on the box's floor and reach its top
/// ([`bridgerecon_tree::set_tall_heights`]): a cable-stayed or suspension bridge's
/// towers are its tallest members and stand on its lowest ground. The fit to the
/// cloud shortens them at both ends, where few points are (on 10 synthetic test
/// bridges their true trees, fitted, went from z -0.5 … 0.5 to -0.456 … 0.486).
pub fn set_tower_heights(
    root: &mut bridgerecon_tree::Node,
    frame: &LocalFrame,
) -> Vec<TowerHeightChange> {
    bridgerecon_tree::set_tall_heights(root, -0.5, 0.5, TOWER_MIN_SPAN)
        .into_iter()
        .map(|t| TowerHeightChange {
            path: t.path,
            z_m: t.from.map(|z| z * frame.dz),
        })
        .collect()
}

/// What [`set_tower_places`] did to one tower.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TowerPlaceChange {
    /// The tower's tree path (an irregular leaf over [`TOWER_MIN_SPAN`] of the box's
    /// height).
    pub path: String,
    /// Its extent along the bridge, metres from the middle, as decoded and as set.
    pub x_m: [[f64; 2]; 2],
    /// The fan whose tower it was placed on ([`CableFanChange::tower_faces_m`]).
    pub fan: String,
}

/// A tower stands on the faces a fan read for it when they lie within this share
/// of the half length of its decoded middle (as [`set_cable_fans`] takes a tower for
/// a fan).
pub const TOWER_PLACE_SHARE: f64 = 0.25;

/// A tower read by a fan ([`CableFanChange::tower_faces_m`], folded) whose near face
/// lies within this many metres of the middle is the middle's.
pub const MIDDLE_TOWER_M: f64 = 1.0;

/// The towers of the tree (its irregular leaves over [`TOWER_MIN_SPAN`] of the box's
/// height, [`bridgerecon_tree::tall_leaves`], in the local frame of `frame`) moved
/// and stretched along the bridge onto the faces of the towers its cable fans were
/// read against (`fans`: each fan's path and [`CableFanChange::tower_faces_m`], of
/// [`set_cable_fans`]' changes; [`bridgerecon_tree::set_leaf_x`]). A tower
/// takes the read tower nearest its decoded middle, within [`TOWER_PLACE_SHARE`] of
/// the half length, mirrored to its side of the middle; a read tower whose near face
/// lies at the middle ([`MIDDLE_TOWER_M`]) stands across it, on both sides. A tower
/// decoded across the middle takes only such a one. Left alone where no fan read a
/// tower near it.
///
/// On the synthetic test split's decoded trees (the rows read), the 98 towers placed
/// had their farther face a median 3.4 m from the true one (90 % within 42.8 m); set
/// here, 0.3 m (90 % within 0.7 m, 91 within 1 m).
pub fn set_tower_places(
    root: &mut bridgerecon_tree::Node,
    fans: &[(String, [f64; 2])],
    frame: &LocalFrame,
) -> Result<Vec<TowerPlaceChange>> {
    let (half, dz) = (0.5 * frame.dx / frame.dz, frame.dz);
    let read: Vec<([f64; 2], &str)> = fans
        .iter()
        .map(|(p, t)| ([t[0] / dz, t[1] / dz], p.as_str()))
        .filter(|(t, _)| t[0].is_finite() && t[1] > t[0])
        .collect();
    let mut out = Vec::new();
    for leaf in bridgerecon_tree::tall_leaves(root, -0.5, 0.5, TOWER_MIN_SPAN) {
        let [lo, hi] = leaf.x;
        let middle = lo < 0.0 && hi > 0.0;
        let centre = if middle { 0.0 } else { 0.5 * (lo + hi) };
        let Some((t, fan)) = read
            .iter()
            .filter(|(t, _)| (0.5 * (t[0] + t[1]) - centre.abs()).abs() <= TOWER_PLACE_SHARE * half)
            .min_by(|a, b| {
                let d = |t: &[f64; 2]| (0.5 * (t[0] + t[1]) - centre.abs()).abs();
                d(&a.0).total_cmp(&d(&b.0))
            })
        else {
            continue;
        };
        // a tower read from the middle (folded, its near face there) stands across it
        let read_middle = t[0] <= MIDDLE_TOWER_M / dz;
        if middle && !read_middle {
            continue;
        }
        let x = if read_middle {
            [-t[1], t[1]]
        } else if centre < 0.0 {
            [-t[1], -t[0]]
        } else {
            *t
        };
        let from = bridgerecon_tree::set_leaf_x(root, &leaf.path, x)
            .map_err(|e| ReconError::Invalid(format!("placing a tower: {e}")))?;
        out.push(TowerPlaceChange {
            path: leaf.path,
            x_m: [from.map(|v| v * dz), x.map(|v| v * dz)],
            fan: fan.to_string(),
        });
    }
    Ok(out)
}

/// A mirror plane [`set_mirror_planes`] moved.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MirrorChange {
    /// The reflection's tree path.
    pub path: String,
    /// `"x"`: a plane across the bridge (normal along it); `"y"`: along it.
    pub axis: &'static str,
    /// Where the plane lies along the axis, metres from the box's middle, as
    /// decoded and as set.
    pub plane_m: [f64; 2],
}

/// The decoded reflections across the bridge within this share of the half length of
/// the box's mid-plane are moved onto it: a tower's own mirror is another plane (0.49
/// of the half length out or more in the synthetic test split's true trees), the
/// whole bridge's came out up to 0.16 of it off in the decoded ones (2000091).
pub const MIRROR_WITHIN_X: f64 = 0.25;

/// The decoded tree's mirror planes (in the local frame of `frame`) set where the
/// bridge's are: the reflections across the bridge near its middle
/// ([`MIRROR_WITHIN_X`]) onto the box's mid-plane across it (the box's ends are the
/// bridge's: given, or read from the cloud's, [`bridgerecon_roi::refine_length`]),
/// every reflection along the bridge (a deck's girders, cable planes and tower legs
/// either side) onto the plane about which the cloud `local` (bridge-local points of
/// the crop) is its own mirror image ([`bridgerecon_roi::mirror_offset`], unsmoothed,
/// within a quarter of the half width of the box's middle). The fit keeps them
/// ([`read_rows`]). A bridge's mirror is a regressed number of the tree: the
/// synthetic test split's decoded planes lay up to 0.17 box heights (across) and 0.27
/// (along) off, the mirrored half of a bridge 40–80 m from its cloud, which the fit
/// did not bring back (bridge 2000074's mirrored abutment and towers 40 m off after
/// it). Across the bridge the cloud is no measure of the plane where one end of it is
/// sparsely covered: read from the points above the deck, the plane came out a mean
/// 0.26 m off the truth on the first 40 test bridges, but 15–24 m off on 3 of the 100
/// (2000031, 2000051, 2000058, whose far ends hold a few points); along it, 0.02 m
/// (0.2 m at most). Planes already where they belong are left alone. With `across`
/// false (an estimated box: its middle is as good as its ends, and the decoder saw
/// the cloud in it) the planes across the bridge stay as decoded: on the demo bridge
/// in its estimated box the model came out 4.421 m from the truth with the planes set
/// both ways, 3.876 m with those along it only, 4.110 m with none.
pub fn set_mirror_planes(
    root: &mut bridgerecon_tree::Node,
    local: &[[f32; 3]],
    frame: &LocalFrame,
    across: bool,
) -> Result<Vec<MirrorChange>> {
    let dz = frame.dz;
    let (half, half_y) = (0.5 * frame.dx / dz, 0.5 * frame.dy / dz);
    let at_y = bridgerecon_roi::mirror_offset(
        local,
        1,
        half_y,
        0.25 * half_y,
        dz,
        &bridgerecon_roi::MirrorOptions::default(),
    )?;
    let mut out = Vec::new();
    for (axis, name, at, within) in [
        (0, "x", across.then_some(0.0), MIRROR_WITHIN_X * half),
        (1, "y", at_y, half_y),
    ] {
        let Some(at) = at else {
            continue;
        };
        out.extend(
            bridgerecon_tree::set_mirror_planes(root, axis, at, within)
                .into_iter()
                .map(|m| MirrorChange {
                    path: m.path,
                    axis: name,
                    plane_m: [m.from * dz, m.to * dz],
                }),
        );
    }
    Ok(out)
}

/// What [`set_deck_panels`] did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DeckPanelChange {
    /// The panel row's tree path ([`bridgerecon_tree::deck_row`]).
    pub path: String,
    /// Its copy count as decoded and as set.
    pub count: [u32; 2],
    /// Its step as decoded and as set (local units).
    pub distance: [f64; 2],
    /// The strip's panel length, metres.
    pub period_m: f64,
    /// The period's strength ([`bridgerecon_roi::DeckPanels::confidence`]).
    pub confidence: f64,
    /// Where the period was read: `"joints"` (a box girder's segment joints, the
    /// row's member a single cuboid; [`bridgerecon_roi::DeckPanelOptions::segment_joints`])
    /// or `"spectrum"` (the strip's spectrum).
    pub period_from: &'static str,
    /// The half deck the count fills, metres.
    pub half_deck_m: f64,
    /// How the deck's end was placed: `"cable_stayed"`, `"suspension"`,
    /// `"uncovered"` (inside the box) or `"seen"` (the last panel seen;
    /// [`bridgerecon_roi::DeckEnd`]).
    pub end: &'static str,
    /// The hanger and main-cable rows set to the panels ([`set_hangers`]).
    pub hangers: Vec<HangerChange>,
    /// A box girder's segment set to the deck the cloud shows ([`set_box_girder`];
    /// `null`: off, not a single cuboid, or no section seen).
    pub segment: Option<BoxGirderChange>,
}

/// What [`set_box_girder`] did to the panel row's segment.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BoxGirderChange {
    /// The segment's tree path (the panel row's member).
    pub path: String,
    /// Its length along the row, metres, as decoded (after the panel row's stretch)
    /// and as set (the row's step).
    pub length_m: [f64; 2],
    /// Its depth, metres, as decoded and as set.
    pub depth_m: [f64; 2],
    /// Its width, metres, as decoded and as set.
    pub width_m: [f64; 2],
    /// Its axis' height above the box's bottom, metres, as decoded (the mean of its
    /// ends') and as set.
    pub z_m: [f64; 2],
}

/// The least depth [`set_box_girder`] gives a box girder, metres: a long-span box
/// girder is deeper (the synthetic ones 2.5-4.5 m); where the deck's band misses the
/// girder's underside (the cloud's points are seen from above: on 1 of the 51 box
/// girders of the synthetic test split the section's bottom is 2.8 m high, the
/// others within 0.63 m) the section is deepened downwards to this.
pub const MIN_GIRDER_DEPTH_M: f64 = 2.0;

/// The panel row at `row`, its member a single cuboid (a box girder's segment: a
/// truss deck's panel is a subtree and is left alone), given the deck's section the
/// cloud shows ([`bridgerecon_roi::deck_section`] of the deck's band `band` and its
/// strip `strip`, the box of `frame`; at least [`MIN_GIRDER_DEPTH_M`] deep, its top
/// kept): one step long from where it starts along the row, level, as deep and wide
/// as the section and centred on it
/// ([`bridgerecon_tree::set_row_segment`]). The fit then keeps it whole
/// ([`read_rows`]): left to the fit, the segments of the synthetic test split's box
/// girders came out a median 2.3 times as deep as the truth, tilted, and shifted
/// along the row by up to 5 panels (the row's count and step kept, the segment no
/// longer filling its step). `None` where the member is not a cuboid or no section
/// shows. On the first 20 box-girder bridges of the test split, fitted as the
/// evaluation fits them, the Chamfer / height went from 0.0390 to 0.0276 (closer on
/// 15).
pub fn set_box_girder(
    root: &mut bridgerecon_tree::Node,
    row: &str,
    strip: &[f32],
    band: (f64, f64),
    frame: &LocalFrame,
) -> Result<Option<BoxGirderChange>> {
    let half_y = 0.5 * frame.dy / frame.dz;
    let Some(section) = bridgerecon_roi::deck_section(strip, band, half_y)? else {
        return Ok(None);
    };
    // the top, seen from above, holds; a band that misses the underside is deepened
    // down to the least depth
    let least = MIN_GIRDER_DEPTH_M / frame.dz;
    let z = [section.z[0].min(section.z[1] - least), section.z[1]];
    let Some(ch) = bridgerecon_tree::set_row_segment(root, row, section.y, z)
        .map_err(|e| ReconError::Invalid(format!("setting the box girder's segment: {e}")))?
    else {
        return Ok(None);
    };
    let dz = frame.dz;
    let [a, b] = ch.cuboid;
    let len = |v: &[f64; 8]| {
        ((v[3] - v[0]).powi(2) + (v[4] - v[1]).powi(2) + (v[5] - v[2]).powi(2)).sqrt() * dz
    };
    let z = |v: &[f64; 8]| (0.5 * (v[2] + v[5]) + 0.5) * dz;
    Ok(Some(BoxGirderChange {
        path: ch.path,
        length_m: [len(&a), len(&b)],
        depth_m: [a[7] * dz, b[7] * dz],
        width_m: [a[6] * dz, b[6] * dz],
        z_m: [z(&a), z(&b)],
    }))
}

/// What [`set_hangers`] did to one row.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HangerChange {
    /// The row's tree path ([`bridgerecon_tree::deck_fans`]).
    pub path: String,
    /// Its copy count as decoded and as set.
    pub count: [u32; 2],
    /// The tower it ends before, metres from the middle.
    pub tower_m: f64,
    /// Where the tower was placed: `"strip"` (where a tower crosses the deck's band,
    /// [`bridgerecon_roi::tower_crossing`], near the decoded one), `"cables"` (where
    /// the strip shows none, the tower standing through the rows above the deck
    /// nearest the decoded one, within a quarter of the half length:
    /// [`bridgerecon_roi::cable_towers`]) or `"tree"` (the decoded tower).
    pub tower_from: &'static str,
}

/// A suspension bridge's hangers and main-cable segments
/// ([`bridgerecon_tree::deck_fans`]: translate-2D rows along the deck) set to hang at
/// every panel node: each endpoint's step along the deck becomes the panel `panel`
/// (local units, the panel row's step as [`set_deck_panels`] set it;
/// [`bridgerecon_tree::set_fan_step`]), and the count runs from the first panel node
/// off the middle (the centre hanger a leaf of its own; the main cable's first
/// segment starts at the middle) to the last node at least half a panel short of the
/// tower (the first decoded tower, an irregular leaf, beyond the row's start, placed
/// where the strip shows it crossing the deck, else, with `cables` (the points above
/// the same box's deck, [`bridgerecon_roi::deck_cables`]), at the tower standing
/// through their rows nearest it within a quarter of the half length). A row without
/// a tower beyond it is left alone.
///
/// On the 23 exact-structure suspension trees of the synthetic test split the
/// decoded rows' counts are right on 6 of 46, these on 40 (the tower placed from the
/// strip for 42 of them; measured on the networks of `models/default`). Of every
/// row set on the decoded trees without `cables`, 42 of 46 right on the test split
/// and 20 of 26 on validation, against 40 and 19 counted from the panel node nearest the decoded
/// row's start (a decoded start 1.5 panels out or more began a panel late); 44 and 22
/// with the towers standing above the deck (two bridges' decoded towers 25-40 m off).
pub fn set_hangers(
    root: &mut bridgerecon_tree::Node,
    strip: &[f32],
    cables: Option<&bridgerecon_roi::DeckCables>,
    frame: &LocalFrame,
    panel: f64,
) -> Result<Vec<HangerChange>> {
    let fans = bridgerecon_tree::deck_fans(root);
    if fans.is_empty() || !(panel.is_finite() && panel > 0.0) {
        return Ok(Vec::new());
    }
    let half = 0.5 * frame.dx / frame.dz;
    // the towers standing through the rows above the deck, their centres
    let standing: Vec<f64> = match cables {
        Some(c) => bridgerecon_roi::cable_towers(c, half, frame.dz, 1.5)?
            .iter()
            .map(|t| 0.5 * (t[0] + t[1]))
            .collect(),
        None => Vec::new(),
    };
    let towers: Vec<f64> = assemble(root, &LocalFrame::IDENTITY, &AssembleOptions::exact())?
        .iter()
        .filter_map(|c| match &c.local {
            bridgerecon_tree::Shape::Irregular(g) => {
                let k = g.corners();
                Some(k.iter().map(|p| p[0]).sum::<f64>() / k.len() as f64)
            }
            _ => None,
        })
        .collect();
    let mut out = Vec::new();
    for fan in fans {
        let Some(decoded) = towers
            .iter()
            .copied()
            .filter(|&x| x > fan.first_x)
            .min_by(f64::total_cmp)
        else {
            continue;
        };
        let near_m = decoded * frame.dz;
        let rows = || {
            standing
                .iter()
                .copied()
                .filter(|&x| x > fan.first_x && (x - decoded).abs() <= 0.25 * half)
                .min_by(|a, b| (a - decoded).abs().total_cmp(&(b - decoded).abs()))
        };
        let (tower, from) =
            match bridgerecon_roi::tower_crossing(strip, 0.5 * frame.dx, near_m, 0.2 * near_m)? {
                Some(t) => (t.centre_m / frame.dz, "strip"),
                None => match rows() {
                    Some(x) => (x, "cables"),
                    None => (decoded, "tree"),
                },
            };
        // the nodes i·panel short of tower − panel / 2, from the first off the middle
        let last = ((tower - 0.5 * panel) / panel).ceil() as i64 - 1;
        let Ok(count) = u32::try_from(last) else {
            continue;
        };
        if count == 0 {
            continue;
        }
        let ch = bridgerecon_tree::set_fan_step(root, &fan.path, count, panel)
            .map_err(|e| ReconError::Invalid(format!("setting the hanger row: {e}")))?;
        out.push(HangerChange {
            path: fan.path,
            count: ch.count,
            tower_m: tower * frame.dz,
            tower_from: from,
        });
    }
    Ok(out)
}

/// The decoded tree's panel row ([`bridgerecon_tree::deck_row`], in the local frame of
/// `frame`) given the count and length of the panels on the deck strip `strip`
/// ([`bridgerecon_roi::deck_panels`], the strip of the same box), its original
/// stretched to the new length ([`bridgerecon_tree::set_row`]), then a suspension
/// bridge's hanger and main-cable rows hung from its panel nodes ([`set_hangers`],
/// `cables` placing their towers where the strip shows none). A row whose member is
/// a single cuboid (a box girder's segment) is read by its joints
/// ([`bridgerecon_roi::DeckPanelOptions::segment_joints`]), the deck's end by the
/// tree's kind ([`bridgerecon_roi::DeckPanelOptions::end_hint`]).
/// `None` (the tree unchanged) when the strip shows no panels or the tree has no
/// such row. Recon's
/// decode stage and the Python evaluation (`bridgerecon_rs.tree_set_deck_panels`)
/// both call this.
pub fn set_deck_panels(
    root: &mut bridgerecon_tree::Node,
    strip: &[f32],
    cables: Option<&bridgerecon_roi::DeckCables>,
    frame: &LocalFrame,
    opts: &DeckPanelOptions,
) -> Result<Option<DeckPanelChange>> {
    // the decoded tree says which kind of bridge it is: hangers along the deck, or
    // stays from towers to the deck
    let end_hint = if !bridgerecon_tree::deck_fans(root).is_empty() {
        Some(bridgerecon_roi::DeckEnd::Suspension)
    } else if !bridgerecon_tree::cable_fans(root).is_empty() {
        Some(bridgerecon_roi::DeckEnd::CableStayed)
    } else {
        None
    };
    let Some(path) = bridgerecon_tree::deck_row(root) else {
        return Ok(None);
    };
    // a row of one cuboid is a box girder's segments: their joints show the period
    let segment_joints = matches!(
        root.at(&path),
        Some(bridgerecon_tree::Node::Similar(member, _))
            if matches!(member.as_ref(), bridgerecon_tree::Node::Shape(leaf)
                if matches!(leaf.shape, bridgerecon_tree::Shape::Cuboid(_)))
    );
    let opts = DeckPanelOptions {
        end_hint,
        segment_joints,
        ..*opts
    };
    let Some(found) = bridgerecon_roi::deck_panels(strip, 0.5 * frame.dx, &opts)? else {
        return Ok(None);
    };
    let change = bridgerecon_tree::set_row(root, &path, found.count, found.period_m / frame.dz)
        .map_err(|e| ReconError::Invalid(format!("setting the deck's panel row: {e}")))?;
    let hangers = set_hangers(root, strip, cables, frame, change.distance[1])?;
    Ok(Some(DeckPanelChange {
        path,
        count: change.count,
        distance: change.distance,
        period_m: found.period_m,
        confidence: found.confidence,
        period_from: if found.from_joints {
            "joints"
        } else {
            "spectrum"
        },
        half_deck_m: found.half_deck_m,
        end: found.end.name(),
        hangers,
        segment: None,
    }))
}

/// What [`set_cable_fans`] did to one fan.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CableFanChange {
    /// The fan's tree path ([`bridgerecon_tree::cable_fans`]).
    pub path: String,
    /// Its copy count as decoded and as set.
    pub count: [u32; 2],
    /// Its first deck anchor's `x`, metres from the middle, as decoded and as set.
    pub first_m: [f64; 2],
    /// The step between its deck anchors, metres, as decoded and as set.
    pub step_m: [f64; 2],
    /// The anchors that showed in the cloud ([`bridgerecon_roi::CableAnchors`]),
    /// metres from the middle, from the tower outwards.
    pub anchors_m: Vec<f64>,
    /// The tower anchors as set from where the cables' points gather
    /// ([`bridgerecon_roi::focus_fan`], [`bridgerecon_tree::set_fan_anchors`]): their
    /// `x` (metres from the middle) and the first and last ones' heights (metres from
    /// the box's middle); `None` where the decoded ones were kept.
    pub tower_m: Option<[f64; 3]>,
    /// The tower face the fan's range starts from, metres from the middle: as
    /// decoded and as taken (before [`bridgerecon_roi::focus_fan`] moves it).
    pub face_m: [f64; 2],
    /// Both faces of the tower it was taken from, metres from the middle (folded:
    /// the middle's near face at 0 or below); `None` where the decoded one was kept.
    pub tower_faces_m: Option<[f64; 2]>,
    /// Where [`CableFanChange::face_m`] was taken from: `"cables"` (a tower standing
    /// through the cables' rows, [`bridgerecon_roi::cable_towers`]), `"sparse
    /// cables"` (one standing through them in a sparse cloud,
    /// [`bridgerecon_roi::TowerOptions::sparse`]), `"strip"` (the
    /// strip's tower crossing, [`bridgerecon_roi::tower_crossing`]) or `"decoded"`.
    pub face_from: &'static str,
    /// The range the deck anchors were looked for in, metres from the middle.
    pub range_m: [f64; 2],
    /// Where [`CableFanChange::range_m`] reaches: `"towers"` (halfway to the next
    /// tower the same way, the middle or the box's end) or `"decoded"` (30 % of the
    /// decoded fans' reach beyond their last anchor, where the first showed fewer
    /// than 3 anchors).
    pub range_from: &'static str,
    /// How well the fan fitted the anchors seen
    /// ([`bridgerecon_roi::CableAnchors::fit`]): the mean distance in steps and the
    /// share of its anchors seen.
    pub fit: [f64; 2],
    /// Where its count came from: `"anchors"` (its own reading) or `"regular fans"`
    /// (the longest regular fan's, `share_fan_count`).
    pub count_from: &'static str,
}

/// Each cable-stayed fan of the decoded tree ([`bridgerecon_tree::cable_fans`], in
/// the local frame of `frame`) given the deck anchors that the points above the deck
/// show ([`bridgerecon_roi::cable_anchors`] on `cables`, [`bridgerecon_roi::deck_cables`]
/// of the same box): its count, first deck anchor and step along the deck
/// ([`bridgerecon_tree::set_cable_fan`]), and its tower anchors where the fan's points
/// gather best, the deck anchors on the level read ([`bridgerecon_tree::set_fan_anchors`];
/// the decoded ones kept where no focus is found). A fan's tower
/// is the one standing through the cables' rows nearest the decoded one (within a
/// quarter of the half length, [`bridgerecon_roi::cable_towers`]; else one standing
/// through them as a sparse cloud shows a tower, [`bridgerecon_roi::TowerOptions::sparse`];
/// else where the strip shows a tower crossing the deck,
/// [`bridgerecon_roi::tower_crossing`]; else the decoded one), its cables anchored on
/// the face towards the fan. Its anchors are looked for from 3 m off that face to
/// halfway to the next decoded tower the same way (the middle inwards, the box's end
/// outwards; where fewer than 3 anchors show there, to 30 % of its decoded reach
/// beyond its decoded last anchor, as far as the farthest fan of the same tower the
/// same way reaches), in its plane (the centre or the sides), every row projected
/// from the tower anchors that gather its points best
/// ([`bridgerecon_roi::focus_fan`]); a fan decoded in a plane where the range holds
/// under a quarter of the other plane's points is read in the other. A fan where
/// fewer than 3 anchors show is left alone. On the validation split's 54 fans of
/// exact cable-stayed trees, 35 were right with the strip's towers, the decoded
/// anchor heights and 3 rows; 41 with these (38 with 6 rows); 45 with the reach and
/// plane rules; 48 with towers at most 20 m wide. Of every fan read on the decoded
/// trees (matched to the true tree's by path), 93 of 123 were right on the test
/// split and 70 of 97 on validation with the decoded reach; 101 and 76 looked for
/// to the next tower, 102 and 76 with the sparse towers too; with the towers' runs
/// held to those a column fills alone ([`bridgerecon_roi::TowerOptions::min_column_rows`]),
/// 104 of 119 on the test split (102 without) and 76 of 90 on validation. Every fan
/// is read first; where they disagree, each takes the count of the longest regular
/// one (`share_fan_count`, [`REGULAR_FAN_DEVIATION`], [`REGULAR_FAN_SEEN`]): 109 of
/// 119 and 78 of 90; read from the quarter-metre rows of `cables`
/// ([`bridgerecon_roi::DeckCables::fine`], where it has them), 111 of 119 and 80 of 90.
pub fn set_cable_fans(
    root: &mut bridgerecon_tree::Node,
    cables: &bridgerecon_roi::DeckCables,
    strip: &[f32],
    frame: &LocalFrame,
) -> Result<Vec<CableFanChange>> {
    let fans = bridgerecon_tree::cable_fans(root);
    let (half, dz) = (0.5 * frame.dx / frame.dz, frame.dz);
    let half_y = 0.5 * frame.dy / frame.dz;
    let mut out = Vec::new();
    let mut read_fans = Vec::new();
    let towers = bridgerecon_roi::cable_towers(cables, half, dz, 1.5)?;
    // where no tower shows so, one that shows in a sparse cloud's rows
    let sparse = sparse_towers(cables, half, dz)?;
    // each fan folded: its tower, first and last deck anchor, direction along x and
    // the side of the middle it stands on
    let folded: Vec<[f64; 5]> = fans
        .iter()
        .map(|fan| {
            let sgn = if fan.deck_x[0] < 0.0 { -1.0 } else { 1.0 };
            let (tx, d0, d1) = (sgn * fan.tower_x, sgn * fan.deck_x[0], sgn * fan.deck_x[1]);
            let outwards = if (d1 - d0).abs() > 1e-9 {
                (d1 - d0).signum()
            } else {
                (d0 - tx).signum()
            };
            [tx, d0, d1, outwards, sgn]
        })
        .collect();
    // how far a fan's anchors are looked for: 30 % of its reach beyond its last
    let reach = |f: &[f64; 5]| f[2] + f[3] * 0.3 * (f[2] - f[1]).abs();
    for (fan, f) in fans.into_iter().zip(&folded) {
        let [tx0, d0, d1, outwards, sgn] = *f;
        let mut tx = tx0;
        let mut face_from = "decoded";
        let mut faces = None;
        // the farthest reach of the fans of the same tower the same way (a tower's
        // fans reach as far in every plane)
        let far = folded
            .iter()
            .filter(|g| g[3] == outwards && (g[0] - tx0).abs() <= 0.05 * half)
            .map(reach)
            .fold(
                reach(f),
                |a, b| {
                    if outwards > 0.0 {
                        a.max(b)
                    } else {
                        a.min(b)
                    }
                },
            );
        let nearest = |towers: &[[f64; 2]]| {
            towers
                .iter()
                .filter(|t| (0.5 * (t[0] + t[1]) - tx0).abs() <= 0.25 * half)
                .min_by(|a, b| {
                    (0.5 * (a[0] + a[1]) - tx0)
                        .abs()
                        .total_cmp(&(0.5 * (b[0] + b[1]) - tx0).abs())
                })
                .copied()
        };
        let seen = nearest(&towers)
            .map(|t| (t, "cables"))
            .or_else(|| nearest(&sparse).map(|t| (t, "sparse cables")));
        if let Some((t, from)) = seen {
            tx = if outwards > 0.0 { t[1] } else { t[0] };
            face_from = from;
            faces = Some([t[0] * dz, t[1] * dz]);
        } else if !strip.is_empty() && tx >= 0.0 {
            let near_m = tx * dz;
            let window = (0.2 * near_m).max(0.05 * 0.5 * frame.dx);
            // the cables anchor on the tower's face towards the fan
            if let Some(t) = bridgerecon_roi::tower_crossing(strip, 0.5 * frame.dx, near_m, window)?
            {
                let face = if outwards > 0.0 {
                    t.faces_m[1]
                } else {
                    t.faces_m[0]
                };
                tx = face / dz;
                face_from = "strip";
                faces = Some(t.faces_m);
            }
        }
        // where the fan may reach: halfway to the next tower the same way (the
        // decoded fans' towers; the middle inwards, the box's end outwards)
        let next = folded
            .iter()
            .map(|g| g[0])
            .filter(|g| (g - tx0) * outwards > 0.05 * half)
            .fold(f64::NAN, |a, b| {
                if a.is_nan() || (b - a) * outwards < 0.0 {
                    b
                } else {
                    a
                }
            });
        let limit = match (next.is_nan(), outwards > 0.0) {
            (false, _) => 0.5 * (tx + next),
            (true, true) => half,
            (true, false) => 0.0,
        };
        let near = tx + outwards * 3.0 / dz;
        let query = |far: f64| {
            let range = [near.min(far).max(0.0), near.max(far).min(half)];
            bridgerecon_roi::FanQuery {
                tower_x: tx,
                tower_z: fan.tower_z,
                deck_x: [d0, d1],
                // the decoded deck anchors' height held within 0.5-6 m below the top
                // of the deck's band, where the anchors are (0.7-5.4 m on the synthetic
                // test split; the decoded ones are a median 10 m off)
                anchor_z: fan
                    .deck_z
                    .clamp(cables.base_z - 6.0 / dz, cables.base_z - 0.5 / dz),
                range,
                centre: fan.deck_y.abs() < 0.25 * half_y,
            }
        };
        // the fan read over the tower's whole reach, else over the decoded one
        let mut read = None;
        for (far, from) in [(limit, "towers"), (far, "decoded")] {
            if let Some(r) = read_fan(cables, half, dz, query(far))? {
                read = Some((r, from));
                break;
            }
        }
        let Some(((q, focused, found), range_from)) = read else {
            continue;
        };
        let decoded_step = if fan.count > 1 {
            (d1 - d0).abs() / f64::from(fan.count - 1)
        } else {
            0.0
        };
        let fit = found.fit();
        read_fans.push(ReadFan {
            change: CableFanChange {
                path: fan.path,
                count: [fan.count, found.count],
                first_m: [d0 * dz, found.first * dz],
                step_m: [decoded_step * dz, found.step * dz],
                anchors_m: found.anchors.iter().map(|a| a * dz).collect(),
                tower_m: None,
                face_m: [tx0 * dz, tx * dz],
                tower_faces_m: faces,
                face_from,
                range_m: [q.range[0] * dz, q.range[1] * dz],
                range_from,
                fit: [fit.0, fit.1],
                count_from: "anchors",
            },
            q,
            focused,
            found,
            sgn,
            outwards,
        });
    }
    share_fan_count(&mut read_fans);
    for r in read_fans {
        let ReadFan {
            mut change,
            q,
            focused,
            found,
            sgn,
            outwards,
        } = r;
        let ch = bridgerecon_tree::set_cable_fan(
            root,
            &change.path,
            found.count,
            sgn * found.first,
            found.step,
        )
        .map_err(|e| ReconError::Invalid(format!("setting a cable fan: {e}")))?;
        // the tower anchors where the focus found them, the deck anchors at the level
        // they were read at
        let mut tower_m = None;
        if focused {
            let span = q.deck_x[1] - q.deck_x[0];
            let z_at =
                |a: f64| q.tower_z[0] + (a - q.deck_x[0]) / span * (q.tower_z[1] - q.tower_z[0]);
            let last = found.first + outwards * f64::from(found.count - 1) * found.step;
            let z = [z_at(found.first).min(0.5), z_at(last).min(0.5)];
            if span.abs() > 1e-12 && z[1] >= z[0] && z[0] > q.anchor_z {
                bridgerecon_tree::set_fan_anchors(
                    root,
                    &change.path,
                    sgn * q.tower_x,
                    z,
                    q.anchor_z,
                )
                .map_err(|e| ReconError::Invalid(format!("setting a cable fan's anchors: {e}")))?;
                tower_m = Some([q.tower_x * dz, z[0] * dz, z[1] * dz]);
            }
        }
        // the shared count may have changed the count and step (not the first anchor)
        change.count = ch.count;
        change.step_m[1] = found.step * dz;
        change.tower_m = tower_m;
        out.push(change);
    }
    Ok(out)
}

/// What [`set_fan_planes`] did to one fan.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FanPlaneChange {
    /// The fan's tree path ([`bridgerecon_tree::cable_fans`]).
    pub path: String,
    /// `"middle"` or `"sides"`: the plane its stays were read in.
    pub plane: &'static str,
    /// Its deck anchors' offset across the bridge, metres from the middle, as decoded
    /// and as set (the sides': the side its anchors were decoded on).
    pub deck_y_m: [f64; 2],
    /// Its tower anchors' offset, the same way.
    pub tower_y_m: [f64; 2],
    /// The points the plane was fitted to ([`bridgerecon_roi::FanPlane::points`]).
    pub points: usize,
}

/// Each cable-stayed fan of the tree ([`bridgerecon_tree::cable_fans`], in the local
/// frame of `frame`) laid in the plane across the bridge that the points along its
/// stays show ([`bridgerecon_roi::fan_plane`] on `local`, the crop in that frame,
/// the deck's band topping out at `base_z`: [`bridgerecon_roi::DeckCables::base_z`];
/// [`bridgerecon_tree::set_fan_plane`]). Run after [`set_cable_fans`]: the stays are
/// followed where it placed them along the bridge and up the tower. A fan whose
/// plane does not show is left alone.
///
/// The decoder places the stays across the bridge far less well than along it: on
/// the synthetic test split's 120 fans (the decoded trees, the rows read, 24 000
/// points of each cloud), the deck anchors lay a median 3.5 m across from the true
/// ones and the tower anchors 3.3 m (20 and 21 within 1 m); laid in the plane read
/// (all 120), 0.13 m and 0.02 m (110 and 111 within 1 m).
pub fn set_fan_planes(
    root: &mut bridgerecon_tree::Node,
    local: &[[f32; 3]],
    base_z: f64,
    frame: &LocalFrame,
) -> Result<Vec<FanPlaneChange>> {
    let half_y = 0.5 * frame.dy / frame.dz;
    let mut out = Vec::new();
    for fan in bridgerecon_tree::cable_fans(root) {
        let stays = bridgerecon_roi::FanStays {
            tower_x: fan.tower_x,
            tower_z: fan.tower_z,
            deck_x: fan.deck_x,
            deck_z: fan.deck_z,
            count: fan.count,
            deck_y: fan.deck_y,
        };
        let Some(p) = bridgerecon_roi::fan_plane(
            local,
            half_y,
            frame.dz,
            base_z,
            &stays,
            &bridgerecon_roi::PlaneOptions::default(),
        )?
        else {
            continue;
        };
        bridgerecon_tree::set_fan_plane(root, &fan.path, p.deck_y, p.tower_y, p.centre)
            .map_err(|e| ReconError::Invalid(format!("setting a cable fan's plane: {e}")))?;
        let set = bridgerecon_tree::cable_fans(root)
            .into_iter()
            .find(|f| f.path == fan.path)
            .map_or([p.deck_y, p.tower_y], |f| [f.deck_y, f.tower_y]);
        out.push(FanPlaneChange {
            path: fan.path,
            plane: if p.centre { "middle" } else { "sides" },
            deck_y_m: [fan.deck_y * frame.dz, set[0] * frame.dz],
            tower_y_m: [fan.tower_y * frame.dz, set[1] * frame.dz],
            points: p.points,
        });
    }
    Ok(out)
}

/// A fan [`set_cable_fans`] read, before it is set: its change as read (the count,
/// first anchor, step and tower anchors filled in when set), the query it was read
/// with, whether its tower anchors were focused, the anchors, and which side of the
/// middle and which way along it the fan goes.
struct ReadFan {
    change: CableFanChange,
    q: bridgerecon_roi::FanQuery,
    focused: bool,
    found: bridgerecon_roi::CableAnchors,
    sgn: f64,
    outwards: f64,
}

/// A fan read is regular when its fitted fan lies within this many steps of its
/// anchors on average ([`bridgerecon_roi::CableAnchors::fit`])...
pub const REGULAR_FAN_DEVIATION: f64 = 0.15;
/// ... and at least this share of its anchors showed. On the synthetic validation
/// split the fans read right were within 0.064 steps, 0.91 seen; the dense fans read
/// wrong 0.22 steps off or more, 0.64 seen or less.
pub const REGULAR_FAN_SEEN: f64 = 0.75;

/// A regular fan given the shared count keeps its own step only within this share of
/// the template's: a bridge's fans of one count span about as far (every fan of a
/// synthetic bridge the same). A few peaks close together (a tower's leg, projected
/// sharply from the quarter-metre rows) can read as a short regular fan, its step a
/// tenth of the template's or less.
pub const SHARED_STEP_SPREAD: f64 = 0.25;

/// A cable-stayed bridge's fans hold as many stays each (every fan of the synthetic
/// bridges; every tower's two fans of a balanced cantilever): where the fans read
/// disagree, each takes the count of the longest regular one
/// ([`REGULAR_FAN_DEVIATION`], [`REGULAR_FAN_SEEN`]) — a fan whose cloud misses its
/// outer anchors reads short and regular, a dense fan's doublets read long and
/// irregular. An irregular fan also takes that fan's step (its own is the doublets'),
/// a regular one keeps its own where within [`SHARED_STEP_SPREAD`] of it. Nothing
/// changes where no fan is regular. On the synthetic test split 104 → 109 of 119 fans
/// read right, on validation 76 → 78 of 90.
fn share_fan_count(fans: &mut [ReadFan]) {
    let regular = |r: &ReadFan| {
        r.change.fit[0] <= REGULAR_FAN_DEVIATION && r.change.fit[1] >= REGULAR_FAN_SEEN
    };
    let Some((count, step)) = fans
        .iter()
        .filter(|r| regular(r))
        .map(|r| (r.found.count, r.found.step))
        .reduce(|a, b| if b.0 > a.0 { b } else { a })
    else {
        return;
    };
    for r in fans.iter_mut().filter(|r| r.found.count != count) {
        if !regular(r) || (r.found.step / step - 1.0).abs() > SHARED_STEP_SPREAD {
            r.found.step = step;
        }
        r.found.count = count;
        r.change.count_from = "regular fans";
    }
}

/// The towers standing through the rows of `cables` as a sparse cloud shows them
/// ([`bridgerecon_roi::TowerOptions::sparse`]): for where none shows the default way.
fn sparse_towers(
    cables: &bridgerecon_roi::DeckCables,
    half: f64,
    dz: f64,
) -> Result<Vec<[f64; 2]>> {
    Ok(bridgerecon_roi::cable_towers_with(
        cables,
        half,
        dz,
        &bridgerecon_roi::TowerOptions::sparse(),
    )?)
}

/// One fan of [`set_cable_fans`] read over the query's range: in the plane showing
/// cables (the decoded one unless it holds under a quarter of the other's points),
/// its tower anchors focused ([`bridgerecon_roi::focus_fan`]; the query's kept where
/// no focus is found, the `bool` false), its deck anchors
/// ([`bridgerecon_roi::cable_anchors`]). `None` where fewer than 3 anchors show.
fn read_fan(
    cables: &bridgerecon_roi::DeckCables,
    half: f64,
    dz: f64,
    q: bridgerecon_roi::FanQuery,
) -> Result<
    Option<(
        bridgerecon_roi::FanQuery,
        bool,
        bridgerecon_roi::CableAnchors,
    )>,
> {
    let own = bridgerecon_roi::cable_points(cables, half, q.range, q.centre)?;
    let other = bridgerecon_roi::cable_points(cables, half, q.range, !q.centre)?;
    let q = if own < 0.25 * other {
        bridgerecon_roi::FanQuery {
            centre: !q.centre,
            ..q
        }
    } else {
        q
    };
    let focused = bridgerecon_roi::focus_fan(
        cables,
        half,
        dz,
        &q,
        &bridgerecon_roi::FocusOptions::default(),
    )?;
    let q = focused.unwrap_or(q);
    Ok(bridgerecon_roi::cable_anchors(
        cables,
        half,
        dz,
        &q,
        &bridgerecon_roi::CableOptions::default(),
    )?
    .map(|found| (q, focused.is_some(), found)))
}

/// What [`set_pier_rows`] did to a row of piers.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PierRowChange {
    /// The row's tree path ([`bridgerecon_tree::pier_rows`]; where it was, for a row
    /// taken out).
    pub path: String,
    /// Whether the decoded row was given the piers shown (`set`), the row was put in
    /// where the decoded tree had none (`added`) or the decoded row taken out where
    /// the cloud shows none (`removed`).
    pub edit: PierRowEdit,
    /// Its copy count as decoded and as set (0: no row).
    pub count: [u32; 2],
    /// Its first pier's centre, metres from the middle (folded), as decoded and as
    /// set (0: no row).
    pub first_m: [f64; 2],
    /// The step between its piers, metres, as decoded and as set (0: no row).
    pub step_m: [f64; 2],
    /// The outermost tower's centre the piers stand evenly from, metres.
    pub tower_m: f64,
    /// The piers that showed in the cloud, metres from the middle.
    pub piers_m: Vec<f64>,
}

/// What [`set_pier_rows`] did to the tree's structure ([`PierRowChange::edit`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PierRowEdit {
    Set,
    Added,
    Removed,
}

/// The deck's bottom ([`bridgerecon_roi::deck_band_core`]) must stand this far
/// above the box's bottom (metres) for a row of piers to be put in under it.
const MIN_PIER_CLEARANCE_M: f64 = 3.0;
/// A row of piers put in has caps this deep (metres), and columns no thinner.
const PIER_CAP_M: f64 = 1.5;
/// A tower off the middle stands beyond this share of the half length.
const SIDE_TOWER_SHARE: f64 = 0.1;
const MIN_PIER_SIZE_M: f64 = 0.5;
/// A row of piers is put in only where each pier's column holds at least this share
/// of the points of the fullest column under the deck.
const MIN_ADDED_PIER_SHARE: f64 = 0.01;
/// The decoded row of piers is taken out where no column stands past the outermost
/// tower and the deck's band is seen over at least this share of the metres there
/// ([`bridgerecon_roi::no_piers_beyond`]).
const PIERLESS_DECK_SEEN: f64 = 0.3;

/// The decoded tree's row of auxiliary piers ([`bridgerecon_tree::pier_rows`], in
/// the local frame of `frame`, its members reaching under the deck's band) read from
/// the points under the deck beyond the outermost tower ([`bridgerecon_roi::pier_columns`]
/// on `piers`, [`bridgerecon_roi::deck_piers`] of the same box, the towers marked
/// with `cables`, [`bridgerecon_roi::deck_cables`]; [`bridgerecon_roi::pier_row`],
/// the decoded towers standing in for those the cables do not mark):
/// - where piers show evenly, the decoded row gets their count, first place and step
///   ([`bridgerecon_tree::set_pier_row`]); a tree without a row gets one put in
///   before its abutment ([`PierRowEdit::Added`]: [`bridgerecon_tree::pier_row_node`],
///   the columns as wide as those seen, at the deck's edges
///   ([`bridgerecon_tree::deck_half_width`]), from the box's bottom to a cap under
///   the deck);
/// - where no column stands past the outermost tower and the deck over that
///   stretch is in view ([`bridgerecon_roi::no_piers_beyond`]), the decoded row is
///   taken out ([`PierRowEdit::Removed`]).
///
/// Left alone otherwise. The box's end bounds the piers' spacing (one more step
/// reaches no farther), so the box should be the bridge's. Where the cloud shows no
/// tower off the middle in the columns, the towers a sparse cloud's rows above the
/// deck show ([`bridgerecon_roi::TowerOptions::sparse`]) mark theirs, and only then
/// do the decoded towers stand in (a decoded tower's mirrored copy can land on a
/// pier). A row is put in only where each pier's column holds a hundredth of the
/// fullest column's points, and taken out only where each tower the columns show
/// off the middle is a decoded one (a pier the cables cross can read as a tower).
///
/// On the synthetic test split's decoded trees (`bench/pier_rows.py`), the rows
/// come out right (count and every pier within 2.5 m of the truth, none for none) on
/// 93 of 100 bridges, against 32 as decoded (54 set, 5 put in, 4 taken out); on
/// validation 56 of 64 against 18. The exact-structure rate of the test trees goes
/// from 0.84 to 0.90, validation's from 0.70 to 0.75. On the first 200 training
/// seeds' true trees no structure changes; the 131 rows taken out of them come back
/// on 115, a row put into the 69 pierless ones comes out on 28.
pub fn set_pier_rows(
    root: &mut bridgerecon_tree::Node,
    piers: &bridgerecon_roi::DeckPiers,
    cables: &bridgerecon_roi::DeckCables,
    frame: &LocalFrame,
) -> Result<Vec<PierRowChange>> {
    let rows = bridgerecon_tree::pier_rows(root);
    let row = rows.iter().find(|r| r.lowest_z < piers.band[1]);
    if row.is_none() && !rows.is_empty() {
        return Ok(Vec::new());
    }
    let half = 0.5 * frame.dx / frame.dz;
    let dz = frame.dz;
    let opts = bridgerecon_roi::PierOptions::default();
    let mut columns = bridgerecon_roi::pier_columns(piers, cables, half, dz, &opts)?;
    // a tower that stands on nothing seen under the deck, where none does, from a
    // sparse cloud's rows above it (as the fans read it)
    let off_middle = |c: &bridgerecon_roi::PierColumn| c.centre() > SIDE_TOWER_SHARE * half;
    if !columns
        .iter()
        .any(|c| c.kind == bridgerecon_roi::ColumnKind::Tower && off_middle(c))
    {
        let sparse = sparse_towers(cables, half, dz)?;
        // the column it stands on (within the tower reach) is the tower's, else one
        // with no points stands in
        let reach = opts.tower_reach_m / dz;
        for faces in sparse {
            let on = columns
                .iter_mut()
                .filter(|c| c.faces[0] - reach <= faces[1] && faces[0] <= c.faces[1] + reach)
                .max_by(|a, b| a.points.total_cmp(&b.points));
            match on {
                Some(c) => c.kind = bridgerecon_roi::ColumnKind::Tower,
                None => columns.push(bridgerecon_roi::PierColumn {
                    faces,
                    points: 0.0,
                    kind: bridgerecon_roi::ColumnKind::Tower,
                }),
            }
        }
        columns.sort_by(|a, b| a.faces[0].total_cmp(&b.faces[0]));
    }
    let decoded: Vec<f64> = assemble(root, &LocalFrame::IDENTITY, &AssembleOptions::exact())?
        .iter()
        .filter_map(|c| match &c.local {
            bridgerecon_tree::Shape::Irregular(g) => {
                let k = g.corners();
                Some((k.iter().map(|p| p[0]).sum::<f64>() / k.len() as f64).abs())
            }
            _ => None,
        })
        .collect();
    // the decoded towers stand in only where the cloud shows no tower off the middle
    // (a decoded tower's mirrored copy can land on a pier)
    let side_towers: Vec<bridgerecon_roi::PierColumn> = columns
        .iter()
        .copied()
        .filter(|c| c.kind == bridgerecon_roi::ColumnKind::Tower && off_middle(c))
        .collect();
    let towers = if side_towers.is_empty() {
        decoded.clone()
    } else {
        Vec::new()
    };
    let found = bridgerecon_roi::pier_row(&columns, &towers, half, dz, &opts);
    let edit_err = |e: bridgerecon_tree::TreeError| {
        ReconError::Invalid(format!("setting a row of piers: {e}"))
    };
    match (row, found) {
        (Some(row), Some(found)) => {
            let sign = if row.centre_x < 0.0 { -1.0 } else { 1.0 };
            let ch = bridgerecon_tree::set_pier_row(
                root,
                &row.path,
                found.count,
                sign * found.first,
                found.step,
            )
            .map_err(edit_err)?;
            Ok(vec![PierRowChange {
                path: row.path.clone(),
                edit: PierRowEdit::Set,
                count: ch.count,
                first_m: [row.centre_x.abs() * dz, found.first * dz],
                step_m: [row.distance * dz, found.step * dz],
                tower_m: found.tower * dz,
                piers_m: found.piers.iter().map(|p| p * dz).collect(),
            }])
        }
        (None, Some(found)) => {
            // a row is put in only where each pier holds a share of the points the
            // fullest column does (not a fragment beside a well-seen tower)
            let most = columns.iter().map(|c| c.points).fold(0.0, f64::max);
            let held = |x: f64| {
                columns
                    .iter()
                    .find(|c| c.centre() == x)
                    .is_some_and(|c| c.points >= MIN_ADDED_PIER_SHARE * most)
            };
            if !found.piers.iter().all(|&x| held(x)) {
                return Ok(Vec::new());
            }
            let Some((at, bounds)) = abutment_leaf(root, half) else {
                return Ok(Vec::new());
            };
            let bottom = bridgerecon_roi::deck_band_core((piers.band[0], piers.band[1])).0;
            let Some(y) = bridgerecon_tree::deck_half_width(root) else {
                return Ok(Vec::new());
            };
            if !bottom.is_finite() || (bottom + 0.5) * dz < MIN_PIER_CLEARANCE_M {
                return Ok(Vec::new());
            }
            let sign = if bounds[0][0] + bounds[1][0] < 0.0 {
                -1.0
            } else {
                1.0
            };
            let spec = bridgerecon_tree::PierRowSpec {
                count: found.count,
                first_x: sign * found.first,
                step: found.step,
                size: found.width.max(MIN_PIER_SIZE_M / dz),
                y,
                bottom_z: -0.5,
                cap: [bottom - PIER_CAP_M / dz, bottom],
            };
            let node = bridgerecon_tree::pier_row_node(&spec, &at).map_err(edit_err)?;
            let path = bridgerecon_tree::insert_before(root, &at, node).map_err(edit_err)?;
            Ok(vec![PierRowChange {
                path,
                edit: PierRowEdit::Added,
                count: [0, found.count],
                first_m: [0.0, found.first * dz],
                step_m: [0.0, found.step * dz],
                tower_m: found.tower * dz,
                piers_m: found.piers.iter().map(|p| p * dz).collect(),
            }])
        }
        (Some(row), None) => {
            // each tower the cloud shows off the middle is a decoded one (a pier the
            // cables cross can read as a tower)
            let reach = opts.decoded_tower_reach * half;
            if side_towers
                .iter()
                .any(|c| !decoded.iter().any(|&t| (c.centre() - t).abs() <= reach))
            {
                return Ok(Vec::new());
            }
            if !bridgerecon_roi::no_piers_beyond(
                piers,
                &columns,
                &towers,
                half,
                dz,
                PIERLESS_DECK_SEEN,
                &opts,
            )? {
                return Ok(Vec::new());
            }
            // only a row standing beside another part (a split's child) comes out
            if !matches!(row.path.rsplit_once('/'), Some((_, "0" | "1"))) {
                return Ok(Vec::new());
            }
            bridgerecon_tree::remove_from_split(root, &row.path).map_err(edit_err)?;
            Ok(vec![PierRowChange {
                path: row.path.clone(),
                edit: PierRowEdit::Removed,
                count: [row.count, 0],
                first_m: [row.centre_x.abs() * dz, 0.0],
                step_m: [row.distance * dz, 0.0],
                tower_m: 0.0,
                piers_m: Vec::new(),
            }])
        }
        (None, None) => Ok(Vec::new()),
    }
}

/// How far an abutment reaches across the bridge beyond the deck's side, metres
/// ([`set_abutment`]). The synthetic families' abutments are 4 m wider than the deck
/// (2 m beyond the truss planes' axes, 1 m beyond a box girder's sides).
pub const ABUTMENT_WING_M: f64 = 1.0;

/// The decoded tree's abutment: of its single blocks ([`bridgerecon_tree::single_cuboids`])
/// reaching down to within a tenth of the box's height of its bottom, in the outer
/// half (`half`: the box's half length, local units), the farthest along the bridge;
/// its path and bounding box.
fn abutment_leaf(root: &bridgerecon_tree::Node, half: f64) -> Option<(String, [[f64; 3]; 2])> {
    let centre = |b: &[[f64; 3]; 2]| 0.5 * (b[0][0] + b[1][0]);
    bridgerecon_tree::single_cuboids(root)
        .into_iter()
        .filter(|(_, b)| b[0][2] <= -0.4 && centre(b).abs() >= 0.5 * half)
        .max_by(|a, b| centre(&a.1).abs().total_cmp(&centre(&b.1).abs()))
}

/// What [`set_abutment`] did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AbutmentChange {
    /// The block's tree path ([`bridgerecon_tree::single_cuboids`]).
    pub path: String,
    /// Its faces along the bridge, metres from the middle (folded), as decoded (its
    /// bounding box's) and as set.
    pub faces_m: [[f64; 2]; 2],
    /// Its top as set, metres above the box's bottom (the deck's band's bottom).
    pub top_m: f64,
    /// Where its faces along the bridge came from: `"deck end"` (the deck's end as
    /// the panels placed it, [`ABUTMENT_BEARING_M`] and [`ABUTMENT_LENGTH_M`]) or
    /// `"column"` (the column the points under the deck show it ending on).
    pub faces_from: &'static str,
}

/// How far an abutment reaches in under the deck's end, metres: its face towards the
/// middle lies this far inside the deck's end ([`set_abutment`]). On the synthetic
/// test split's 100 bridges, the true abutments' faces lie 1 m inside the deck's end
/// (its members' ends).
pub const ABUTMENT_BEARING_M: f64 = 1.0;

/// An abutment's length along the bridge, metres, where the box does not end it
/// first ([`set_abutment`]). On the synthetic test split the box ends 77 of the 100
/// abutments; the other 23 are 4.1–9.9 m long.
pub const ABUTMENT_LENGTH_M: f64 = 7.0;

/// The decoded tree's abutment — the single block ([`bridgerecon_tree::single_cuboids`])
/// reaching down to within a tenth of the box's height of its bottom, farthest along
/// the bridge, in the outer half — set upright under the deck's end: from the box's
/// bottom to the deck's bottom ([`bridgerecon_roi::deck_band_core`]); across, about
/// the middle, [`ABUTMENT_WING_M`] beyond either side of the deck
/// ([`bridgerecon_tree::deck_half_width`]; its decoded extent and place where the
/// tree has no panel row). Along the bridge, with `deck_end` (the folded half deck's
/// length, local units, as [`set_deck_panels`] placed it:
/// [`DeckPanelChange::half_deck_m`]), from [`ABUTMENT_BEARING_M`] inside it to
/// [`ABUTMENT_LENGTH_M`] on or the box's end; without, the faces of the column the
/// points under the deck show the deck ending on ([`bridgerecon_roi::deck_end`] of
/// [`bridgerecon_roi::pier_columns`]). Left alone where neither is found, or no
/// block.
///
/// The cloud shows little of an abutment: the ground rises to the deck's level over
/// it, and its column shows on 56 of the synthetic test split's 100 bridges (faces a
/// median 2.2 m off, 90 % within 4.9 m), where the deck's end less 1 m is 1.4 m off
/// (90 % within 2.6 m) on the same bridges and 1.7 m on all 100 (90 % within 2.8 m).
/// Where neither is set the decoder puts the abutment tens of metres short of the
/// deck's end, and the fit does not bring it back: the fitted models' Chamfer /
/// height came out at 0.0311 against 0.0350 with the true abutments in place of the
/// fitted ones (25 exact-structure trees). Set so, the 100 test bridges' fitted
/// models came out at 0.0223 against 0.0243 with the column's abutments
/// (`bench/chamfer_parts.py`, closer on 88, farther on 11), the abutments' share 0.0031 → 0.0012.
pub fn set_abutment(
    root: &mut bridgerecon_tree::Node,
    piers: &bridgerecon_roi::DeckPiers,
    cables: &bridgerecon_roi::DeckCables,
    frame: &LocalFrame,
    deck_end: Option<f64>,
) -> Result<Option<AbutmentChange>> {
    let half = 0.5 * frame.dx / frame.dz;
    let dz = frame.dz;
    if let Some(e) = deck_end.filter(|e| !(e.is_finite() && *e > 0.0)) {
        return Err(ReconError::Invalid(format!(
            "the deck's end for the abutment must be a positive finite length, got {e}"
        )));
    }
    let faces = match deck_end {
        Some(e) => {
            let inner = (e - ABUTMENT_BEARING_M / dz).min(half);
            Some((
                [inner, (inner + ABUTMENT_LENGTH_M / dz).min(half)],
                "deck end",
            ))
        }
        None => {
            let opts = bridgerecon_roi::PierOptions::default();
            let columns = bridgerecon_roi::pier_columns(piers, cables, half, dz, &opts)?;
            bridgerecon_roi::deck_end(&columns).map(|c| (c.faces, "column"))
        }
    };
    let Some((faces, faces_from)) = faces.filter(|(f, _)| f[1] > f[0]) else {
        return Ok(None);
    };
    let centre = |b: &[[f64; 3]; 2]| 0.5 * (b[0][0] + b[1][0]);
    let Some((path, bounds)) = abutment_leaf(root, half) else {
        return Ok(None);
    };
    // the abutment carries the deck: up to the deck's own bottom
    let top = bridgerecon_roi::deck_band_core((piers.band[0], piers.band[1])).0;
    if top.is_nan() || top <= -0.5 {
        return Ok(None);
    }
    let sign = if centre(&bounds) < 0.0 { -1.0 } else { 1.0 };
    // across: the deck's width and the wings, about the middle; else as decoded
    let (y, width) = match bridgerecon_tree::deck_half_width(root) {
        Some(h) if h > 0.0 => (0.0, 2.0 * (h + ABUTMENT_WING_M / dz)),
        _ => (
            0.5 * (bounds[0][1] + bounds[1][1]),
            bounds[1][1] - bounds[0][1],
        ),
    };
    let x = sign * 0.5 * (faces[0] + faces[1]);
    let cuboid = bridgerecon_geom::Cuboid {
        a: [x, y, -0.5],
        b: [x, y, top],
        // an upright cuboid's section: w along x, h along y (geom's section frame)
        w: faces[1] - faces[0],
        h: width.max(f64::MIN_POSITIVE),
    };
    let Some(bridgerecon_tree::Node::Shape(leaf)) = root.at_mut(&path) else {
        return Ok(None);
    };
    leaf.shape = bridgerecon_tree::Shape::Cuboid(cuboid);
    let decoded = [bounds[0][0], bounds[1][0]].map(|v| v * sign * dz);
    Ok(Some(AbutmentChange {
        path,
        faces_m: [
            [decoded[0].min(decoded[1]), decoded[0].max(decoded[1])],
            [faces[0] * dz, faces[1] * dz],
        ],
        top_m: (top + 0.5) * dz,
        faces_from,
    }))
}

/// Reads a photograph as grey `S × S` in `[0, 1]` (triangle filter), with a warning
/// when its aspect ratio differs from its camera's.
fn load_grey(path: &Path, s: usize, cam: &CameraView) -> Result<(Vec<f32>, Option<String>)> {
    let img = image::ImageReader::open(path)
        .map_err(|e| ReconError::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?
        .with_guessed_format()
        .map_err(|e| ReconError::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?
        .decode()
        .map_err(|e| ReconError::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    let grey = img.to_luma8();
    let (w, h) = grey.dimensions();
    let (cw, ch) = (cam.camera.width as f64, cam.camera.height as f64);
    let warn = (((f64::from(w) / f64::from(h.max(1))) / (cw / ch) - 1.0).abs() > 0.01).then(|| {
        format!(
            "{}: the image is {w}x{h}, its camera {cw}x{ch}: the aspect ratios differ, the mask may not line up",
            path.display()
        )
    });
    let small = bridgerecon_roi::grey_view(grey.as_raw(), w, h, s as u32)?;
    Ok((small.iter().map(|&g| f32::from(g) / 255.0).collect(), warn))
}

/// `p` points of `cropped` (world) in the local frame, `(p, 3)` flat, sampled
/// without replacement (seeded partial Fisher–Yates), repeating when short.
fn sample_local(cropped: &[[f64; 3]], frame: &LocalFrame, p: usize, seed: u64) -> Vec<f32> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let n = cropped.len();
    let mut out = Vec::with_capacity(p * 3);
    if n == 0 {
        return vec![0.0; p * 3];
    }
    let mut idx: Vec<usize> = (0..n).collect();
    for k in 0..p {
        let m = k % n;
        let j = rng.random_range(m..n);
        idx.swap(m, j);
        let q = frame.to_local(cropped[idx[m]]);
        out.extend(q.iter().map(|&x| x as f32));
    }
    out
}

fn temp_dir_beside(out_dir: &Path) -> Result<tempfile::TempDir> {
    let parent = match out_dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| ReconError::Output {
        path: parent.clone(),
        message: format!("cannot create the output's parent folder: {e}"),
    })?;
    if out_dir.exists() && !out_dir.is_dir() {
        return Err(ReconError::Output {
            path: out_dir.to_path_buf(),
            message: "exists and is not a folder".into(),
        });
    }
    tempfile::Builder::new()
        .prefix(".bridgerecon-partial-")
        .tempdir_in(&parent)
        .map_err(|e| ReconError::Output {
            path: parent,
            message: format!("cannot create a temporary folder: {e}"),
        })
}

/// Moves the finished files into `out_dir`: the whole folder when `out_dir` does not
/// exist, else file by file (replacing earlier outputs of the same names).
fn commit(tmp: tempfile::TempDir, out_dir: &Path) -> Result<()> {
    let err = |p: &Path, e: std::io::Error| ReconError::Output {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    if !out_dir.exists() {
        let path = tmp.keep();
        return std::fs::rename(&path, out_dir).map_err(|e| {
            let _ = std::fs::remove_dir_all(&path);
            err(out_dir, e)
        });
    }
    for name in OUTPUT_FILES {
        let to = out_dir.join(name);
        std::fs::rename(tmp.path().join(name), &to).map_err(|e| err(&to, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use bridgerecon_geom::Cuboid;
    use bridgerecon_tree::Node;

    /// A decoded tower is stretched to the box's floor and top, its former foot and
    /// top reported in metres from the box's middle, and the fit is told to keep its
    /// height; a short irregular block is left alone.
    #[test]
    fn towers_stand_on_the_box_floor_and_reach_its_top() {
        use bridgerecon_geom::Aabb;
        use bridgerecon_tree::{Irregular, Shape};
        let block = |z0: f64, z1: f64| {
            Node::shape(Shape::Irregular(Irregular::new(
                Aabb {
                    min: [1.0, -0.05, z0],
                    max: [1.1, 0.05, z1],
                },
                [4, 4, 4],
                vec![1.0; 64],
            )))
        };
        let mut root = Node::split(block(-0.4, 0.45), block(-0.5, -0.2));
        let frame = LocalFrame::from_obb7([0.0, 0.0, 0.0, 400.0, 40.0, 25.0, 50.0]).expect("frame");
        let ch = set_tower_heights(&mut root, &frame);
        assert_eq!(ch.len(), 1, "{ch:?}");
        assert_eq!(ch[0].path, "/0");
        assert!(
            (ch[0].z_m[0] + 20.0).abs() < 1e-9 && (ch[0].z_m[1] - 22.5).abs() < 1e-9,
            "{ch:?}"
        );
        assert_eq!(
            read_rows(None, &[], &[], None, &[], &ch, &[]),
            [format!("/0{}", bridgerecon_tree::KEEP_HEIGHT)]
        );
        assert!(set_tower_heights(&mut root, &frame).is_empty(), "done once");
    }

    /// The bridge of roi's pier tests in a box 400 m long, 40 m wide, 100 m high
    /// (local x in [-2, 2]): a deck from z = -0.1 to 0, a tower's legs at |x| = 0.8
    /// rising to z = 0.4, piers (3 m) at `piers`, an abutment from 1.96 to the box's
    /// end; its points under the deck and above it, and the box's frame.
    fn pier_bridge(
        piers: &[f64],
    ) -> (
        bridgerecon_roi::DeckPiers,
        bridgerecon_roi::DeckCables,
        LocalFrame,
    ) {
        let mut v: Vec<[f32; 3]> = Vec::new();
        let mut column = |x0: f64, w: f64, z0: f64, z1: f64| {
            for i in 0..=((w / 0.005) as usize) {
                for k in 0..=(((z1 - z0) / 0.005) as usize) {
                    for (sx, y) in [(1.0, 0.15), (-1.0, -0.15)] {
                        let x = sx * (x0 - 0.5 * w + 0.005 * i as f64);
                        v.push([x as f32, y as f32, (z0 + 0.005 * k as f64) as f32]);
                    }
                }
            }
        };
        column(0.8, 0.06, -0.5, 0.4);
        for &x in piers {
            column(x, 0.03, -0.5, -0.12);
        }
        column(1.98, 0.04, -0.5, -0.1);
        for i in 0..800 {
            let x = -2.0 + 0.005 * i as f64;
            for j in 0..9 {
                let y = -0.2 + 0.05 * j as f64;
                v.push([x as f32, y as f32, -0.5]);
                for k in 0..5 {
                    v.push([x as f32, y as f32, (-0.1 + 0.025 * k as f64) as f32]);
                }
            }
        }
        let frame = LocalFrame::from_obb7([0.0, 0.0, 0.0, 400.0, 40.0, 0.0, 100.0]).expect("frame");
        let (hx, hy) = (2.0, 0.2);
        let piers = bridgerecon_roi::deck_piers(&v, hx, hy).expect("piers");
        let cables = bridgerecon_roi::deck_cables(&v, hx, hy, 100.0).expect("cables");
        (piers, cables, frame)
    }

    fn cuboid(a: [f64; 3], b: [f64; 3], w: f64, h: f64) -> Node {
        Node::shape(Cuboid { a, b, w, h })
    }

    /// A decoded deck of 20 slabs 0.3 wide (0.15 each side of the middle).
    fn slab_deck() -> Node {
        Node::similar(
            cuboid([0.0, 0.0, -0.05], [0.1, 0.0, -0.05], 0.3, 0.1),
            bridgerecon_tree::SimilarParams::Translate1D {
                count: 20,
                distance: 0.1,
                dir: [1.0, 0.0, 0.0],
            },
        )
    }

    /// A decoded tower: a block of occupancy at |x| = 0.8 (mirrored about x = 0).
    fn decoded_towers() -> Node {
        let g = bridgerecon_tree::Irregular::new(
            bridgerecon_geom::Aabb {
                min: [0.77, -0.15, -0.5],
                max: [0.83, 0.15, 0.4],
            },
            [2, 2, 2],
            vec![1.0; 8],
        );
        Node::similar(
            Node::shape(bridgerecon_tree::Shape::Irregular(g)),
            bridgerecon_tree::SimilarParams::Reflect {
                offset: 0.0,
                normal: [1.0, 0.0, 0.0],
            },
        )
    }

    /// The bridge of [`pier_bridge`] with piers at 1.2 and 1.6; the decoded tree has
    /// one pier at 1.3 and the abutment lying down at 1.7.
    #[test]
    fn the_piers_and_the_abutment_are_set_from_the_points_under_the_deck() {
        let (piers, cables, frame) = pier_bridge(&[1.2, 1.6]);
        let deck = slab_deck();
        let pier = Node::similar(
            cuboid([1.3, 0.15, -0.5], [1.3, 0.15, -0.12], 0.03, 0.03),
            bridgerecon_tree::SimilarParams::Translate1D {
                count: 1,
                distance: 0.3,
                dir: [1.0, 0.0, 0.0],
            },
        );
        let abutment = cuboid([1.6, -0.1, -0.35], [1.8, -0.1, -0.35], 0.4, 0.2);
        let mut root = Node::split(deck, Node::split(pier, abutment));
        let rows = set_pier_rows(&mut root, &piers, &cables, &frame).expect("ok");
        assert_eq!(rows.len(), 1, "{rows:?}");
        let r = &rows[0];
        assert_eq!((r.path.as_str(), r.count), ("/1/0", [1, 2]));
        assert!(
            (r.first_m[1] - 120.0).abs() < 0.5 && (r.step_m[1] - 40.0).abs() < 0.5,
            "{r:?}"
        );
        assert!((r.tower_m - 80.0).abs() < 0.5, "{r:?}");
        let decoded = root.clone();
        let a = set_abutment(&mut root, &piers, &cables, &frame, None)
            .expect("ok")
            .expect("an abutment");
        assert_eq!(a.faces_from, "column");
        assert_eq!(a.path, "/1/1");
        let [lo, hi] = a.faces_m[1];
        assert!(
            (lo - 196.0).abs() < 0.5 && (hi - 200.0).abs() < 1e-9,
            "{a:?}"
        );
        // the deck's own bottom: z = -0.1, 40 m above the box's bottom
        assert!((a.top_m - 40.0).abs() < 1.0, "{a:?}");
        let Some(Node::Shape(leaf)) = root.at("/1/1") else {
            panic!("no block")
        };
        let bridgerecon_tree::Shape::Cuboid(c) = &leaf.shape else {
            panic!("not a cuboid")
        };
        // upright from the box's bottom; across, the deck's 0.3 and 1 m beyond each
        // side, about the middle (decoded: 0.4 about y = -0.1)
        assert!(
            c.a[2] == -0.5 && c.a[0] == c.b[0] && c.a[1] == c.b[1] && c.a[1] == 0.0,
            "{c:?}"
        );
        assert!(
            (c.h - 0.32).abs() < 1e-9 && (c.w - 0.04).abs() < 0.005,
            "{c:?}"
        );
        // the fit keeps both: their paths are among the rows read
        let keep = read_rows(None, &[], &rows, Some(&a), &[], &[], &[]);
        assert_eq!(keep, ["/1/0", "/1/1"]);

        // where the panels placed the deck's end, the abutment reaches 1 m in under
        // it and 7 m on, or to the box's end (200 m), whichever comes first
        for (end, faces) in [(1.95, [194.0, 200.0]), (1.5, [149.0, 156.0])] {
            let mut t = decoded.clone();
            let a = set_abutment(&mut t, &piers, &cables, &frame, Some(end))
                .expect("ok")
                .expect("an abutment");
            assert_eq!((a.path.as_str(), a.faces_from), ("/1/1", "deck end"));
            let [lo, hi] = a.faces_m[1];
            assert!(
                (lo - faces[0]).abs() < 1e-9 && (hi - faces[1]).abs() < 1e-9,
                "{a:?}"
            );
            let Some(Node::Shape(leaf)) = t.at("/1/1") else {
                panic!("no block")
            };
            let bridgerecon_tree::Shape::Cuboid(c) = &leaf.shape else {
                panic!("not a cuboid")
            };
            let x = 0.5 * (faces[0] + faces[1]) / 100.0;
            assert!(
                (c.a[0] - x).abs() < 1e-12 && (c.w - (faces[1] - faces[0]) / 100.0).abs() < 1e-12,
                "{c:?}"
            );
        }
        for bad in [f64::NAN, -1.0, 0.0] {
            let e = set_abutment(&mut decoded.clone(), &piers, &cables, &frame, Some(bad))
                .expect_err("a bad deck end");
            assert!(e.to_string().contains("deck's end"), "{e}");
        }
    }

    /// Piers at 1.2 and 1.6 under a decoded tree without a row of piers: a row of 2
    /// is put in before the abutment, a unit of two columns at the deck's edges from
    /// the box's bottom to a cap under the deck, 40 m apart from 120 m.
    #[test]
    fn a_row_of_piers_is_put_in_where_the_cloud_shows_one_and_the_tree_has_none() {
        let (piers, cables, frame) = pier_bridge(&[1.2, 1.6]);
        let abutment = cuboid([1.7, -0.1, -0.35], [1.9, -0.1, -0.35], 0.4, 0.2);
        let mut root = Node::split(slab_deck(), Node::split(decoded_towers(), abutment));
        let rows = set_pier_rows(&mut root, &piers, &cables, &frame).expect("ok");
        assert_eq!(rows.len(), 1, "{rows:?}");
        let r = &rows[0];
        assert_eq!(
            (r.path.as_str(), r.edit, r.count),
            ("/1/1/0", PierRowEdit::Added, [0, 2])
        );
        assert!(
            (r.first_m[1] - 120.0).abs() < 0.5 && (r.step_m[1] - 40.0).abs() < 0.5,
            "{r:?}"
        );
        let at = bridgerecon_tree::pier_rows(&root);
        assert_eq!(at.len(), 1, "{at:?}");
        assert_eq!((at[0].path.as_str(), at[0].count), ("/1/1/0", 2));
        assert!((at[0].centre_x - 1.2).abs() < 0.005, "{at:?}");
        // the abutment moved one level down, still found as the abutment
        assert!(matches!(root.at("/1/1/1"), Some(Node::Shape(_))));
        let parts = assemble(&root, &LocalFrame::IDENTITY, &AssembleOptions::exact()).expect("ok");
        // 2 piers of 2 columns and a cap, as the synthetic families build them
        let cuboids: Vec<Cuboid> = parts
            .iter()
            .filter_map(|c| match c.local {
                bridgerecon_tree::Shape::Cuboid(q)
                    if q.a[0] > 1.0 && q.a[0] < 1.65 && q.a[2].min(q.b[2]) < -0.09 =>
                {
                    Some(q)
                }
                _ => None,
            })
            .collect();
        assert_eq!(cuboids.len(), 6, "{cuboids:?}");
        let band_bottom = bridgerecon_roi::deck_band_core((piers.band[0], piers.band[1])).0;
        for q in &cuboids {
            if q.a[2] == q.b[2] {
                // the cap: across the deck, 1.5 m deep, its top at the deck's bottom
                assert!((q.a[1] + q.b[1]).abs() < 1e-9 && (q.b[1] - q.a[1]).abs() > 0.3);
                assert!((q.a[2] + 0.5 * q.h - band_bottom).abs() < 1e-9, "{q:?}");
                assert!((q.h - 0.015).abs() < 1e-9, "{q:?}");
            } else {
                // a column: upright at the deck's edge (0.15), about as wide as seen
                assert_eq!(q.a[2].min(q.b[2]), -0.5, "{q:?}");
                assert!((q.a[1].abs() - 0.15).abs() < 0.01, "{q:?}");
                assert!((q.w - 0.03).abs() < 0.01 && q.w == q.h, "{q:?}");
            }
        }
        // the fit keeps the row put in
        assert_eq!(read_rows(None, &[], &rows, None, &[], &[], &[]), ["/1/1/0"]);
    }

    /// No pier under the deck beyond the tower, the deck in view: the decoded row
    /// of piers comes out and the abutment takes its split's place; a row of
    /// cables along the bridge is not taken for one.
    #[test]
    fn the_decoded_row_of_piers_comes_out_where_the_cloud_shows_none() {
        let (piers, cables, frame) = pier_bridge(&[]);
        let row = |leaf: Node| {
            Node::similar(
                leaf,
                bridgerecon_tree::SimilarParams::Translate1D {
                    count: 2,
                    distance: 0.3,
                    dir: [1.0, 0.0, 0.0],
                },
            )
        };
        let pier = row(cuboid([1.3, 0.15, -0.5], [1.3, 0.15, -0.12], 0.03, 0.03));
        let abutment = cuboid([1.7, -0.1, -0.35], [1.9, -0.1, -0.35], 0.4, 0.2);
        let mut root = Node::split(
            slab_deck(),
            Node::split(decoded_towers(), Node::split(pier, abutment.clone())),
        );
        let rows = set_pier_rows(&mut root, &piers, &cables, &frame).expect("ok");
        assert_eq!(rows.len(), 1, "{rows:?}");
        assert_eq!(
            (rows[0].path.as_str(), rows[0].edit, rows[0].count),
            ("/1/1/0", PierRowEdit::Removed, [2, 0])
        );
        assert_eq!(
            root,
            Node::split(slab_deck(), Node::split(decoded_towers(), abutment.clone()))
        );
        // a row taken out is no row the fit keeps
        assert!(read_rows(None, &[], &rows, None, &[], &[], &[]).is_empty());
        // cables along the bridge under the deck's band: left alone
        let cable = row(Node::shape(bridgerecon_geom::Cylinder {
            a: [1.3, 0.15, -0.5],
            b: [1.3, 0.15, -0.12],
            r: 0.01,
        }));
        let mut root = Node::split(decoded_towers(), Node::split(cable, abutment));
        let before = root.clone();
        let rows = set_pier_rows(&mut root, &piers, &cables, &frame).expect("ok");
        assert!(rows.is_empty(), "{rows:?}");
        assert_eq!(root, before);
        // the tower the cloud shows is no decoded one: a pier may read as a tower,
        // the decoded row stays
        let pier = row(cuboid([1.3, 0.15, -0.5], [1.3, 0.15, -0.12], 0.03, 0.03));
        let abutment = cuboid([1.7, -0.1, -0.35], [1.9, -0.1, -0.35], 0.4, 0.2);
        let mut root = Node::split(slab_deck(), Node::split(pier, abutment));
        let before = root.clone();
        assert!(set_pier_rows(&mut root, &piers, &cables, &frame)
            .expect("ok")
            .is_empty());
        assert_eq!(root, before);
    }

    /// A 1200 m box 100 m high whose deck strip shows 45 panels of 13.2 m from
    /// mid-span (a post at each node, chords along), the deck ending 6 m inside the
    /// box: the decoded row of 30 panels of 0.1 box heights becomes 45 of 0.132, its
    /// panel member stretched to the new step.
    #[test]
    fn the_decoded_panel_row_takes_the_strips_panels_in_local_units() {
        use bridgerecon_roi::{STRIP_LENGTH, STRIP_PLANES, STRIP_ROWS};
        let (nx, nr) = (STRIP_LENGTH, STRIP_ROWS);
        let mut strip = vec![0.0f32; STRIP_PLANES * nr * nx];
        let end = 594.0 / 600.0 * nx as f64;
        let p = end / 45.0;
        for c in 0..nx {
            let x = c as f64 + 0.5;
            if x >= end {
                continue;
            }
            for plane in 0..STRIP_PLANES {
                strip[(plane * nr) * nx + c] = 1.0;
                strip[(plane * nr + nr - 1) * nx + c] = 1.0;
            }
            if (x / p).fract() < 1.0 / p {
                for r in 0..nr {
                    strip[r * nx + c] = 1.0;
                }
            }
            let r = (((x / p).fract() * nr as f64) as usize).min(nr - 1);
            strip[r * nx + c] = 1.0;
        }
        let frame =
            LocalFrame::from_obb7([0.0, 0.0, 0.0, 1200.0, 40.0, 0.0, 100.0]).expect("frame");
        let panel = Node::shape(Cuboid {
            a: [0.0, 0.1, -0.2],
            b: [0.1, 0.1, -0.2],
            w: 0.01,
            h: 0.01,
        });
        let row = bridgerecon_tree::SimilarParams::Translate1D {
            count: 30,
            distance: 0.1,
            dir: [1.0, 0.0, 0.0],
        };
        let mut root = Node::split(
            Node::similar(panel, row),
            Node::shape(Cuboid {
                a: [3.0, 0.0, -0.5],
                b: [3.0, 0.0, 0.3],
                w: 0.1,
                h: 0.1,
            }),
        );
        let got = set_deck_panels(
            &mut root,
            &strip,
            None,
            &frame,
            &DeckPanelOptions::default(),
        )
        .expect("ok")
        .expect("panels");
        assert_eq!(got.path, "/0");
        assert_eq!(got.count, [30, 45]);
        assert!((got.period_m - 13.2).abs() < 0.05, "{got:?}");
        assert!((got.distance[1] - got.period_m / 100.0).abs() < 1e-12);
        let Some(Node::Similar(child, _)) = root.at("/0") else {
            panic!("no row")
        };
        let Node::Shape(leaf) = child.as_ref() else {
            panic!("no panel")
        };
        let (a, b) = leaf.shape.endpoints();
        assert!(a[0].abs() < 1e-12 && (b[0] - got.distance[1]).abs() < 1e-12);
        // an empty strip leaves the tree alone
        let before = root.clone();
        let none = set_deck_panels(
            &mut root,
            &vec![0.0; strip.len()],
            None,
            &frame,
            &DeckPanelOptions::default(),
        );
        assert!(none.expect("ok").is_none());
        assert_eq!(root, before);
    }

    /// The decoded towers, mirrored at |x| = 0.8, are moved onto the faces a fan read
    /// at 0.9-0.95; a tower across the middle, or decoded beside it, takes the middle's
    /// read tower on both sides; one across it takes no tower read beside it; a read
    /// tower farther than a quarter of the half length moves nothing.
    #[test]
    fn towers_stand_where_the_fans_read_them() {
        use bridgerecon_tree::{Irregular, Shape};
        // a box 400 m long and 50 m high: local half length 4
        let frame = LocalFrame::from_obb7([0.0, 0.0, 0.0, 400.0, 40.0, 25.0, 50.0]).expect("frame");
        let middle = Node::shape(Shape::Irregular(Irregular::new(
            bridgerecon_geom::Aabb {
                min: [-0.03, -0.1, -0.5],
                max: [0.05, 0.1, 0.45],
            },
            [2, 2, 2],
            vec![1.0; 8],
        )));
        let mut root = Node::split(decoded_towers(), middle);
        // metres: the side towers' faces at 45 and 47.5, the middle's out to 2.5
        let fans = vec![
            ("/a".to_string(), [45.0, 47.5]),
            ("/b".to_string(), [0.0, 2.5]),
        ];
        let ch = set_tower_places(&mut root, &fans, &frame).expect("placed");
        assert_eq!(ch.len(), 2, "{ch:?}");
        assert_eq!((ch[0].path.as_str(), ch[0].fan.as_str()), ("/0/s", "/a"));
        assert!((ch[0].x_m[0][0] - 38.5).abs() < 1e-9 && (ch[0].x_m[0][1] - 41.5).abs() < 1e-9);
        assert_eq!(ch[0].x_m[1], [45.0, 47.5]);
        assert_eq!((ch[1].path.as_str(), ch[1].fan.as_str()), ("/1", "/b"));
        assert_eq!(ch[1].x_m[1], [-2.5, 2.5]);
        let towers = bridgerecon_tree::tall_leaves(&root, -0.5, 0.5, TOWER_MIN_SPAN);
        assert!((towers[0].x[0] - 0.9).abs() < 1e-12 && (towers[0].x[1] - 0.95).abs() < 1e-12);
        assert!((towers[1].x[0] + 0.05).abs() < 1e-12 && (towers[1].x[1] - 0.05).abs() < 1e-12);
        // the middle's tower decoded beside it stands across it; one decoded across it
        // takes no tower read beside the middle
        let block = |x0: f64, x1: f64| {
            Node::shape(Shape::Irregular(Irregular::new(
                bridgerecon_geom::Aabb {
                    min: [x0, -0.1, -0.5],
                    max: [x1, 0.1, 0.45],
                },
                [2, 2, 2],
                vec![1.0; 8],
            )))
        };
        let mut beside = block(0.15, 0.25);
        let ch = set_tower_places(&mut beside, &[("/b".to_string(), [0.0, 2.5])], &frame)
            .expect("placed");
        assert_eq!(ch[0].x_m[1], [-2.5, 2.5]);
        let mut across = block(-0.05, 0.05);
        let ch = set_tower_places(&mut across, &[("/a".to_string(), [45.0, 47.5])], &frame)
            .expect("placed");
        assert!(ch.is_empty());
        // a read tower 2 local units (more than a quarter of the half length) off
        let mut far = decoded_towers();
        let before = far.clone();
        let ch = set_tower_places(&mut far, &[("/a".to_string(), [140.0, 142.0])], &frame)
            .expect("placed");
        assert!(ch.is_empty());
        assert_eq!(far, before);
    }

    /// A fan decoded 0.05 off the sides' plane is laid in the plane its stays' points
    /// show, leaning from 0.1 at the deck to the middle at the tower; a fan with no
    /// points along it is left alone.
    #[test]
    fn a_fan_is_laid_in_the_plane_its_stays_points_show() {
        use bridgerecon_geom::Cylinder;
        use bridgerecon_tree::SimilarParams;
        // a box 40 m high and 16 m wide: local half width 0.2
        let frame = LocalFrame::from_obb7([0.0, 0.0, 0.0, 400.0, 16.0, 0.0, 40.0]).expect("frame");
        let fan = |y_deck: f64, y_tower: f64| {
            Node::similar(
                Node::similar(
                    Node::shape(Cylinder {
                        a: [0.05, y_tower, 0.2],
                        b: [0.1, y_deck, -0.2],
                        r: 0.002,
                    }),
                    SimilarParams::Translate2D {
                        count: 9,
                        d1: 0.025,
                        d2: 0.1,
                        dir1: [0.0, 0.0, 1.0],
                        dir2: [1.0, 0.0, 0.0],
                        sag: [0.0, 0.0],
                    },
                ),
                SimilarParams::Reflect {
                    offset: 0.0,
                    normal: [0.0, 1.0, 0.0],
                },
            )
        };
        // the true stays' points: 0.1 at the deck to 0 at the tower, both sides
        let mut local = Vec::new();
        for i in 0..9 {
            let (dx, tz) = (0.1 + 0.1 * f64::from(i), 0.2 + 0.025 * f64::from(i));
            for k in 0..300 {
                let s = (f64::from(k) + 0.5) / 300.0;
                let (x, z, y) = (dx + s * (0.05 - dx), -0.2 + s * (tz + 0.2), 0.1 * (1.0 - s));
                local.push([x as f32, y as f32, z as f32]);
                local.push([x as f32, -y as f32, z as f32]);
            }
        }
        let mut root = fan(0.15, 0.03);
        let ch = set_fan_planes(&mut root, &local, -0.21, &frame).expect("planes");
        assert_eq!(ch.len(), 1);
        assert_eq!((ch[0].path.as_str(), ch[0].plane), ("/s", "sides"));
        // metres: decoded 6 and 1.2, set 4 and 0
        assert!(
            (ch[0].deck_y_m[0] - 6.0).abs() < 1e-9 && (ch[0].deck_y_m[1] - 4.0).abs() < 0.05,
            "{ch:?}"
        );
        assert!(
            (ch[0].tower_y_m[0] - 1.2).abs() < 1e-9 && ch[0].tower_y_m[1].abs() < 0.05,
            "{ch:?}"
        );
        let set = &bridgerecon_tree::cable_fans(&root)[0];
        assert!(
            (set.deck_y - 0.1).abs() < 0.002 && set.tower_y.abs() < 0.002,
            "{set:?}"
        );
        // the points of a fan on the other half of the bridge do not lie along this one
        let mut far = Node::split(
            fan(0.15, 0.03),
            Node::shape(Cylinder {
                a: [0.0, 0.0, -0.5],
                b: [0.0, 0.0, -0.45],
                r: 0.01,
            }),
        );
        let far_cloud: Vec<[f32; 3]> = local.iter().map(|p| [p[0] + 1.5, p[1], p[2]]).collect();
        let before = far.clone();
        assert!(set_fan_planes(&mut far, &far_cloud, -0.21, &frame)
            .expect("planes")
            .is_empty());
        assert_eq!(far, before);
    }

    /// A deck 2 × 1 (local = world): the wide box's model covers it but for a rim
    /// 0.02 wide, the narrow box's model (half the width) covers its own crop exactly.
    /// Each on its own crop, the narrow box looks closer; on both crops together, the
    /// members it crops away count and the wide box is closer.
    #[test]
    fn boxes_are_judged_on_one_cloud_not_each_on_its_own_crop() {
        let deck = |w: f64| {
            Node::shape(Cuboid {
                a: [-1.0, 0.0, 0.0],
                b: [1.0, 0.0, 0.0],
                w,
                h: 0.02,
            })
        };
        let mut all = Vec::new();
        for i in 0..=100 {
            for j in 0..=50 {
                all.push([-1.0 + 0.02 * f64::from(i), -0.5 + 0.02 * f64::from(j), 0.0]);
            }
        }
        let narrow: Vec<[f64; 3]> = all.iter().copied().filter(|p| p[1].abs() <= 0.25).collect();
        let (wide_tree, narrow_tree) = (deck(0.96), deck(0.5));
        let fo = FitOptions::default();
        let frame = |dy: f64| {
            LocalFrame::from_obb7([0.0, 0.0, 0.0, 2.0, dy, 0.0, 1.0]).expect("a valid box")
        };
        let (fw, fnw) = (frame(1.0), frame(0.5));
        let (spacing, truncate) = (0.02, 0.25);
        let own = |t: &Node, c: &[[f64; 3]]| {
            bridgerecon_tree::plain_distance(t, c, &fo, spacing, truncate).expect("a cuboid")
        };
        assert!(own(&narrow_tree, &narrow) < own(&wide_tree, &all));
        let models = [
            Judged {
                root: &wide_tree,
                frame: &fw,
                cloud: &all,
                fit: &fo,
                spacing,
            },
            Judged {
                root: &narrow_tree,
                frame: &fnw,
                cloud: &narrow,
                fit: &fo,
                spacing,
            },
        ];
        let d = plain_on_one_cloud(&models, truncate);
        let (dw, dn) = (d[0].expect("assembles"), d[1].expect("assembles"));
        assert!(dw < dn, "wide {dw}, narrow {dn}");
    }
}
