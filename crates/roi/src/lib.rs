//! bridgerecon-roi: the region of interest of paper §2.2 — from a dense cloud of
//! millions of points (mostly terrain) to the bridge's own points in its own frame,
//! and a foreground mask for every photograph.
//!
//! * [`sphere`] — the sphere filter `‖p − μ‖ < kσ` (σ = RMS distance to μ).
//! * [`view`] — bird view (along `z`) and front view (along the box's local `y`)
//!   rasterised into `[0, 1]` grey images, with the exact pixel ↔ metre [`ViewMap`].
//! * [`obb`] — the 7-DoF box [`Obb7`] `(tx, ty, rz, dx, dy, tz, dz)`: inside test,
//!   crop, the bridge-local normalised frame (`to_local` / `to_world`), exact 3D IoU,
//!   and the paper's relative-error loss [`obb_loss`].
//! * [`estimate`] — the [`BoxEstimator`] trait (learned and classical estimators plug
//!   in the same way), the classical estimator (minimum-area rectangle by rotating
//!   calipers + height quantiles), and the [`estimate_roi`] driver.
//! * [`mask`] — projection with the full COLMAP camera model into masks at any size:
//!   the binary occupancy mask the networks see ([`occupancy_mask`],
//!   [`occupancy_masks`]) and the bilinear density splat ([`splat_mask`],
//!   [`splat_masks`]).
//! * [`refine`] — the box's yaw and width refined on the points above the ground
//!   ([`refine_yaw`]), and its length grown to where the deck ends
//!   ([`refine_length`]).
//! * [`deck`] — the deck's panels counted on its strip ([`deck_panels`]).
//! * [`cables`] — a cable-stayed fan's deck anchors in the points above the deck
//!   ([`deck_cables`], [`cable_anchors`]).
//! * [`planes`] — the plane across the bridge a fan's stays lie in ([`fan_plane`]).
//! * [`photo`] — the grey channel: a photograph resampled to the network size
//!   ([`grey_view`]), the same call for training renders and real photographs.
//!
//! Frames: world = COLMAP frame (metres if scaled); the bridge-local normalised frame
//! is described in [`obb`]. Every kernel checks its input and returns [`RoiError`]
//! instead of an empty result.
//!
//! ```
//! use bridgerecon_roi::{Obb7, ClassicalEstimator};
//! let b = Obb7 { tx: 10.0, ty: -5.0, rz: 0.3, dx: 40.0, dy: 8.0, tz: 2.0, dz: 4.0 };
//! let q = b.to_local(&[10.0, -5.0, 4.0]);
//! assert!((q[2] - 0.5).abs() < 1e-12); // top face at z = 1/2 in the local frame
//! assert!((b.iou(&b).unwrap() - 1.0).abs() < 1e-12);
//! let _ = ClassicalEstimator::default();
//! ```

pub mod cables;
pub mod deck;
pub mod error;
pub mod estimate;
pub mod ground;
pub mod mask;
pub mod mirror;
pub mod obb;
pub mod photo;
pub mod piers;
pub mod planes;
pub mod probe;
pub mod refine;
pub mod sphere;
pub mod view;

pub use cables::{
    cable_anchors, cable_points, cable_towers, cable_towers_with, deck_cables, focus_fan,
    CableAnchors, CableOptions, DeckCables, FanQuery, FocusOptions, TowerOptions, CABLE_FINE_ROWS,
    CABLE_LENGTH, CABLE_PLANES, CABLE_ROWS, CABLE_ROW_M,
};
pub use deck::{
    deck_panels, tower_crossing, DeckEnd, DeckPanelOptions, DeckPanels, EndFrom, TowerCrossing,
};
pub use error::{Result, RoiError};
pub use estimate::{
    estimate_roi, footprint_classical, height_classical, BirdInput, BoxEstimator,
    ClassicalEstimator, FrontInput, Roi, RoiConfig,
};
pub use ground::{ground_mask, GroundOptions};
pub use mask::{
    occupancy_mask, occupancy_masks, occupancy_to_bytes, splat_accumulate, splat_mask, splat_masks,
    CameraView, EmptyViewPolicy, Mask, MaskSet, RoiWarning,
};
pub use mirror::{mirror_offset, MirrorOptions};
pub use obb::{obb_loss, Obb2, Obb7};
pub use photo::grey_view;
pub use piers::{
    deck_end, deck_piers, no_piers_beyond, pier_columns, pier_row, ColumnKind, DeckPiers,
    PierColumn, PierOptions, PierRow, PIER_DECK_ROWS, PIER_LENGTH, PIER_ROWS, PIER_UNDER_ROWS,
};
pub use planes::{fan_plane, FanPlane, FanStays, PlaneOptions};
pub use probe::{
    close_ups, deck_band, deck_band_core, deck_section, deck_strip, probe_points, profile_view,
    CloseUps, DeckSection, PROBE_POSITIONS, PROFILE_BINS, PROFILE_BINS_X, STRIP_LENGTH,
    STRIP_PLANES, STRIP_ROWS,
};
pub use refine::{
    refine_axis, refine_length, refine_top, refine_yaw, AxisOptions, AxisRefinement, LengthOptions,
    LengthRefinement, RefineOptions, Refinement, TopOptions, TopRefinement,
};
pub use sphere::{sphere_filter, Sphere};
pub use view::{bird_view, front_view, RasterOptions, View, ViewMap};

/// The points for which `keep` holds, in input order: fixed chunks filtered in
/// parallel, then concatenated (faster than a generic parallel filter-collect).
pub(crate) fn par_filter<F>(points: &[[f64; 3]], keep: F) -> Vec<[f64; 3]>
where
    F: Fn(&[f64; 3]) -> bool + Sync,
{
    use rayon::prelude::*;
    let parts: Vec<Vec<[f64; 3]>> = points
        .par_chunks(1 << 16)
        .map(|c| c.iter().filter(|p| keep(p)).copied().collect())
        .collect();
    let mut out = Vec::with_capacity(parts.iter().map(Vec::len).sum());
    for p in parts {
        out.extend_from_slice(&p);
    }
    out
}
