//! Fitting a decoded tree to the point cloud it was decoded from.
//!
//! The networks give the structure (which nodes, which shapes, how the copies are
//! made) and a first guess of every number; the cropped cloud tells where the
//! surfaces are. [`fit_to_points`] keeps the structure — node types, shape kinds,
//! similar types — and changes the numbers by coordinate descent on a truncated
//! two-sided Chamfer cost between the assembled model and the cloud, with a price
//! per component:
//!
//! `J = mean_m [min(d(m, C), τₘ) + d(m, B)] + mean_c min(d(c, M), τ) + κ·τ·n / |C|`
//!
//! where `M` are points on the lateral surfaces of the `n` assembled components (a
//! fixed spacing chosen once from the first model, so `J` is a deterministic
//! function of the tree), `C` the cloud, `τ` the truncation (outliers and terrain
//! cost at most `τ`; it halves each round from [`FitOptions::truncate_start`]),
//! `τₘ = max(τ, ` [`FitOptions::model_truncate`]`)`, `d(m, B)` the distance from `m`
//! to the bridge's box [`FitOptions::bounds`] (0 inside it, and without bounds) and `κ`
//! [`FitOptions::component_cost`]. A move is kept only when it lowers `J`, and
//! the result is checked against the given tree at the final `τ`, so the fitted
//! tree never costs more than the decoded one. Every copy of a similar node moves
//! with its original, so a fit keeps the repetition the tree describes.
//!
//! Moves, with steps halved each round: a cuboid's or cylinder's two endpoints
//! together, then (from the second round) each endpoint coordinate alone; section
//! sizes (×/÷ factor); a translate-1D's step set to a period of the cloud along
//! it or along the box axis nearest to it ([`crate::period`]: the lag at which the
//! cloud's occupancy repeats; the count or the span kept, the row's middle kept and
//! the copies moved by fractions of the period); a translation's copy count
//! (searched over `c ± 1..3` and `0.5c ... 2c`, keeping the step — copies added or
//! removed at the end, and a translate-1D row also grown or cut, at either end, to
//! where the cloud in its cross-section ends — or the span), its
//! step, sag and direction (a step set by a period stays, with its span and
//! direction); a
//! reflection's plane offset; an irregular shape's position and size per axis.
//! Evaluation is incremental: the rest of the model is indexed once per node and a
//! candidate queries only the cloud points near its own parts.

use crate::assemble::expand_local;
use crate::node::{Irregular, Node, Shape, SimilarParams, MAX_COPIES};
use crate::period::{dot, period, Slab};
use crate::{
    assemble, component_count, AssembleOptions, LocalFrame, Result, TreeError, Visibility,
};
use bridgerecon_geom::{section_frame, PointIndex, RadiusIndex};
use rayon::prelude::*;
use std::sync::Arc;
use std::sync::Mutex;

/// A keep path ([`fit_to_points_keeping`]) that names a shape leaf followed by this
/// keeps the leaf's vertical numbers only (its height read from the box:
/// [`crate::set_tall_heights`]).
pub const KEEP_HEIGHT: &str = "@z";

/// A keep path ([`fit_to_points_keeping`]) that names a shape leaf followed by this
/// keeps the leaf's numbers along the bridge only (its place and length along `x`:
/// a tower placed where the cable fans read it).
pub const KEEP_ALONG: &str = "@x";

/// The period and fill moves read at most this many cloud points (evenly thinned).
const SLAB_POINTS: usize = 200_000;

/// Options of [`fit_to_points`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// The cloud is thinned (evenly, by index) to at most this many points. The
    /// model's side of the cost is a mean distance to the cloud, so a sparse cloud
    /// pulls a model's surfaces in towards its points: a tower 40 m off its true place
    /// shrinks rather than moves. On 10 synthetic test bridges (the shipped networks'
    /// decoded trees, the rows read kept) the fitted models' mean Chamfer / height was
    /// 0.0236 from 12k points, 0.0216 from 24k, 0.0218 from 48k and 0.0217 from 96k
    /// (fitting 2.4, 3.1, 4.6 and 7.6 s a bridge).
    pub cloud_points: usize,
    /// Model surface points aimed at for the first model (sets the spacing).
    pub surface_points: usize,
    /// The surface spacing is at most this (local units): a model of thousands of
    /// components reaches [`FitOptions::surface_points`] with only its minimum
    /// points around each member, at a spacing of tenths of the box height, where a
    /// long member is a ring of points at its middle and the cloud along it looks
    /// unexplained. Then the model gets more points instead. On the 20 synthetic
    /// test bridges (mean Chamfer / height of the shipped networks' models) 0.0578
    /// uncapped, 0.0550 at 0.1; on the first 10 of them 0.0472 at 0.1 and 0.0431 at
    /// 0.05.
    pub max_spacing: f64,
    /// The model's side of `J` is a mean over its surface, each surface point
    /// standing for the lateral area it samples (`false`: a plain mean over the
    /// points). With the per-component cap on points, a plain mean prices a member
    /// hundreds of metres wide like a small one: the fit widened a deck plate from
    /// 14 m to 920 m to cover the deck's points at the cost of its 500 points.
    pub area_weighted: bool,
    /// A cuboid's width or height, or a cylinder's radius, grows to at most this
    /// many times its size in the given tree, and with [`FitOptions::bounds`] to at
    /// most the box's width across the bridge (`f64::INFINITY`, the default:
    /// unbounded, the box too). A size move is ×1.5 at the first round and up to 8
    /// are kept in a row: unbounded, the fit made the decoded members of truss decks
    /// blocks 40–200 m across (synthetic test bridges 8 and 12). Bounded at 4 it
    /// came closer to the truth on some bridges and farther on others, so the
    /// reconstruction fits both ways and keeps the one closer to the cloud.
    pub max_section_growth: f64,
    /// Truncation τ of the cost in the first round, local units (1 = the box
    /// height); it halves each round down to [`FitOptions::truncate`].
    pub truncate_start: f64,
    /// The final truncation τ (the cost reported), local units.
    pub truncate: f64,
    /// The model's distances to the cloud are truncated at τ or at this, whichever
    /// is larger (local units; 0: at τ). The cloud's side keeps τ, so stray points
    /// and terrain cost little, but a member's surface in the air costs its whole
    /// distance: truncated at τ, a block 40 m across standing for a truss deck
    /// costs as little as a near miss. On the 20 synthetic test bridges (the
    /// shipped networks, tables 52 and 53 of `docs/paper-table.md`) the mean
    /// Chamfer / height went 0.0313 at τ → 0.0301 at 0.1 (bridge 8: 0.044 → 0.029;
    /// its blocks 52 m tall standing for the cable fan went); on the first 16, 0.0276
    /// at 0.2 against 0.0269 at 0.1; on the first 8, 0.0286 at 0.06 against 0.0285 at τ.
    /// With the cuboids for unexplained points ([`crate::fill_unexplained`]), 0.0283 at
    /// 0.1 and 0.0275 at 0.15 (tables 55 and 56), but at 0.15 bridge 11 fell behind
    /// Poisson (0.0284 against 0.0278): per bridge the two are as different as two
    /// local minima are (bridge 19: 0.040 and 0.021), so 0.1 stays.
    pub model_truncate: f64,
    /// Coordinate-descent rounds (steps halve each round).
    pub rounds: usize,
    /// First positional step, local units.
    pub step: f64,
    /// Stop after this many cost evaluations.
    pub max_evaluations: usize,
    /// Parsimony: every component costs as much as this many cloud points at the
    /// full truncation (`κ·τ·n / |C|` is added to `J`), so copies are added only
    /// where they explain points, not to thicken a surface the cloud blurs.
    pub component_cost: f64,
    /// Assembly options (merging as at inference); the component limit also bounds
    /// what a count move may create.
    pub assemble: AssembleOptions,
    /// The box the bridge lies in (bridge-local, e.g. [`crate::frame_bounds`]): the
    /// endpoints of every cuboid and cylinder leaf are first clamped into it (a
    /// member decoded reaching far outside the box is cut back to it; the cost
    /// alone moves it only a step at a time), and a model surface point outside it
    /// costs its distance to the box on top of its truncated distance to the cloud.
    /// The cloud lies in the box, so no point out there explains anything, but
    /// truncated at τ a plate grown hundreds of metres past the box, or copies
    /// stepped out of it, cost as little as a near miss (the synthetic test bridges'
    /// truss decks: on bridge 12 half the components lay mostly outside the box).
    pub bounds: Option<([f64; 3], [f64; 3])>,
    /// The copies of a row kept ([`fit_to_points_keeping`]: its count and step read
    /// from the cloud) may not pile into one another: a move that leaves a kept
    /// row's fill ([`row_fills`]: its step over its copy's extent along it, 1 where
    /// copies just touch) under this, or under the given tree's where that is lower,
    /// is refused (0: no limit; rows not kept have none). A member moved along its
    /// row by whole steps leaves the row's union as it was but at its ends, and
    /// copies a fraction of their own size apart are a denser sampling of the same
    /// surface for the fit's cost: with the panel rows kept, their members still
    /// wandered over up to 33 panels, the rows filling 0.03–0.26 (the 20
    /// synthetic table bridges with their true boxes given, `docs/paper-table.md`
    /// table73tb; Chamfer / height 0.0297 there against 0.0318 with the limit, on the
    /// 100 test bridges' fits 0.0367 against 0.0357). The truth's 140 rows of the 100 synthetic test trees
    /// fill 0.87–1, the decoded ones about 0.5–0.95. The rows not kept are left
    /// free: their count and period moves are how the fit finds a decoded row's
    /// copies, and with every row limited the table bridges' models in estimated
    /// boxes came out farther (3.964 m / 0.0234 against 3.464 m / 0.0209, farther
    /// on 15 of 20; `docs/paper-table.md`, table71), although unlimited the fitted
    /// panel rows there step 0.016–0.13 of their panels' length (up to 252 panels
    /// where the truth has 40; a row of 21 cross beams in `py/tests/test_fit.py`
    /// becomes 377 beams 0.02 apart).
    pub min_row_fill: f64,
    /// The cameras the cloud was seen from ([`Visibility`]): a model surface point
    /// that no two of them see (facing away from them, outside their images; with
    /// occlusion, behind the cloud's surface) counts on the model's side of the cost
    /// at [`Visibility::hidden_weight`] (its distance to the box in full). `None`
    /// (the default): every point counts.
    pub views: Option<Arc<Visibility>>,
}

impl Default for FitOptions {
    /// 24k cloud points, 10k surface points at a spacing of at most 0.05, 5 rounds
    /// with τ from 0.25 down to 0.03 and steps from 0.08, the model's side a plain
    /// mean over its points truncated at 0.1, section sizes unbounded,
    /// at most 10000 evaluations (15 of the 20 synthetic test bridges converge at
    /// 2500–3900; at 2500 their mean Chamfer / height was 0.0453, at 5000 0.0419 and,
    /// with the box term, 0.0401; the other 5 all came closer at 10000),
    /// inference assembly with at most 200k components.
    fn default() -> Self {
        FitOptions {
            cloud_points: 24_000,
            surface_points: 10_000,
            max_spacing: 0.05,
            area_weighted: false,
            max_section_growth: f64::INFINITY,
            truncate_start: 0.25,
            truncate: 0.03,
            model_truncate: 0.1,
            rounds: 5,
            step: 0.08,
            max_evaluations: 10_000,
            component_cost: 1.0,
            assemble: AssembleOptions {
                max_components: 200_000,
                ..AssembleOptions::default()
            },
            bounds: None,
            min_row_fill: 0.25,
            views: None,
        }
    }
}

/// The extent `[lo, hi]` along the unit `u` of a subtree's shapes: their endpoints,
/// widened by half a cuboid's larger section or a cylinder's radius as far as the
/// member leans off `u` (an irregular shape's box corners as they are), a translate-1D's
/// copies spanning their row (a translate-2D and a reflection's copies are left out:
/// the extent is at most the true one).
fn extent_along(n: &Node, u: [f64; 3]) -> Option<[f64; 2]> {
    let dot = |a: [f64; 3]| a[0] * u[0] + a[1] * u[1] + a[2] * u[2];
    match n {
        Node::Split(l, r) => match (extent_along(l, u), extent_along(r, u)) {
            (Some(a), Some(b)) => Some([a[0].min(b[0]), a[1].max(b[1])]),
            (a, b) => a.or(b),
        },
        Node::Similar(c, p) => {
            let [lo, hi] = extent_along(c, u)?;
            match p {
                SimilarParams::Translate1D {
                    count,
                    distance,
                    dir,
                } => {
                    let m = crate::node::norm(*dir);
                    if m.is_nan() || m <= crate::MIN_DIR_NORM {
                        return Some([lo, hi]);
                    }
                    let span = f64::from(count.saturating_sub(1)) * distance * dot(*dir) / m;
                    Some([lo + span.min(0.0), hi + span.max(0.0)])
                }
                _ => Some([lo, hi]),
            }
        }
        Node::Shape(l) => {
            let (a, b) = l.shape.endpoints();
            let (ta, tb) = (dot(a), dot(b));
            // a section reaches along u as far as the member's axis leans off u
            let axis = crate::node::norm([b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
            let lean = if axis > 0.0 {
                (1.0 - ((tb - ta) / axis).powi(2)).max(0.0).sqrt()
            } else {
                1.0
            };
            let half = lean
                * match &l.shape {
                    Shape::Cuboid(c) => 0.5 * c.w.max(c.h),
                    Shape::Cylinder(c) => c.r,
                    Shape::Irregular(_) => 0.0,
                };
            Some([ta.min(tb) - half, ta.max(tb) + half])
        }
    }
}

/// Each translate-1D's fill, in pre-order: its step over its copy's extent along the
/// row ([`extent_along`]; `f64::INFINITY` for a row of one copy, a zero direction or
/// a copy without extent). A row whose copies just touch fills 1; under 1 they
/// overlap ([`FitOptions::min_row_fill`]).
pub fn row_fills(root: &Node) -> Vec<f64> {
    row_fill_paths(root).into_iter().map(|(_, f)| f).collect()
}

/// [`row_fills`] with each row's tree path.
fn row_fill_paths(root: &Node) -> Vec<(String, f64)> {
    fn walk(n: &Node, path: &str, out: &mut Vec<(String, f64)>) {
        match n {
            Node::Split(l, r) => {
                walk(l, &crate::path::child(path, "0"), out);
                walk(r, &crate::path::child(path, "1"), out);
            }
            Node::Shape(_) => {}
            Node::Similar(c, p) => {
                if let SimilarParams::Translate1D {
                    count,
                    distance,
                    dir,
                } = p
                {
                    let m = crate::node::norm(*dir);
                    let fill = if *count >= 2 && m > crate::MIN_DIR_NORM {
                        let u = [dir[0] / m, dir[1] / m, dir[2] / m];
                        extent_along(c, u)
                            .map(|[lo, hi]| hi - lo)
                            .filter(|&e| e > 0.0)
                            .map_or(f64::INFINITY, |e| distance.abs() / e)
                    } else {
                        f64::INFINITY
                    };
                    out.push((path.to_string(), fill));
                }
                walk(c, &crate::path::child(path, "s"), out);
            }
        }
    }
    let mut out = Vec::new();
    walk(root, crate::path::ROOT, &mut out);
    out
}

/// Clamps the endpoints of every cuboid and cylinder leaf into `[lo, hi]`; returns
/// how many leaves changed.
fn clamp_leaves(n: &mut Node, lo: &[f64; 3], hi: &[f64; 3]) -> usize {
    match n {
        Node::Split(l, r) => clamp_leaves(l, lo, hi) + clamp_leaves(r, lo, hi),
        Node::Similar(c, _) => clamp_leaves(c, lo, hi),
        Node::Shape(l) => {
            let ends = match &mut l.shape {
                Shape::Cuboid(c) => [&mut c.a, &mut c.b],
                Shape::Cylinder(c) => [&mut c.a, &mut c.b],
                Shape::Irregular(_) => return 0,
            };
            let [a, b] = ends;
            let ca = [0, 1, 2].map(|k| a[k].clamp(lo[k], hi[k]));
            let cb = [0, 1, 2].map(|k| b[k].clamp(lo[k], hi[k]));
            let len = crate::node::norm([cb[0] - ca[0], cb[1] - ca[1], cb[2] - ca[2]]);
            // a member wholly outside would clamp to a point: left for the cost
            if (ca == *a && cb == *b) || len < 1e-6 {
                return 0;
            }
            *a = ca;
            *b = cb;
            1
        }
    }
}

/// What [`fit_to_points`] did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FitReport {
    /// `J` of the tree as given and as fitted (local units).
    pub cost_before: f64,
    pub cost_after: f64,
    /// Cost evaluations made, moves kept.
    pub evaluations: usize,
    pub accepted: usize,
    /// Cloud points used, the surface spacing (local units).
    pub cloud_points: usize,
    pub spacing: f64,
    /// Surface points of the fitted model.
    pub surface_points: usize,
    /// Components before and after (count moves change it).
    pub components_before: usize,
    pub components_after: usize,
}

/// One adjustable number of one node (pre-order index).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Param {
    /// Both endpoints along an axis (a cuboid or cylinder), or an irregular
    /// shape's position.
    Shift(usize),
    /// One endpoint coordinate: `0..3` = a, `3..6` = b.
    Coord(usize),
    /// An irregular shape's size along a local axis, about its placed box centre.
    Scale(usize),
    /// Cuboid width, height; cylinder radius.
    Width,
    Height,
    Radius,
    /// A translate-1D's step set to a period of the cloud along its direction
    /// (`period::period`), with its count kept or its span, and its subtree moved by
    /// fractions of the period (the copies' phase).
    Period,
    /// A translation's copy count keeping the step / keeping the span.
    Count,
    CountSpan,
    /// Translate-1D `distance` (0), translate-2D `d1` (0), `d2` (1).
    Step(usize),
    /// Translate-2D sag `[0]`, `[1]`.
    Sag(usize),
    /// A reflection's plane offset.
    Offset,
    /// A translation's direction (translate-2D: `dir1`, then `dir2` at `3..6`),
    /// one component, by the step in radians (about).
    Dir(usize),
}

fn params_of(node: &Node) -> Vec<Param> {
    match node {
        Node::Split(..) => Vec::new(),
        Node::Similar(_, p) => match p {
            SimilarParams::Translate1D { .. } => {
                let mut v = vec![
                    Param::Period,
                    Param::Count,
                    Param::CountSpan,
                    Param::Step(0),
                ];
                v.extend((0..3).map(Param::Dir));
                v
            }
            SimilarParams::Translate2D { .. } => vec![
                Param::Count,
                Param::CountSpan,
                Param::Step(0),
                Param::Step(1),
                Param::Sag(0),
                Param::Sag(1),
                Param::Dir(0),
                Param::Dir(1),
                Param::Dir(2),
                Param::Dir(3),
                Param::Dir(4),
                Param::Dir(5),
            ],
            SimilarParams::Reflect { .. } => vec![Param::Offset],
        },
        Node::Shape(l) => {
            let mut v: Vec<Param> = (0..3).map(Param::Shift).collect();
            match l.shape {
                Shape::Cuboid(_) => {
                    v.extend((0..6).map(Param::Coord));
                    v.extend([Param::Width, Param::Height]);
                }
                Shape::Cylinder(_) => {
                    v.extend((0..6).map(Param::Coord));
                    v.push(Param::Radius);
                }
                Shape::Irregular(_) => v.extend((0..3).map(Param::Scale)),
            }
            v
        }
    }
}

/// The nodes in pre-order with their paths.
fn preorder_paths<'a>(n: &'a Node, path: &str, out: &mut Vec<(String, &'a Node)>) {
    out.push((path.to_string(), n));
    match n {
        Node::Split(l, r) => {
            preorder_paths(l, &crate::path::child(path, "0"), out);
            preorder_paths(r, &crate::path::child(path, "1"), out);
        }
        Node::Similar(c, _) => preorder_paths(c, &crate::path::child(path, "s"), out),
        Node::Shape(_) => {}
    }
}

/// The node with pre-order index `target` (`*seen` counts the nodes passed).
fn node_mut<'a>(n: &'a mut Node, target: usize, seen: &mut usize) -> Option<&'a mut Node> {
    if *seen == target {
        return Some(n);
    }
    *seen += 1;
    match n {
        Node::Split(l, r) => {
            if let Some(x) = node_mut(l, target, seen) {
                return Some(x);
            }
            node_mut(r, target, seen)
        }
        Node::Similar(c, _) => node_mut(c, target, seen),
        Node::Shape(_) => None,
    }
}

/// Applies move `k` (`0` = up, `1` = down) of `param` at step scale `s` (1, ½, ¼,
/// ...); `false` when the move does not apply (a count at its limit, a size at its
/// floor).
fn apply(node: &mut Node, param: Param, up: bool, s: f64, step: f64) -> bool {
    let sign = if up { 1.0 } else { -1.0 };
    let d = sign * step * s;
    let factor = if up {
        1.0 + 0.5 * s
    } else {
        1.0 / (1.0 + 0.5 * s)
    };
    let fine = if up {
        1.0 + 0.1 * s
    } else {
        1.0 / (1.0 + 0.1 * s)
    };
    const MIN_SIZE: f64 = 1e-4;
    match node {
        Node::Split(..) => false,
        Node::Shape(l) => match (&mut l.shape, param) {
            (Shape::Cuboid(c), Param::Shift(k)) => {
                c.a[k] += d;
                c.b[k] += d;
                true
            }
            (Shape::Cylinder(c), Param::Shift(k)) => {
                c.a[k] += d;
                c.b[k] += d;
                true
            }
            (Shape::Irregular(g), Param::Shift(k)) => {
                g.placement.translation[k] += d;
                true
            }
            (Shape::Irregular(g), Param::Scale(k)) => {
                // x ↦ c + f·(x − c) along axis k, c the placed box centre
                let lo = g.placement.apply(g.bbox.min);
                let hi = g.placement.apply(g.bbox.max);
                let c = 0.5 * (lo[k] + hi[k]);
                for x in g.placement.linear[k].iter_mut() {
                    *x *= factor;
                }
                g.placement.translation[k] = c + factor * (g.placement.translation[k] - c);
                g.placement.determinant().abs() > 1e-12
            }
            (Shape::Cuboid(c), Param::Coord(k)) => {
                if k < 3 {
                    c.a[k] += d
                } else {
                    c.b[k - 3] += d
                }
                true
            }
            (Shape::Cylinder(c), Param::Coord(k)) => {
                if k < 3 {
                    c.a[k] += d
                } else {
                    c.b[k - 3] += d
                }
                true
            }
            (Shape::Cuboid(c), Param::Width) => {
                c.w = (c.w * factor).max(MIN_SIZE);
                true
            }
            (Shape::Cuboid(c), Param::Height) => {
                c.h = (c.h * factor).max(MIN_SIZE);
                true
            }
            (Shape::Cylinder(c), Param::Radius) => {
                c.r = (c.r * factor).max(MIN_SIZE);
                true
            }
            _ => false,
        },
        Node::Similar(_, p) => {
            let count = p.copies();
            match (p, param) {
                (SimilarParams::Translate1D { distance, .. }, Param::Step(0)) => {
                    *distance *= fine;
                    count > 1
                }
                (SimilarParams::Translate2D { d1, .. }, Param::Step(0)) => {
                    *d1 *= fine;
                    count > 1
                }
                (SimilarParams::Translate2D { d2, .. }, Param::Step(1)) => {
                    *d2 *= fine;
                    count > 1
                }
                (SimilarParams::Translate2D { sag, .. }, Param::Sag(k)) if k < 2 => {
                    if sag[k] == 0.0 {
                        return false;
                    }
                    sag[k] *= fine;
                    count > 2
                }
                (SimilarParams::Translate1D { dir, .. }, Param::Dir(k)) if k < 3 => {
                    let n = crate::node::norm(*dir);
                    dir[k] += d * n;
                    count > 1 && crate::node::norm(*dir) > crate::MIN_DIR_NORM
                }
                (SimilarParams::Translate2D { dir1, dir2, .. }, Param::Dir(k)) if k < 6 => {
                    let v = if k < 3 { dir1 } else { dir2 };
                    let n = crate::node::norm(*v);
                    v[k % 3] += d * n;
                    count > 1 && crate::node::norm(*v) > crate::MIN_DIR_NORM
                }
                (SimilarParams::Reflect { offset, .. }, Param::Offset) => {
                    *offset += 0.5 * d;
                    true
                }
                _ => false,
            }
        }
    }
}

/// A cuboid's larger section size (width or height), a cylinder's radius; `None`
/// for other nodes.
fn section_size(n: &Node) -> Option<f64> {
    match n {
        Node::Shape(l) => match &l.shape {
            Shape::Cuboid(c) => Some(c.w.max(c.h)),
            Shape::Cylinder(c) => Some(c.r),
            Shape::Irregular(_) => None,
        },
        _ => None,
    }
}

/// Moves every shape of a subtree by `d` (a reflection's plane with them).
pub(crate) fn shift_subtree(n: &mut Node, d: [f64; 3]) {
    match n {
        Node::Split(l, r) => {
            shift_subtree(l, d);
            shift_subtree(r, d);
        }
        Node::Similar(c, p) => {
            if let SimilarParams::Reflect { offset, normal } = p {
                let m = crate::node::norm(*normal);
                *offset += (normal[0] * d[0] + normal[1] * d[1] + normal[2] * d[2]) / m;
            }
            shift_subtree(c, d);
        }
        Node::Shape(l) => {
            l.shape =
                crate::assemble::map_shape(&l.shape, &crate::node::Affine::translation(d), 1.0);
        }
    }
}

/// The copy counts tried for a translation of `c` copies: `c ± 1..3` and `c` scaled
/// by 0.5 ... 2 (in steps of 0.1), within `1..=MAX_COPIES`, without `c`, ascending.
fn count_candidates(c: u32) -> Vec<u32> {
    let mut v: Vec<u32> = (1..=3u32)
        .flat_map(|d| [c.saturating_sub(d), c.saturating_add(d)])
        .collect();
    v.extend((5..=20).map(|k| (f64::from(c) * f64::from(k) / 10.0).round() as u32));
    v.retain(|&n| (1..=MAX_COPIES).contains(&n) && n != c);
    v.sort_unstable();
    v.dedup();
    v
}

/// Sets a translation's copy count to `n`; with `keep_span` its steps are rescaled
/// so the last copy stays where it was. `false` for a reflection, or when keeping
/// the span needs two copies on both sides.
fn set_count(p: &mut SimilarParams, n: u32, keep_span: bool) -> bool {
    let (count, steps): (&mut u32, Vec<&mut f64>) = match p {
        SimilarParams::Translate1D {
            count, distance, ..
        } => (count, vec![distance]),
        SimilarParams::Translate2D { count, d1, d2, .. } => (count, vec![d1, d2]),
        SimilarParams::Reflect { .. } => return false,
    };
    let c = *count;
    if keep_span {
        if c < 2 || n < 2 {
            return false;
        }
        let k = f64::from(c - 1) / f64::from(n - 1);
        for s in steps {
            *s *= k;
        }
    }
    *count = n;
    true
}

/// The occupied cells of an irregular shape's grid with an empty (or outside)
/// 6-neighbour: its surface.
fn boundary_cells(g: &Irregular) -> Vec<[isize; 3]> {
    let [nx, ny, nz] = g.resolution;
    let occ = |i: isize, j: isize, k: isize| -> bool {
        if i < 0 || j < 0 || k < 0 || i >= nx as isize || j >= ny as isize || k >= nz as isize {
            return false;
        }
        g.occupancy[i as usize + nx * (j as usize + ny * k as usize)] >= 0.5
    };
    let mut cells = Vec::new();
    for k in 0..nz as isize {
        for j in 0..ny as isize {
            for i in 0..nx as isize {
                if occ(i, j, k)
                    && !(occ(i - 1, j, k)
                        && occ(i + 1, j, k)
                        && occ(i, j - 1, k)
                        && occ(i, j + 1, k)
                        && occ(i, j, k - 1)
                        && occ(i, j, k + 1))
                {
                    cells.push([i, j, k]);
                }
            }
        }
    }
    cells
}

/// Points on the lateral surface of a shape at `spacing` (at most `cap`), appended.
pub(crate) fn surface_points(shape: &Shape, spacing: f64, cap: usize, out: &mut Vec<[f64; 3]>) {
    surface_points_normals(shape, spacing, cap, out, None);
}

/// [`surface_points`], and with `normals` each point's outward unit normal (a
/// cuboid's face normal, a cylinder's radial direction; zero for an irregular
/// shape's cells and a degenerate member), appended in step.
pub(crate) fn surface_points_normals(
    shape: &Shape,
    spacing: f64,
    cap: usize,
    out: &mut Vec<[f64; 3]>,
    mut normals: Option<&mut Vec<[f64; 3]>>,
) {
    let along = |a: [f64; 3], b: [f64; 3]| -> f64 {
        ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
    };
    let mut push = |p: [f64; 3], n: [f64; 3]| {
        out.push(p);
        if let Some(v) = normals.as_deref_mut() {
            v.push(n);
        }
    };
    match shape {
        Shape::Cuboid(c) => {
            let Some([u, v, _]) = section_frame(c.a, c.b) else {
                push(c.a, [0.0; 3]);
                return;
            };
            let len = along(c.a, c.b);
            let per = 2.0 * (c.w + c.h);
            let (nl, np) = grid_counts(len, per, spacing, 4, cap);
            for i in 0..nl {
                let t = (i as f64 + 0.5) / nl as f64;
                let o = [0, 1, 2].map(|k| c.a[k] + t * (c.b[k] - c.a[k]));
                for j in 0..np {
                    // walk the rectangle's perimeter
                    let s = (j as f64 + 0.5) / np as f64 * per;
                    let (x, y) = rect_point(s, c.w, c.h);
                    let (nx, ny) = if s < c.w {
                        (0.0, -1.0)
                    } else if s < c.w + c.h {
                        (1.0, 0.0)
                    } else if s < 2.0 * c.w + c.h {
                        (0.0, 1.0)
                    } else {
                        (-1.0, 0.0)
                    };
                    push(
                        [0, 1, 2].map(|k| o[k] + x * u[k] + y * v[k]),
                        [0, 1, 2].map(|k| nx * u[k] + ny * v[k]),
                    );
                }
            }
        }
        Shape::Cylinder(c) => {
            let Some([u, v, _]) = section_frame(c.a, c.b) else {
                push(c.a, [0.0; 3]);
                return;
            };
            let len = along(c.a, c.b);
            let per = std::f64::consts::TAU * c.r;
            let (nl, np) = grid_counts(len, per, spacing, 6, cap);
            for i in 0..nl {
                let t = (i as f64 + 0.5) / nl as f64;
                let o = [0, 1, 2].map(|k| c.a[k] + t * (c.b[k] - c.a[k]));
                for j in 0..np {
                    let th = std::f64::consts::TAU * j as f64 / np as f64;
                    let (cs, sn) = (th.cos(), th.sin());
                    let (x, y) = (c.r * cs, c.r * sn);
                    push(
                        [0, 1, 2].map(|k| o[k] + x * u[k] + y * v[k]),
                        [0, 1, 2].map(|k| cs * u[k] + sn * v[k]),
                    );
                }
            }
        }
        Shape::Irregular(g) => {
            let e = g.bbox.extent();
            let cells = boundary_cells(g);
            let stride = cells.len().div_ceil(cap.max(1)).max(1);
            for c in cells.iter().step_by(stride) {
                let p = [0, 1, 2]
                    .map(|a| g.bbox.min[a] + (c[a] as f64 + 0.5) * e[a] / g.resolution[a] as f64);
                push(g.placement.apply(p), [0.0; 3]);
            }
        }
    }
}

/// Samples along an axis of length `len` and around a perimeter `per` at
/// `spacing`, at least 1 × `min_around`, at most about `cap` in all.
fn grid_counts(len: f64, per: f64, spacing: f64, min_around: usize, cap: usize) -> (usize, usize) {
    let nl = ((len / spacing).ceil() as usize).clamp(1, cap.max(1));
    let np = ((per / spacing).ceil() as usize).clamp(min_around, cap.max(min_around));
    if nl * np <= cap {
        return (nl, np);
    }
    let k = ((nl * np) as f64 / cap as f64).sqrt();
    (
        ((nl as f64 / k) as usize).max(1),
        ((np as f64 / k) as usize).max(min_around),
    )
}

/// The point at arc length `s` on the perimeter of a `w × h` rectangle centred at
/// the origin, in its `(u, v)` coordinates.
fn rect_point(s: f64, w: f64, h: f64) -> (f64, f64) {
    let (hw, hh) = (0.5 * w, 0.5 * h);
    if s < w {
        (-hw + s, -hh)
    } else if s < w + h {
        (hw, -hh + (s - w))
    } else if s < 2.0 * w + h {
        (hw - (s - w - h), hh)
    } else {
        (-hw, hh - (s - 2.0 * w - h))
    }
}

/// The surface points a shape gets at `spacing` ([`surface_points`] without making
/// them; an irregular shape counts its grid's boundary cells, at most the cap).
fn points_at(shape: &Shape, spacing: f64, irregular: usize) -> usize {
    let len = |a: [f64; 3], b: [f64; 3]| crate::node::norm([b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
    match shape {
        Shape::Cuboid(c) => {
            let (nl, np) = grid_counts(
                len(c.a, c.b),
                2.0 * (c.w + c.h),
                spacing,
                4,
                CAP_PER_COMPONENT,
            );
            nl * np
        }
        Shape::Cylinder(c) => {
            let (nl, np) = grid_counts(
                len(c.a, c.b),
                std::f64::consts::TAU * c.r,
                spacing,
                6,
                CAP_PER_COMPONENT,
            );
            nl * np
        }
        Shape::Irregular(_) => irregular,
    }
}

/// The spacing (local units) at which the components get about `target` surface
/// points in all: bisection on a log scale between 1e-3 and 10 (thin members get at
/// least 4 points around, so the count is not the area over the spacing squared).
fn spacing_for(comps: &[crate::Component], target: usize) -> f64 {
    let irregular = |sh: &Shape| -> usize {
        let mut v = Vec::new();
        surface_points(sh, 1.0, CAP_PER_COMPONENT, &mut v);
        v.len()
    };
    let irr: usize = comps
        .iter()
        .filter(|c| matches!(c.local, Shape::Irregular(_)))
        .map(|c| irregular(&c.local))
        .sum();
    let total = |s: f64| -> usize {
        comps
            .iter()
            .filter(|c| !matches!(c.local, Shape::Irregular(_)))
            .map(|c| points_at(&c.local, s, 0))
            .sum::<usize>()
            + irr
    };
    let (mut lo, mut hi) = (1e-3f64.ln(), 10f64.ln());
    if total(lo.exp()) <= target {
        return lo.exp();
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if total(mid.exp()) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi.exp()
}

/// Per-component cap on surface points.
const CAP_PER_COMPONENT: usize = 500;

/// Whether a leaf path lies in the subtree at `prefix` (tree-path syntax).
pub(crate) fn under(path: &str, prefix: &str) -> bool {
    prefix == crate::path::ROOT
        || path == prefix
        || (path.len() > prefix.len()
            && path.starts_with(prefix)
            && path.as_bytes()[prefix.len()] == b'/')
}

/// One assembled component of the current model: its leaf path, surface points and
/// their truncated distances to the cloud, summed.
struct Part {
    path: Arc<str>,
    /// Those the cameras see first ([`FitOptions::views`]; all without).
    points: Vec<[f64; 3]>,
    /// `points[..visible]` are on the model's side of the cost in full, the others
    /// at [`Visibility::hidden_weight`].
    visible: usize,
    /// The points' count on the model's side: `visible` + the hidden weight × the
    /// others.
    count: f64,
    /// The weight of each of the points (1 unless [`FitOptions::area_weighted`]).
    weight: f64,
    /// Their truncated distances to the cloud, summed and weighted.
    sum: f64,
}

/// The lateral area of a shape (an irregular one's boundary cells' mean face area
/// each), local units.
fn lateral_area(shape: &Shape) -> f64 {
    let len = |a: [f64; 3], b: [f64; 3]| crate::node::norm([b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
    match shape {
        Shape::Cuboid(c) => len(c.a, c.b) * 2.0 * (c.w + c.h),
        Shape::Cylinder(c) => len(c.a, c.b) * std::f64::consts::TAU * c.r,
        Shape::Irregular(g) => {
            let [nx, ny, nz] = g.resolution;
            let e = g.bbox.extent();
            let c = [e[0] / nx as f64, e[1] / ny as f64, e[2] / nz as f64];
            let face = (c[0] * c[1] + c[1] * c[2] + c[0] * c[2]) / 3.0;
            let l = g.placement.linear;
            let det = l[0][0] * (l[1][1] * l[2][2] - l[1][2] * l[2][1])
                - l[0][1] * (l[1][0] * l[2][2] - l[1][2] * l[2][0])
                + l[0][2] * (l[1][0] * l[2][1] - l[1][1] * l[2][0]);
            boundary_cells(g).len() as f64 * face * det.abs().powf(2.0 / 3.0)
        }
    }
}

/// The cost terms of the model without one subtree's components.
struct Base {
    /// Per cloud point: `min(distance to the remaining model, τ)`.
    d: Vec<f64>,
    sum_model: f64,
    /// The weight of the remaining model's points, summed.
    n_model: f64,
}

/// The radius of the grid that answers untruncated distances to the cloud where
/// it sees a point (local units; the KD-tree answers the farther ones).
const UNTRUNCATED_GRID: f64 = 0.25;

/// The thinned cloud: its KD-tree (distances not truncated) and, made when first
/// asked for, one grid per truncation radius (a fit uses a handful).
struct Cloud {
    index: PointIndex,
    grids: Mutex<Vec<(f64, Arc<RadiusIndex>)>>,
}

impl Cloud {
    fn new(points: &[[f64; 3]]) -> Result<Cloud> {
        let index = PointIndex::new(points)
            .map_err(|e| TreeError::invalid(crate::path::ROOT, format!("cloud: {e}")))?;
        Ok(Cloud {
            index,
            grids: Mutex::new(Vec::new()),
        })
    }

    fn points(&self) -> &[[f64; 3]] {
        self.index.points()
    }

    fn len(&self) -> usize {
        self.index.len()
    }

    /// The grid for distances truncated at `tau`, or for a `tau` that is not finite
    /// the grid at [`UNTRUNCATED_GRID`] (the KD-tree answers beyond it).
    fn truncated(&self, tau: f64) -> Option<Arc<RadiusIndex>> {
        let tau = if tau.is_finite() {
            tau
        } else {
            UNTRUNCATED_GRID
        };
        let mut grids = self.grids.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, g)) = grids.iter().find(|(t, _)| *t == tau) {
            return Some(g.clone());
        }
        let g = Arc::new(RadiusIndex::new(self.index.points(), tau).ok()?);
        grids.push((tau, g.clone()));
        Some(g)
    }

    /// `min(distance to the cloud, tau)`, from `grid` ([`Cloud::truncated`]) when
    /// there is one and it sees a point within its radius, else from the KD-tree.
    #[inline]
    fn distance(&self, grid: Option<&RadiusIndex>, q: &[f64; 3], tau: f64) -> f64 {
        match grid {
            Some(g) if tau <= g.radius() => g.distance(q),
            Some(g) => {
                let d = g.distance(q);
                if d < g.radius() {
                    d.min(tau)
                } else {
                    self.index.nearest(q).1.min(tau)
                }
            }
            None => self.index.nearest(q).1.min(tau),
        }
    }
}

/// The cloud's distances to the parts outside each node on a path from the fit's
/// scope: `(node path, distances)`, the scope first. The nodes are visited in
/// pre-order and a move changes only parts under the node moved, so while the
/// fit is inside a node's subtree the parts outside it stay as they were, and so
/// do the distances; a node's base needs only the parts between it and its
/// nearest ancestor on the path indexed.
struct Outside(Vec<(String, Vec<f64>)>);

/// The points of a candidate's parts for the cloud's side of the cost: their
/// truncated distances and their box (only a cloud point within a distance `d0`
/// of the box can come closer than `d0`).
struct Probe {
    near: Near,
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Probe {
    /// `None` when the parts have no points.
    fn new(parts: &[&Part], tau: f64) -> Option<Probe> {
        let pts: Vec<[f64; 3]> = parts
            .iter()
            .flat_map(|p| p.points.iter().copied())
            .collect();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &pts {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Some(Probe {
            near: Near::new(&pts, tau)?,
            lo,
            hi,
        })
    }

    /// `min(d0, distance from c to the points)` for a cloud point `c` at `d0` from
    /// the rest of the model: the points are asked only when `c` lies within `d0`
    /// of their box along every axis (with a margin of 1e-9 d0 for rounding).
    #[inline]
    fn lower(&self, c: &[f64; 3], d0: f64) -> f64 {
        let m = d0 * (1.0 + 1e-9);
        if d0 > 0.0 && (0..3).all(|k| c[k] >= self.lo[k] - m && c[k] <= self.hi[k] + m) {
            self.near.closer(c, d0)
        } else {
            d0
        }
    }
}

/// Distances to a set of model points truncated at `tau`: a grid, or the KD-tree
/// when `tau` is not finite; `None` for no points.
enum Near {
    Grid(RadiusIndex),
    Tree(PointIndex),
}

impl Near {
    fn new(points: &[[f64; 3]], tau: f64) -> Option<Near> {
        if points.is_empty() {
            return None;
        }
        if tau.is_finite() && tau > 0.0 {
            RadiusIndex::new(points, tau).ok().map(Near::Grid)
        } else {
            PointIndex::new(points).ok().map(Near::Tree)
        }
    }

    /// `min(distance, d0)` for a `d0` up to `tau` (`tau` itself: the truncated
    /// distance): whether the points come closer to `q` than `d0`, and how close
    /// (a grid reads fewer cells for a smaller `d0`).
    #[inline]
    fn closer(&self, q: &[f64; 3], d0: f64) -> f64 {
        match self {
            Near::Grid(g) => g.distance_within(q, d0),
            Near::Tree(t) => t.nearest(q).1.min(d0),
        }
    }
}

impl Base {
    /// The cloud's distances `d` with the sums of the parts of `model` that `keep`
    /// holds, taken in `model`'s order.
    fn of(model: &[Part], keep: impl Fn(&Part) -> bool, d: Vec<f64>) -> Base {
        Base {
            d,
            sum_model: model.iter().filter(|p| keep(p)).map(|p| p.sum).sum(),
            n_model: model
                .iter()
                .filter(|p| keep(p))
                .map(|p| p.weight * p.count)
                .sum(),
        }
    }
}

struct Fitter<'a> {
    cloud: &'a Cloud,
    component_cost: f64,
    spacing: f64,
    area_weighted: bool,
    assemble: AssembleOptions,
    /// [`FitOptions::bounds`]: a truncated model distance adds the point's distance
    /// to the box.
    bounds: Option<([f64; 3], [f64; 3])>,
    /// [`FitOptions::views`].
    views: Option<&'a Visibility>,
}

/// The distance from `q` to the box `[lo, hi]` (0 inside).
fn outside(q: &[f64; 3], (lo, hi): &([f64; 3], [f64; 3])) -> f64 {
    (0..3)
        .map(|k| (lo[k] - q[k]).max(q[k] - hi[k]).max(0.0).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn sum_chunks(v: Vec<f64>) -> f64 {
    v.iter().sum()
}

impl Fitter<'_> {
    /// The parts of `root` under `prefix` (all of them for the root path), or
    /// `None` when the tree does not assemble or a point is not finite.
    fn parts(&self, root: &Node, prefix: &str, tau: f64) -> Option<(Vec<Part>, usize)> {
        let (mut parts, n) = self.surfaces(root, prefix)?;
        let sums = self.sums(&parts, tau)?;
        for (p, s) in parts.iter_mut().zip(sums) {
            p.sum = s;
        }
        Some((parts, n))
    }

    /// [`Fitter::parts`] of a candidate with the [`Probe`] of its points for the
    /// cloud's side at `tau`, built while the model's side is summed.
    fn candidate(
        &self,
        root: &Node,
        prefix: &str,
        model_tau: f64,
        tau: f64,
    ) -> Option<(Vec<Part>, usize, Option<Probe>)> {
        let (mut parts, n) = self.surfaces(root, prefix)?;
        let (sums, probe) = rayon::join(
            || self.sums(&parts, model_tau),
            || Probe::new(&parts.iter().collect::<Vec<_>>(), tau),
        );
        for (p, s) in parts.iter_mut().zip(sums?) {
            p.sum = s;
        }
        Some((parts, n, probe))
    }

    /// The components of `root` under `prefix` with their surface points and
    /// weights (sums not yet taken), and the number of all components.
    fn surfaces(&self, root: &Node, prefix: &str) -> Option<(Vec<Part>, usize)> {
        let shapes = expand_local(root, &self.assemble).ok()?;
        let n = shapes.len();
        let mine: Vec<(Arc<str>, Shape)> = shapes
            .into_iter()
            .filter(|(p, _)| under(p, prefix))
            .map(|(p, s)| (Arc::from(&*p), s))
            .collect();
        let parts = mine
            .into_par_iter()
            .map(|(path, shape)| {
                let mut points = Vec::new();
                let visible = match self.views {
                    None => {
                        surface_points(&shape, self.spacing, CAP_PER_COMPONENT, &mut points);
                        points.len()
                    }
                    Some(views) => {
                        let mut normals = Vec::new();
                        surface_points_normals(
                            &shape,
                            self.spacing,
                            CAP_PER_COMPONENT,
                            &mut points,
                            Some(&mut normals),
                        );
                        // the seen points first, each side in its order
                        let (mut seen, hidden): (Vec<_>, Vec<_>) = points
                            .iter()
                            .zip(&normals)
                            .partition(|(p, n)| views.sees(p, n));
                        let k = seen.len();
                        seen.extend(hidden);
                        points = seen.into_iter().map(|(p, _)| *p).collect();
                        k
                    }
                };
                let weight = if self.area_weighted && !points.is_empty() {
                    let w = lateral_area(&shape) / (points.len() as f64 * self.spacing.powi(2));
                    if w.is_finite() && w > 0.0 {
                        w
                    } else {
                        1.0
                    }
                } else {
                    1.0
                };
                let hidden = self.views.map_or(1.0, Visibility::hidden_weight);
                let count = visible as f64 + hidden * (points.len() - visible) as f64;
                Part {
                    path,
                    points,
                    visible,
                    count,
                    weight,
                    sum: 0.0,
                }
            })
            .collect();
        Some((parts, n))
    }

    /// Each part's weighted sum of its points' distances to the cloud truncated at
    /// `tau`; `None` when a point is not finite.
    fn sums(&self, parts: &[Part], tau: f64) -> Option<Vec<f64>> {
        let grid = self.cloud.truncated(tau);
        let hidden = self.views.map_or(1.0, Visibility::hidden_weight);
        parts
            .par_iter()
            .map(|p| {
                p.points
                    .iter()
                    .all(|q| q.iter().all(|x| x.is_finite()))
                    .then(|| {
                        // a point no camera sees costs its distance at the hidden
                        // weight (its distance to the box in full)
                        p.weight
                            * p.points
                                .iter()
                                .enumerate()
                                .map(|(i, q)| {
                                    let d = if i < p.visible {
                                        self.cloud.distance(grid.as_deref(), q, tau)
                                    } else if hidden > 0.0 {
                                        hidden * self.cloud.distance(grid.as_deref(), q, tau)
                                    } else {
                                        0.0
                                    };
                                    match &self.bounds {
                                        Some(b) if tau.is_finite() => d + outside(q, b),
                                        _ => d,
                                    }
                                })
                                .sum::<f64>()
                    })
            })
            .collect()
    }

    /// All parts of `root` and its whole cost: the model's distances truncated at
    /// `model_tau`, the cloud's at `tau`.
    fn total(&self, root: &Node, model_tau: f64, tau: f64) -> Option<(Vec<Part>, f64)> {
        let (parts, n) = self.parts(root, crate::path::ROOT, model_tau)?;
        let c = self.cost(
            &self.base(&[], None, tau),
            &parts.iter().collect::<Vec<_>>(),
            n,
            tau,
        );
        Some((parts, c))
    }

    /// The cost terms of `model` without the parts under `prefix` (`None`: all).
    fn base(&self, model: &[Part], prefix: Option<&str>, tau: f64) -> Base {
        let keep = |p: &Part| prefix.is_none_or(|x| !under(&p.path, x));
        let pts: Vec<[f64; 3]> = model
            .iter()
            .filter(|p| keep(p))
            .flat_map(|p| p.points.iter().copied())
            .collect();
        let d = match Near::new(&pts, tau) {
            Some(near) => self
                .cloud
                .points()
                .par_iter()
                .map(|c| near.closer(c, tau))
                .collect(),
            None => vec![tau; self.cloud.len()],
        };
        Base::of(model, keep, d)
    }

    /// The cloud's distances (truncated at `tau`) to the parts of `model` under
    /// `scope` but not under `prefix`, which lies inside it, and to the parts
    /// outside `scope`, given as `outside`: only the parts between are indexed.
    fn distances_within(
        &self,
        model: &[Part],
        prefix: &str,
        scope: &str,
        outside: &[f64],
        tau: f64,
    ) -> Vec<f64> {
        let inner: Vec<&Part> = model
            .iter()
            .filter(|p| !under(&p.path, prefix) && under(&p.path, scope))
            .collect();
        match Probe::new(&inner, tau) {
            Some(probe) => self
                .cloud
                .points()
                .par_iter()
                .zip(outside)
                .map(|(c, &d0)| probe.lower(c, d0))
                .collect(),
            None => outside.to_vec(),
        }
    }

    /// [`Fitter::base`] without the parts under `prefix`, from the cloud's
    /// distances to the parts outside its ancestors ([`Outside`]). The same numbers:
    /// a minimum is exact, and the sums are taken over `model` in its order.
    fn base_along(&self, model: &[Part], prefix: &str, chain: &mut Outside, tau: f64) -> Base {
        // the scope, first, is an ancestor of every node the fit moves
        while !under(prefix, chain.0.last().map_or(crate::path::ROOT, |c| &c.0)) {
            chain.0.pop();
        }
        while let Some((a, d_a)) = chain.0.last().filter(|(a, _)| a != prefix) {
            // the child of `a` on the way to `prefix`
            let rest = if a == crate::path::ROOT {
                &prefix[1..]
            } else {
                &prefix[a.len() + 1..]
            };
            let next = crate::path::child(a, rest.split('/').next().unwrap_or(rest));
            let d = self.distances_within(model, &next, a, d_a, tau);
            chain.0.push((next, d));
        }
        let d = chain.0.last().map(|c| c.1.clone()).unwrap_or_default();
        Base::of(model, |p| !under(&p.path, prefix), d)
    }

    /// `J` of `base` plus `parts` (the subtree's components of a candidate), with
    /// the parsimony term of `components` in all.
    fn cost(&self, base: &Base, parts: &[&Part], components: usize, tau: f64) -> f64 {
        self.cost_probe(
            base,
            parts,
            Probe::new(parts, tau).as_ref(),
            components,
            tau,
        )
    }

    /// [`Fitter::cost`] with the parts' [`Probe`] at `tau` given (`None`: no points).
    fn cost_probe(
        &self,
        base: &Base,
        parts: &[&Part],
        probe: Option<&Probe>,
        components: usize,
        tau: f64,
    ) -> f64 {
        let nm = base.n_model + parts.iter().map(|p| p.weight * p.count).sum::<f64>();
        let model_term = if nm <= 0.0 {
            tau
        } else {
            (base.sum_model + parts.iter().map(|p| p.sum).sum::<f64>()) / nm
        };
        let cloud_sum = match probe {
            Some(probe) => sum_chunks(
                self.cloud
                    .points()
                    .par_chunks(512)
                    .zip(base.d.par_chunks(512))
                    .map(|(cs, ds)| cs.iter().zip(ds).map(|(c, &d0)| probe.lower(c, d0)).sum())
                    .collect(),
            ),
            None => base.d.iter().sum(),
        };
        let n = self.cloud.len() as f64;
        model_term + cloud_sum / n + self.component_cost * tau * components as f64 / n
    }
}

/// The fit's cost `J` of trees against one cloud at the final truncation and a fixed
/// spacing (what [`FitReport::cost_after`] reports), for structural edits.
pub(crate) struct CostModel {
    cloud: Cloud,
    spacing: f64,
    component_cost: f64,
    area_weighted: bool,
    assemble: AssembleOptions,
    bounds: Option<([f64; 3], [f64; 3])>,
    tau: f64,
    /// Truncation of the model-to-cloud distances (`tau` unless set apart).
    model_tau: f64,
    views: Option<Arc<Visibility>>,
}

impl CostModel {
    /// The cloud thinned as [`fit_to_points`] thins it; `tau` the truncation.
    pub(crate) fn new(
        points: &[[f64; 3]],
        opts: &FitOptions,
        spacing: f64,
        tau: f64,
    ) -> Result<Self> {
        let stride = points.len().div_ceil(opts.cloud_points.max(1)).max(1);
        let cloud: Vec<[f64; 3]> = points.iter().step_by(stride).copied().collect();
        Ok(CostModel {
            cloud: Cloud::new(&cloud)?,
            spacing,
            component_cost: opts.component_cost,
            area_weighted: opts.area_weighted,
            assemble: opts.assemble,
            bounds: opts.bounds,
            tau,
            model_tau: tau.max(opts.model_truncate),
            views: opts.views.clone(),
        })
    }

    /// The same cost with the model's distances to the cloud not truncated: a part
    /// far from every point costs all its distance (the cloud's distances stay
    /// truncated, so stray cloud points cannot pull the model out).
    pub(crate) fn with_model_untruncated(mut self) -> Self {
        self.model_tau = f64::INFINITY;
        self
    }

    pub(crate) fn spacing(&self) -> f64 {
        self.spacing
    }

    /// The thinned cloud the cost is taken over (the order of
    /// [`CostModel::cost_and_distances`]'s distances).
    pub(crate) fn points(&self) -> &[[f64; 3]] {
        self.cloud.points()
    }

    fn fitter(&self) -> Fitter<'_> {
        Fitter {
            cloud: &self.cloud,
            component_cost: self.component_cost,
            spacing: self.spacing,
            area_weighted: self.area_weighted,
            assemble: self.assemble,
            bounds: self.bounds,
            views: self.views.as_deref(),
        }
    }

    /// `J` of `root`; `None` when it does not assemble.
    pub(crate) fn cost(&self, root: &Node) -> Option<f64> {
        self.fitter()
            .total(root, self.model_tau, self.tau)
            .map(|(_, c)| c)
    }

    /// `J` of `root` and, per (thinned) cloud point, its distance to the model
    /// truncated at the cost's `τ`; `None` when it does not assemble.
    pub(crate) fn cost_and_distances(&self, root: &Node) -> Option<(f64, Vec<f64>)> {
        let f = self.fitter();
        let (parts, n) = f.parts(root, crate::path::ROOT, self.model_tau)?;
        let base = f.base(&parts, None, self.tau);
        let c = f.cost(&base, &[], n, self.tau);
        Some((c, base.d))
    }

    /// For each of `prefixes`, `J` of `root` without the components under it (one
    /// at a time; the tree itself is not changed) and the fraction of cloud points
    /// it alone explains: within `within` of the model `reference` (per-point
    /// distances, [`CostModel::cost_and_distances`]) and farther without it.
    /// `None` when the tree does not assemble.
    pub(crate) fn without_each(
        &self,
        root: &Node,
        prefixes: &[String],
        reference: &[f64],
        within: f64,
    ) -> Option<Vec<(f64, f64)>> {
        let f = self.fitter();
        let (parts, n) = f.parts(root, crate::path::ROOT, self.model_tau)?;
        Some(
            prefixes
                .iter()
                .map(|q| {
                    let gone = parts.iter().filter(|p| under(&p.path, q)).count();
                    let base = f.base(&parts, Some(q), self.tau);
                    let lost = unexplained(reference, &base.d, within);
                    (f.cost(&base, &[], n - gone, self.tau), lost)
                })
                .collect(),
        )
    }
}

/// The fraction of points within `within` of a model by `before` (per-point
/// distances) that lie farther than that by `after`.
pub(crate) fn unexplained(before: &[f64], after: &[f64], within: f64) -> f64 {
    if before.is_empty() {
        return 0.0;
    }
    let n = before
        .iter()
        .zip(after)
        .filter(|(b, a)| **b <= within && **a > within)
        .count();
    n as f64 / before.len() as f64
}

/// Fits the numbers of `root` (bridge-local frame) to `points` (the same frame) and
/// returns what changed; see the module docs. Deterministic (the cloud is thinned
/// by index, sums are taken in a fixed order). The structure is never changed and
/// the cost never rises: a tree that cannot be improved comes back as it was.
///
/// Errors: no points, a non-finite point, or a tree that does not assemble.
pub fn fit_to_points(root: &mut Node, points: &[[f64; 3]], opts: &FitOptions) -> Result<FitReport> {
    fit_scoped(root, points, opts, crate::path::ROOT, None, &[])
}

/// [`fit_to_points`] with the translations at `keep` (tree paths, e.g. `"/0/s/0"`)
/// keeping their copy counts and steps (their directions, sags and copies' numbers
/// still move): rows whose count and step were read from the cloud itself (a deck's
/// panels from its strip, a fan's stays from the points above the deck), which the
/// fit's count moves would otherwise take elsewhere. On the 100 synthetic test
/// bridges fitted as recon fits them, a panel row of 109 and a fan of 29 stays,
/// right as set, came out of the fit with 31 and 14 (bridge 2000000), and the fitted
/// models' component counts a median 44 % off (none within 2 %) where the set
/// trees' were 0.7 % off. A path that names a shape leaf keeps all its numbers (a
/// block placed from the cloud, as an abutment buried in its embankment, which the
/// fit would shrink to the part the cloud shows); one that names a reflection keeps
/// its plane (a mirror plane read from the cloud's symmetry); a leaf's path followed
/// by [`KEEP_HEIGHT`] keeps its vertical place and size (a tower's height read from
/// the box), followed by [`KEEP_ALONG`] its place and size along the bridge; a path that
/// names none of these keeps nothing.
pub fn fit_to_points_keeping(
    root: &mut Node,
    points: &[[f64; 3]],
    opts: &FitOptions,
    keep: &[String],
) -> Result<FitReport> {
    fit_scoped(root, points, opts, crate::path::ROOT, None, keep)
}

/// [`fit_to_points`] moving only the numbers of the subtree at `prefix` (a tree
/// path); the cost is still that of the whole tree. `spacing` (local units) fixes
/// the model's surface-point spacing, so that costs of different trees are
/// comparable (pass an earlier [`FitReport::spacing`]); `None` chooses it from the
/// tree as [`fit_to_points`] does. The translations at `keep` keep their counts and
/// steps ([`fit_to_points_keeping`]). Errors also when `prefix` names no node.
pub fn fit_subtree(
    root: &mut Node,
    points: &[[f64; 3]],
    prefix: &str,
    spacing: Option<f64>,
    opts: &FitOptions,
    keep: &[String],
) -> Result<FitReport> {
    if root.at(prefix).is_none() {
        return Err(TreeError::invalid(prefix, "no node at this path to fit"));
    }
    if let Some(s) = spacing.filter(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(TreeError::invalid(
            prefix,
            format!("surface spacing must be > 0, got {s}"),
        ));
    }
    fit_scoped(root, points, opts, prefix, spacing, keep)
}

fn fit_scoped(
    root: &mut Node,
    points: &[[f64; 3]],
    opts: &FitOptions,
    scope: &str,
    spacing: Option<f64>,
    keep: &[String],
) -> Result<FitReport> {
    if points.is_empty() {
        return Err(TreeError::invalid(
            crate::path::ROOT,
            "fitting needs at least one cloud point",
        ));
    }
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !(positive(opts.truncate)
        && positive(opts.truncate_start)
        && positive(opts.step)
        && opts.component_cost.is_finite()
        && opts.component_cost >= 0.0
        && opts.max_spacing > 0.0
        && opts.max_section_growth >= 1.0
        && opts.model_truncate >= 0.0
        && opts.min_row_fill.is_finite()
        && opts.min_row_fill >= 0.0)
    {
        return Err(TreeError::invalid(
            crate::path::ROOT,
            format!(
                "fit options need truncate, truncate_start, step and max_spacing > 0, \
                 component_cost >= 0, max_section_growth >= 1, model_truncate >= 0 and a \
                 finite min_row_fill >= 0, got truncate {}, truncate_start {}, step {}, \
                 max_spacing {}, component_cost {}, max_section_growth {}, model_truncate {}, \
                 min_row_fill {}",
                opts.truncate,
                opts.truncate_start,
                opts.step,
                opts.max_spacing,
                opts.component_cost,
                opts.max_section_growth,
                opts.model_truncate,
                opts.min_row_fill
            ),
        ));
    }
    let stride = points.len().div_ceil(opts.cloud_points.max(1)).max(1);
    let cloud: Vec<[f64; 3]> = points.iter().step_by(stride).copied().collect();
    let index = Cloud::new(&cloud)?;
    // the points the period and fill moves read (evenly thinned, so their work stays
    // bounded on a cloud of millions; 200k still resolve a period of a few cells)
    let slab_stride = points.len().div_ceil(SLAB_POINTS).max(1);
    let slab_cloud: Vec<[f64; 3]> = points.iter().step_by(slab_stride).copied().collect();
    let given = root.clone();
    if let Some((lo, hi)) = &opts.bounds {
        let mut clamped = root.clone();
        if clamp_leaves(&mut clamped, lo, hi) > 0 && clamped.validate().is_ok() {
            *root = clamped;
        }
    }
    let first = assemble(root, &LocalFrame::default(), &opts.assemble)?;
    let spacing = spacing
        .unwrap_or_else(|| spacing_for(&first, opts.surface_points.max(1)).min(opts.max_spacing));
    // a fit may at most quadruple the model (plus 1000): count moves stay affordable
    let cap = (4 * first.len() as u64 + 1000).min(opts.assemble.max_components);
    let fitter = Fitter {
        cloud: &index,
        component_cost: opts.component_cost,
        spacing,
        area_weighted: opts.area_weighted,
        assemble: AssembleOptions {
            max_components: cap,
            ..opts.assemble
        },
        bounds: opts.bounds,
        views: opts.views.as_deref(),
    };
    let no_assembly =
        || TreeError::invalid(crate::path::ROOT, "the tree does not assemble for fitting");
    let model_tau = |tau: f64| tau.max(opts.model_truncate);
    let full = |root: &Node, tau: f64| fitter.total(root, model_tau(tau), tau);
    let (_, cost0) = full(&given, opts.truncate).ok_or_else(no_assembly)?;
    let n0 = component_count(&given) as usize;
    // no kept row may come to overlap more than min_row_fill allows, or more than
    // given (the others: no floor)
    let fill_floor: Vec<f64> = row_fill_paths(&given)
        .into_iter()
        .map(|(path, f)| {
            if keep.contains(&path) {
                f.min(opts.min_row_fill) * (1.0 - 1e-9)
            } else {
                f64::NEG_INFINITY
            }
        })
        .collect();
    let mut report = FitReport {
        cost_before: cost0,
        cost_after: cost0,
        evaluations: 1,
        accepted: 0,
        cloud_points: cloud.len(),
        spacing,
        surface_points: 0,
        components_before: n0,
        components_after: n0,
    };
    let handles: Vec<(usize, String, Param)> = {
        let mut nodes = Vec::new();
        preorder_paths(root, crate::path::ROOT, &mut nodes);
        nodes
            .into_iter()
            .enumerate()
            .filter(|(_, (path, _))| under(path, scope))
            .flat_map(|(i, (path, n))| {
                let kept = keep.contains(&path);
                // a kept leaf keeps every number (it was read from the cloud), one
                // kept in height its vertical ones
                let leaf = matches!(n, Node::Shape(_));
                let height = leaf
                    && keep
                        .iter()
                        .any(|k| k.strip_suffix(KEEP_HEIGHT) == Some(path.as_str()));
                let along = leaf
                    && keep
                        .iter()
                        .any(|k| k.strip_suffix(KEEP_ALONG) == Some(path.as_str()));
                params_of(n)
                    .into_iter()
                    .filter(move |p| {
                        !(kept
                            && (leaf
                                || matches!(
                                    p,
                                    Param::Period
                                        | Param::Count
                                        | Param::CountSpan
                                        | Param::Step(_)
                                        | Param::Offset
                                )))
                            && !(height
                                && matches!(
                                    p,
                                    Param::Shift(2)
                                        | Param::Scale(2)
                                        | Param::Coord(2)
                                        | Param::Coord(5)
                                ))
                            && !(along
                                && matches!(
                                    p,
                                    Param::Shift(0)
                                        | Param::Scale(0)
                                        | Param::Coord(0)
                                        | Param::Coord(3)
                                ))
                    })
                    .map(move |p| (i, path.clone(), p))
            })
            .collect()
    };
    // the largest section size each leaf may reach (pre-order index)
    let section_cap: Vec<f64> = {
        let mut nodes = Vec::new();
        preorder_paths(&given, crate::path::ROOT, &mut nodes);
        let width = opts.bounds.map_or(f64::INFINITY, |(lo, hi)| hi[1] - lo[1]);
        nodes
            .iter()
            .map(|(_, n)| {
                section_size(n)
                    .filter(|_| opts.max_section_growth.is_finite())
                    .map_or(f64::INFINITY, |m| {
                        (opts.max_section_growth * m).min(width.max(m))
                    })
            })
            .collect()
    };
    // translations whose step a period of the cloud set (pre-order index): their
    // step, span and direction are measured, and the coarse rounds' blur would
    // trade them for fewer copies; copies are still added or removed at the ends
    let mut periodic = vec![false; section_cap.len()];
    let tau_of =
        |round: usize| (opts.truncate_start * 0.5f64.powi(round as i32)).max(opts.truncate);
    'rounds: for round in 0..opts.rounds {
        let s = 0.5f64.powi(round as i32);
        let tau = tau_of(round);
        let (mut model, _) = fitter
            .parts(root, crate::path::ROOT, model_tau(tau))
            .ok_or_else(no_assembly)?;
        report.evaluations += 1;
        // the cloud's distances to the parts outside the scope (they do not change
        // in a round), then outside each ancestor of the nodes visited
        let mut outside = Outside(vec![(
            scope.to_string(),
            fitter.base(&model, Some(scope), tau).d,
        )]);
        let mut current: Option<(usize, Base, f64)> = None;
        for (node, prefix, param) in &handles {
            let (node, param) = (*node, *param);
            if periodic[node] && matches!(param, Param::Step(_) | Param::CountSpan | Param::Dir(_))
            {
                continue;
            }
            if matches!(param, Param::Coord(_)) && round < 1 {
                // whole members first; single endpoints once they are near
                continue;
            }
            if current.as_ref().is_none_or(|c| c.0 != node) {
                let base = fitter.base_along(&model, prefix, &mut outside, tau);
                let own: Vec<&Part> = model.iter().filter(|p| under(&p.path, prefix)).collect();
                let best = fitter.cost(&base, &own, model.len(), tau);
                current = Some((node, base, best));
            }
            let Some((_, base, best)) = current.as_mut() else {
                continue;
            };
            // one candidate: evaluated incrementally against `base`
            let try_cand = |cand: Node,
                            report: &mut FitReport,
                            best: f64|
             -> Option<(Node, Vec<Part>, usize, f64)> {
                report.evaluations += 1;
                if opts.min_row_fill > 0.0
                    && !keep.is_empty()
                    && row_fills(&cand)
                        .iter()
                        .zip(&fill_floor)
                        .any(|(f, lo)| f < lo)
                {
                    return None;
                }
                let (parts, n, probe) = fitter.candidate(&cand, prefix, model_tau(tau), tau)?;
                let c = fitter.cost_probe(
                    base,
                    &parts.iter().collect::<Vec<_>>(),
                    probe.as_ref(),
                    n,
                    tau,
                );
                (c < best - 1e-12).then_some((cand, parts, n, c))
            };
            let accept = |(cand, parts, n, c): (Node, Vec<Part>, usize, f64),
                          root: &mut Node,
                          model: &mut Vec<Part>,
                          report: &mut FitReport,
                          best: &mut f64| {
                *root = cand;
                model.retain(|p| !under(&p.path, prefix));
                model.extend(parts);
                report.accepted += 1;
                report.components_after = n;
                *best = c;
            };
            if param == Param::Period {
                let mut seen = 0;
                let Some(Node::Similar(
                    _,
                    SimilarParams::Translate1D {
                        count,
                        distance,
                        dir,
                        ..
                    },
                )) = node_mut(root, node, &mut seen)
                else {
                    continue;
                };
                let (c, step) = (*count, *distance);
                let n = crate::node::norm(*dir);
                let u = [dir[0] / n, dir[1] / n, dir[2] / n];
                if c < 2 || n.is_nan() || n <= crate::MIN_DIR_NORM {
                    continue;
                }
                // along the decoded direction, and along the box axis nearest to it
                // when that is another (a direction a tenth of a radian off smears
                // a deck's panels into one another)
                let k = (0..3)
                    .max_by(|&a, &b| u[a].abs().total_cmp(&u[b].abs()))
                    .unwrap_or(0);
                let mut axis = [0.0; 3];
                axis[k] = u[k].signum();
                let mut dirs = vec![u];
                if u[k].abs() < 1.0 - 1e-9 && u[k].abs().acos() <= 0.35 {
                    dirs.push(axis);
                }
                for e in dirs {
                    let region = model
                        .iter()
                        .filter(|p| under(&p.path, prefix))
                        .flat_map(|p| p.points.iter());
                    let found = Slab::new(&slab_cloud, e, region).and_then(|s| period(&s, step));
                    // a period within 3 % of the decoded step along it: the step
                    // moves refine that
                    let near = |p: f64| e == u && (p / step - 1.0).abs() < 0.03;
                    if let Some(period) = found.filter(|&p| !near(p)) {
                        let span = (f64::from(c - 1) * step / period).round() as u32 + 1;
                        let mut counts = vec![c, span.clamp(2, MAX_COPIES)];
                        counts.dedup();
                        for &k in &counts {
                            for phase in [0.0, 0.25, -0.25, 0.5] {
                                if report.evaluations >= opts.max_evaluations {
                                    break 'rounds;
                                }
                                let mut cand = root.clone();
                                let mut seen = 0;
                                let Some(Node::Similar(
                                    child,
                                    SimilarParams::Translate1D {
                                        count,
                                        distance,
                                        dir,
                                    },
                                )) = node_mut(&mut cand, node, &mut seen)
                                else {
                                    break;
                                };
                                *count = k;
                                *distance = period;
                                *dir = [e[0] * n, e[1] * n, e[2] * n];
                                // the row's middle stays, then the phase
                                let (was, now) = (
                                    0.5 * f64::from(c - 1) * step,
                                    0.5 * f64::from(k - 1) * period,
                                );
                                let d = phase * period - now;
                                shift_subtree(
                                    child,
                                    [
                                        was * u[0] + d * e[0],
                                        was * u[1] + d * e[1],
                                        was * u[2] + d * e[2],
                                    ],
                                );
                                if let Some(hit) = try_cand(cand, &mut report, *best) {
                                    accept(hit, root, &mut model, &mut report, best);
                                    periodic[node] = true;
                                }
                            }
                        }
                    }
                }
                continue;
            }
            if matches!(param, Param::Count | Param::CountSpan) {
                // a copy count is searched over a range at once: one more or one
                // fewer copy rarely helps when every copy sits between two posts
                let mut seen = 0;
                let Some(Node::Similar(_, p)) = node_mut(root, node, &mut seen) else {
                    continue;
                };
                // keeping the step, copies are added or removed at the end, or at
                // the start (the subtree moves by the steps added, a translate-1D's)
                let c = p.copies();
                // (the whole range at the start too doubled the most expensive
                // evaluations, a deck row's, and the 5M-point benchmark's fit took 9 s
                // more; the fills below reach the start)
                let mut tries: Vec<(u32, bool)> = count_candidates(c)
                    .into_iter()
                    .map(|n| (n, false))
                    .collect();
                match (param, &*p) {
                    (Param::Count, SimilarParams::Translate1D { distance, dir, .. }) => {
                        // and the row grown (or cut) to where the cloud in its
                        // cross-section ends, at either end
                        let n = crate::node::norm(*dir);
                        let u = [dir[0] / n, dir[1] / n, dir[2] / n];
                        let own = || {
                            model
                                .iter()
                                .filter(|p| under(&p.path, prefix))
                                .flat_map(|p| p.points.iter())
                        };
                        let (r0, r1) = own()
                            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                                (a.min(dot(u, *p)), b.max(dot(u, *p)))
                            });
                        let step = *distance;
                        if let Some((t0, t1)) =
                            Slab::new(&slab_cloud, u, own()).and_then(|s| s.extent())
                        {
                            if r0.is_finite() && step > 1e-9 && n > crate::MIN_DIR_NORM {
                                let fits = |x: f64| (x / step).floor();
                                let to_end = fits(t1 - r1) as i64;
                                let to_start = fits(r0 - t0) as i64;
                                for (more, at_start) in [(to_end, false), (to_start, true)] {
                                    let m = i64::from(c) + more;
                                    if more != 0 && (1..=i64::from(MAX_COPIES)).contains(&m) {
                                        tries.push((m as u32, at_start));
                                    }
                                }
                            }
                        }
                    }
                    _ => tries.retain(|&(_, at_start)| !at_start),
                }
                let mut seen_tries = Vec::new();
                tries.retain(|t| {
                    let new = !seen_tries.contains(t);
                    seen_tries.push(*t);
                    new
                });
                for (n, at_start) in tries {
                    {
                        if report.evaluations >= opts.max_evaluations {
                            break 'rounds;
                        }
                        let mut cand = root.clone();
                        let mut seen = 0;
                        let Some(Node::Similar(child, p)) = node_mut(&mut cand, node, &mut seen)
                        else {
                            break;
                        };
                        let c = p.copies();
                        if !set_count(p, n, param == Param::CountSpan) {
                            continue;
                        }
                        if at_start {
                            let Some((d, _)) = crate::assemble::translation_moves(p, 1) else {
                                continue;
                            };
                            let k = f64::from(c) - f64::from(n);
                            shift_subtree(child, [k * d[0], k * d[1], k * d[2]]);
                        }
                        if let Some(hit) = try_cand(cand, &mut report, *best) {
                            accept(hit, root, &mut model, &mut report, best);
                        }
                    }
                }
                continue;
            }
            // try both directions; keep going in the better one while it helps
            for up in [true, false] {
                let mut steps = 0;
                loop {
                    if report.evaluations >= opts.max_evaluations {
                        break 'rounds;
                    }
                    let mut cand = root.clone();
                    let mut seen = 0;
                    let Some(n) = node_mut(&mut cand, node, &mut seen) else {
                        break;
                    };
                    if !apply(n, param, up, s, opts.step) {
                        break;
                    }
                    if up
                        && matches!(param, Param::Width | Param::Height | Param::Radius)
                        && section_size(n).is_some_and(|m| m > section_cap[node])
                    {
                        break;
                    }
                    match try_cand(cand, &mut report, *best) {
                        Some(hit) => {
                            accept(hit, root, &mut model, &mut report, best);
                            steps += 1;
                            if steps >= 8 {
                                break;
                            }
                        }
                        None => break,
                    }
                }
                if steps > 0 {
                    break;
                }
            }
        }
    }
    let (parts, after) = full(root, opts.truncate).ok_or_else(no_assembly)?;
    report.surface_points = parts.iter().map(|p| p.points.len()).sum();
    report.evaluations += 1;
    report.cost_after = after;
    if report.cost_after > report.cost_before {
        // a coarse round's gain that the final τ does not see: keep the given tree
        *root = given;
        report.cost_after = report.cost_before;
        report.components_after = report.components_before;
    } else {
        report.components_after = component_count(root) as usize;
    }
    Ok(report)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::node::Leaf;
    use bridgerecon_geom::{Cuboid, Cylinder};

    fn cuboid(a: [f64; 3], b: [f64; 3], w: f64, h: f64) -> Node {
        Node::Shape(Leaf::from(Shape::Cuboid(Cuboid { a, b, w, h })))
    }

    /// A deck slab and a row of 9 posts; the truth's own surface points as the cloud.
    fn truth() -> Node {
        let deck = cuboid([-2.0, 0.0, 0.0], [2.0, 0.0, 0.0], 0.6, 0.05);
        let post = Node::Shape(Leaf::from(Shape::Cylinder(Cylinder {
            a: [-2.0, 0.25, 0.025],
            b: [-2.0, 0.25, 0.4],
            r: 0.02,
        })));
        let row = Node::similar(
            post,
            SimilarParams::Translate1D {
                count: 9,
                distance: 0.5,
                dir: [1.0, 0.0, 0.0],
            },
        );
        Node::split(deck, row)
    }

    /// Surface points of a tree's components at `spacing`, uncapped.
    fn points_of(root: &Node, spacing: f64) -> Vec<[f64; 3]> {
        let comps = assemble(root, &LocalFrame::default(), &AssembleOptions::exact()).unwrap();
        let mut pts = Vec::new();
        for c in &comps {
            surface_points(&c.local, spacing, 100_000, &mut pts);
        }
        pts
    }

    fn cloud_of(root: &Node) -> Vec<[f64; 3]> {
        points_of(root, 0.01)
    }

    /// A beam's cloud holds its top face only (what cameras above see). Every point
    /// of its surface counting, the fit thins the beam towards that face; with the
    /// cameras' visibility its sides and underside, facing away from them, leave the
    /// model's side of the cost and the beam keeps its section.
    #[test]
    fn surfaces_the_cameras_cannot_see_leave_the_model_side() {
        use bridgerecon_geom::{Camera, CameraModel, Image};
        let beam = || {
            Node::shape(Shape::Cuboid(Cuboid {
                a: [-1.0, 0.0, 0.0],
                b: [1.0, 0.0, 0.0],
                w: 0.1,
                h: 0.1,
            }))
        };
        let top: Vec<[f64; 3]> = (0..201)
            .flat_map(|i| {
                (0..11).map(move |j| [-1.0 + 0.01 * i as f64, -0.05 + 0.01 * j as f64, 0.05])
            })
            .collect();
        let cam = Camera::new(
            1,
            CameraModel::Pinhole,
            400,
            300,
            vec![150.0, 150.0, 200.0, 150.0],
        )
        .expect("camera");
        let images: Vec<(Camera, Image)> = [[-0.3, 0.0, 4.0], [0.3, 0.0, 4.0]]
            .iter()
            .map(|&c| {
                let im = Image::look_at(1, 1, "v", c, [0.0; 3], [0.0, 1.0, 0.0]).expect("pose");
                (cam.clone(), im)
            })
            .collect();
        let refs: Vec<(&Camera, &Image)> = images.iter().map(|(c, i)| (c, i)).collect();
        let views = Visibility::new(
            &refs,
            &LocalFrame::default(),
            &top,
            &crate::VisibilityOptions {
                hidden_weight: 0.0,
                ..crate::VisibilityOptions::default()
            },
        )
        .expect("views");
        let section = |n: &Node| match n {
            Node::Shape(Leaf {
                shape: Shape::Cuboid(c),
                ..
            }) => (c.w * c.h).sqrt(),
            _ => panic!(),
        };
        let mut plain = beam();
        fit_to_points(&mut plain, &top, &FitOptions::default()).expect("plain fit");
        let mut seen = beam();
        let opts = FitOptions {
            views: Some(Arc::new(views)),
            ..FitOptions::default()
        };
        let r = fit_to_points(&mut seen, &top, &opts).expect("fit with views");
        assert!(section(&plain) < 0.06, "plain: {plain:?}");
        assert!(section(&seen) > 0.08, "with views: {seen:?} {r:?}");
    }

    fn posts(root: &Node) -> (u32, f64, f64, f64) {
        let Node::Split(deck, row) = root else {
            panic!()
        };
        let Node::Shape(Leaf {
            shape: Shape::Cuboid(d),
            ..
        }) = &**deck
        else {
            panic!()
        };
        let Node::Similar(
            post,
            SimilarParams::Translate1D {
                count, distance, ..
            },
        ) = &**row
        else {
            panic!()
        };
        let Node::Shape(Leaf {
            shape: Shape::Cylinder(c),
            ..
        }) = &**post
        else {
            panic!()
        };
        (*count, *distance, c.r, d.w)
    }

    /// A wrong count (7 posts over the same span), a fat post and a narrow deck are
    /// fitted back to the truth: the count exactly, sizes within a step.
    /// A node's base from the chain of distances outside its ancestors is the base
    /// made directly, to the bit, for every node of a tree in pre-order (a fit of
    /// the whole tree and of a subtree), at a truncation where the distances vary.
    #[test]
    fn bases_along_the_chain_are_the_direct_bases() {
        let cloud_pts = cloud_of(&truth());
        let cloud = Cloud::new(&cloud_pts).unwrap();
        let fitter = Fitter {
            cloud: &cloud,
            component_cost: 1.0,
            spacing: 0.02,
            area_weighted: false,
            assemble: AssembleOptions::default(),
            bounds: None,
            views: None,
        };
        // the truth beside two slabs a little off the deck, one of them under a split
        let tree = Node::split(
            Node::split(
                cuboid([-1.0, 0.1, 0.08], [1.0, 0.1, 0.08], 0.3, 0.04),
                Node::split(
                    cuboid([0.0, -0.3, 0.2], [1.5, -0.3, 0.2], 0.1, 0.1),
                    cuboid([-1.8, 0.25, 0.45], [-1.2, 0.25, 0.45], 0.05, 0.05),
                ),
            ),
            truth(),
        );
        let tau = 0.1;
        let (model, _) = fitter.parts(&tree, crate::path::ROOT, tau).unwrap();
        let mut nodes = Vec::new();
        preorder_paths(&tree, crate::path::ROOT, &mut nodes);
        let mut varied = 0;
        for scope in [crate::path::ROOT, "/0"] {
            let mut chain = Outside(vec![(
                scope.to_string(),
                fitter.base(&model, Some(scope), tau).d,
            )]);
            for (path, _) in nodes.iter().filter(|(p, _)| under(p, scope)) {
                let along = fitter.base_along(&model, path, &mut chain, tau);
                let direct = fitter.base(&model, Some(path), tau);
                assert_eq!(along.d, direct.d, "scope {scope}, node {path}");
                assert_eq!(along.sum_model.to_bits(), direct.sum_model.to_bits());
                assert_eq!(along.n_model.to_bits(), direct.n_model.to_bits());
                varied += direct.d.iter().filter(|&&d| d > 0.0 && d < tau).count();
            }
        }
        assert!(
            varied > 0,
            "every distance 0 or τ: the test would not see a wrong one"
        );
    }

    #[test]
    fn fit_recovers_count_span_and_sizes() {
        let t = truth();
        let cloud = cloud_of(&t);
        let mut guess = t.clone();
        if let Node::Split(deck, row) = &mut guess {
            if let Node::Shape(Leaf {
                shape: Shape::Cuboid(d),
                ..
            }) = &mut **deck
            {
                d.w = 0.35;
            }
            if let Node::Similar(
                post,
                SimilarParams::Translate1D {
                    count, distance, ..
                },
            ) = &mut **row
            {
                *count = 7;
                *distance = 4.0 / 6.0;
                if let Node::Shape(Leaf {
                    shape: Shape::Cylinder(c),
                    ..
                }) = &mut **post
                {
                    c.r = 0.06;
                    c.a[1] += 0.03;
                    c.b[1] += 0.03;
                }
            }
        }
        let opts = FitOptions {
            max_evaluations: 3000,
            ..FitOptions::default()
        };
        let r = fit_to_points(&mut guess, &cloud, &opts).unwrap();
        let floor = fit_to_points(
            &mut t.clone(),
            &cloud,
            &FitOptions {
                max_evaluations: 1,
                ..opts.clone()
            },
        )
        .unwrap()
        .cost_before;
        let (count, distance, radius, w) = posts(&guess);
        eprintln!("{r:?} truth {floor} fitted {:?}", posts(&guess));
        assert!(r.cost_after < 1.3 * floor, "{r:?}, truth {floor}");
        assert_eq!(count, 9, "{r:?}");
        assert!((distance - 0.5).abs() < 0.01, "{distance}");
        assert!((radius - 0.02).abs() < 0.01, "{radius}");
        assert!((w - 0.6).abs() < 0.06, "{w}");
        assert_eq!(r.components_after, 10);
        // deterministic
        let mut again = t.clone();
        if let Node::Split(_, row) = &mut again {
            if let Node::Similar(_, SimilarParams::Translate1D { count, .. }) = &mut **row {
                *count = 7;
            }
        }
        let mut again2 = again.clone();
        let r1 = fit_to_points(&mut again, &cloud, &opts).unwrap();
        let r2 = fit_to_points(&mut again2, &cloud, &opts).unwrap();
        assert_eq!(r1, r2);
        assert_eq!(again, again2);
    }

    /// A row's fill is its step over its copy's extent along it: posts 0.5 apart of
    /// radius 0.02 fill 12.5, slabs end to end 1, a row of rows its step over the
    /// inner row's span (the inner row its own), a single copy nothing.
    #[test]
    fn row_fills_measure_a_step_against_its_copy() {
        let slab = cuboid([-2.0, 0.0, 0.0], [-1.6, 0.0, 0.0], 0.6, 0.05);
        let slabs = Node::similar(
            slab,
            SimilarParams::Translate1D {
                count: 10,
                distance: 0.4,
                dir: [2.0, 0.0, 0.0],
            },
        );
        let post = Node::Shape(Leaf::from(Shape::Cylinder(Cylinder {
            a: [0.0, 0.0, 0.0],
            b: [0.0, 0.0, 0.3],
            r: 0.02,
        })));
        let t1 = |child: Node, count: u32, distance: f64| {
            Node::similar(
                child,
                SimilarParams::Translate1D {
                    count,
                    distance,
                    dir: [1.0, 0.0, 0.0],
                },
            )
        };
        let group = t1(t1(post.clone(), 3, 0.1), 4, 0.5);
        let one = t1(post.clone(), 1, 0.5);
        let root = Node::split(Node::split(truth(), slabs), Node::split(group, one));
        let f = row_fills(&root);
        assert_eq!(f.len(), 5, "{f:?}");
        assert!((f[0] - 12.5).abs() < 1e-9, "{f:?}");
        assert!((f[1] - 1.0).abs() < 1e-9, "{f:?}");
        assert!((f[2] - 0.5 / 0.24).abs() < 1e-9, "{f:?}");
        assert!((f[3] - 0.1 / 0.04).abs() < 1e-9, "{f:?}");
        assert_eq!(f[4], f64::INFINITY);
    }

    /// A row of 31 posts decoded as 6 at 2.8 times their spacing, off by a
    /// fraction of it (a truss deck's panels, synthetic test bridge 8): the period
    /// of the cloud along the row gives the step, the count follows and the fit
    /// comes back to the truth. The count and step moves alone do not get there.
    #[test]
    fn fit_finds_the_period_of_a_row_decoded_too_coarse() {
        let row = |count: u32, distance: f64, x0: f64| {
            let post = Node::Shape(Leaf::from(Shape::Cylinder(Cylinder {
                a: [x0, 0.25, 0.025],
                b: [x0, 0.25, 0.4],
                r: 0.01,
            })));
            let deck = cuboid([-2.0, 0.0, 0.0], [2.0, 0.0, 0.0], 0.6, 0.05);
            let dir = [1.0, 0.0, 0.0];
            let similar = SimilarParams::Translate1D {
                count,
                distance,
                dir,
            };
            Node::split(deck, Node::similar(post, similar))
        };
        let (count, distance) = (31, 4.0 / 30.0);
        let t = row(count, distance, -2.0);
        let cloud = cloud_of(&t);
        let opts = FitOptions {
            max_evaluations: 3000,
            ..FitOptions::default()
        };
        let mut guess = row(6, 0.37, -1.95);
        let r = fit_to_points(&mut guess, &cloud, &opts).unwrap();
        let (c, d, ..) = posts(&guess);
        assert_eq!(c, count, "{r:?}");
        assert!((d - distance).abs() < 0.002, "{d}");
    }

    /// A row of 61 posts decoded as its first 4 at the right step: in two rounds the
    /// count moves alone reach at most 4 · 2 · 2 copies; the row grown to where the
    /// cloud in its cross-section ends gets all 61 at once.
    #[test]
    fn fit_grows_a_short_row_to_the_end_of_the_cloud() {
        let row = |count: u32| {
            let post = Node::Shape(Leaf::from(Shape::Cylinder(Cylinder {
                a: [-2.0, 0.25, 0.025],
                b: [-2.0, 0.25, 0.4],
                r: 0.01,
            })));
            let deck = cuboid([-2.0, 0.0, 0.0], [2.0, 0.0, 0.0], 0.6, 0.05);
            let similar = SimilarParams::Translate1D {
                count,
                distance: 4.0 / 60.0,
                dir: [1.0, 0.0, 0.0],
            };
            Node::split(deck, Node::similar(post, similar))
        };
        let cloud = cloud_of(&row(61));
        // every other point of the cloud (on all 23k the 100 evaluations of two rounds
        // end with 31 posts)
        let opts = FitOptions {
            rounds: 2,
            cloud_points: 12_000,
            ..FitOptions::default()
        };
        let mut guess = row(4);
        let r = fit_to_points(&mut guess, &cloud, &opts).unwrap();
        assert_eq!(posts(&guess).0, 61, "{r:?}");
        // a row kept (its count read elsewhere) keeps its count and step; its posts
        // still move
        let mut kept = row(4);
        if let Node::Split(_, r) = &mut kept {
            shift_subtree(r, [0.0, 0.02, 0.0]);
        }
        let r = fit_to_points_keeping(&mut kept, &cloud, &opts, &["/1".to_string()]).unwrap();
        let (c, d, ..) = posts(&kept);
        assert_eq!((c, d), (4, 4.0 / 60.0), "{r:?}");
        assert!(r.accepted > 0 && r.cost_after < r.cost_before, "{r:?}");
        // a kept leaf keeps every number: the deck moved off the cloud stays there,
        // while the row still grows
        let mut leaf = row(4);
        if let Node::Split(d, _) = &mut leaf {
            shift_subtree(d, [0.0, 0.1, 0.05]);
        }
        let before = leaf.clone();
        fit_to_points_keeping(&mut leaf, &cloud, &opts, &["/0".to_string()]).unwrap();
        let (Node::Split(d0, _), Node::Split(d1, _)) = (&before, &leaf) else {
            panic!()
        };
        assert_eq!(d0, d1);
        assert_eq!(posts(&leaf).0, 61);
        // and not kept, the fit moves it back
        let mut free = before.clone();
        fit_to_points(&mut free, &cloud, &opts).unwrap();
        let Node::Split(d2, _) = &free else { panic!() };
        assert_ne!(d0, d2);
        // a path that names nothing keeps nothing
        let mut other = row(4);
        fit_to_points_keeping(&mut other, &cloud, &opts, &["/7".to_string()]).unwrap();
        assert_eq!(posts(&other).0, 61);
    }

    /// A model with more components than the surface-point target allows at a fine
    /// spacing is sampled at `max_spacing`, not coarser; a spacing cap of 0 is
    /// refused by name.
    #[test]
    fn fit_caps_the_surface_spacing() {
        let t = truth();
        let cloud = cloud_of(&t);
        let few = FitOptions {
            surface_points: 40,
            max_spacing: f64::INFINITY,
            max_evaluations: 1,
            ..FitOptions::default()
        };
        let coarse = fit_to_points(&mut t.clone(), &cloud, &few).unwrap();
        assert!(coarse.spacing > 0.2, "{coarse:?}");
        let capped = fit_to_points(
            &mut t.clone(),
            &cloud,
            &FitOptions {
                max_spacing: 0.05,
                ..few.clone()
            },
        )
        .unwrap();
        assert_eq!(capped.spacing, 0.05);
        assert!(
            capped.surface_points > 4 * coarse.surface_points,
            "{capped:?} {coarse:?}"
        );
        let e = fit_to_points(
            &mut t.clone(),
            &cloud,
            &FitOptions {
                max_spacing: 0.0,
                ..few.clone()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("max_spacing 0"), "{e}");
    }

    /// A slab decoded 0.1 wide over a cloud 2.4 wide: unbounded, the fit widens it
    /// past 1; `max_section_growth` stops it at 4 times its size, the box's width
    /// stops it sooner, and a growth below 1 is refused by name.
    #[test]
    fn fit_bounds_the_section_growth() {
        let wide = cuboid([-2.0, 0.0, 0.0], [2.0, 0.0, 0.0], 2.4, 0.05);
        let cloud = cloud_of(&wide);
        let slab = || cuboid([-2.0, 0.0, 0.0], [2.0, 0.0, 0.0], 0.1, 0.05);
        let size = |n: &Node| section_size(n).unwrap();
        // every other point of the cloud (the test's budget of 400 evaluations is
        // spent moving the slab, not widening it, on all 23k)
        let opts = FitOptions {
            max_evaluations: 400,
            max_section_growth: f64::INFINITY,
            cloud_points: 12_000,
            ..FitOptions::default()
        };
        let mut free = slab();
        fit_to_points(&mut free, &cloud, &opts).unwrap();
        assert!(size(&free) > 1.0, "{free:?}");
        let mut grown = slab();
        let r = fit_to_points(
            &mut grown,
            &cloud,
            &FitOptions {
                max_section_growth: 4.0,
                ..opts.clone()
            },
        )
        .unwrap();
        assert!(
            size(&grown) > 0.2 && size(&grown) <= 0.4 + 1e-12,
            "{grown:?}"
        );
        assert!(r.cost_after < r.cost_before, "{r:?}");
        let mut boxed = slab();
        fit_to_points(
            &mut boxed,
            &cloud,
            &FitOptions {
                max_section_growth: 4.0,
                bounds: Some(([-3.0, -0.15, -1.0], [3.0, 0.15, 1.0])),
                ..opts.clone()
            },
        )
        .unwrap();
        assert!(size(&boxed) <= 0.3 + 1e-12, "{boxed:?}");
        let e = fit_to_points(
            &mut slab(),
            &cloud,
            &FitOptions {
                max_section_growth: 0.5,
                ..opts.clone()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("max_section_growth 0.5"), "{e}");
    }

    /// The cloud of a deck 4 long, 0.6 wide and 0.05 thick at z = 0, and a guess of
    /// the deck with a block 1 long, 0.3 wide and `h` high at height `z` above it.
    fn deck_and_block(z: f64, h: f64) -> (Vec<[f64; 3]>, Node) {
        let deck = cuboid([-2.0, 0.0, 0.0], [2.0, 0.0, 0.0], 0.6, 0.05);
        let cloud = cloud_of(&deck);
        (
            cloud,
            Node::split(deck, cuboid([-0.5, 0.0, z], [0.5, 0.0, z], 0.3, h)),
        )
    }

    /// A block decoded sticking out of the top of the box, farther from the deck's
    /// points than τ ever is: without bounds every place costs it the same and it
    /// stays; with them its surface outside the box costs its distance to the box
    /// as well, and the fit brings it inside.
    #[test]
    fn fit_bounds_pull_a_member_back_into_the_box() {
        let (cloud, guess) = deck_and_block(0.48, 0.2);
        let bounds = ([-3.0, -1.0, -0.5], [3.0, 1.0, 0.5]);
        let top = |t: &Node| {
            points_of(t, 0.02)
                .iter()
                .map(|p| p[2])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let opts = FitOptions {
            max_evaluations: 600,
            ..FitOptions::default()
        };
        assert!((top(&guess) - 0.58).abs() < 1e-9);
        let mut free = guess.clone();
        fit_to_points(&mut free, &cloud, &opts).unwrap();
        assert!(top(&free) > 0.57, "{free:?}");
        let mut boxed = guess.clone();
        let r = fit_to_points(
            &mut boxed,
            &cloud,
            &FitOptions {
                bounds: Some(bounds),
                ..opts.clone()
            },
        )
        .unwrap();
        assert!(top(&boxed) <= 0.5 + 0.01, "{boxed:?} {r:?}");
        assert!(r.cost_after < r.cost_before, "{r:?}");
        // the term itself: a point's distance to the box, 0 inside
        assert_eq!(outside(&[0.0, 0.0, 0.0], &bounds), 0.0);
        assert_eq!(outside(&[0.0, 0.0, 0.75], &bounds), 0.25);
        assert!((outside(&[3.3, 1.4, 0.0], &bounds) - 0.5).abs() < 1e-12);
    }

    /// A block decoded a box height above a deck it stands for: with the
    /// model's distances truncated at τ it is out of the cost's reach and stays;
    /// with `model_truncate` its surface costs its distance and the fit brings it
    /// down onto the deck's points.
    #[test]
    fn fit_model_truncation_pulls_in_a_member_in_the_air() {
        let (cloud, guess) = deck_and_block(1.0, 0.3);
        let model_to_cloud = |t: &Node| {
            let pts = points_of(t, 0.02);
            let idx = PointIndex::new(&cloud).unwrap();
            pts.iter().map(|p| idx.nearest(p).1).sum::<f64>() / pts.len() as f64
        };
        let opts = FitOptions {
            max_evaluations: 600,
            ..FitOptions::default()
        };
        let mut plain = guess.clone();
        fit_to_points(&mut plain, &cloud, &opts).unwrap();
        let mut pulled = guess.clone();
        let r = fit_to_points(
            &mut pulled,
            &cloud,
            &FitOptions {
                model_truncate: 1.0,
                ..opts.clone()
            },
        )
        .unwrap();
        let (d0, d1, d2) = (
            model_to_cloud(&guess),
            model_to_cloud(&plain),
            model_to_cloud(&pulled),
        );
        assert!(d1 > 0.5 * d0, "{d0} {d1}");
        assert!(d2 < 0.25 * d0, "{d0} {d2} {r:?}");
        let bad = FitOptions {
            model_truncate: -1.0,
            ..opts.clone()
        };
        let e = fit_to_points(&mut guess.clone(), &cloud, &bad).unwrap_err();
        assert!(e.to_string().contains("model_truncate -1"), "{e}");
    }

    /// The truth itself is (almost) a fixed point, and the cost never rises.
    #[test]
    fn fit_keeps_a_correct_tree_and_never_raises_the_cost() {
        let t = truth();
        let cloud = cloud_of(&t);
        let mut same = t.clone();
        let r = fit_to_points(&mut same, &cloud, &FitOptions::default()).unwrap();
        assert!(r.cost_after <= r.cost_before);
        assert_eq!(posts(&same).0, 9);
        // a cloud unrelated to the tree: still never worse
        let far: Vec<[f64; 3]> = (0..500).map(|i| [i as f64 * 0.01, 3.0, 1.0]).collect();
        let mut g = t.clone();
        let r = fit_to_points(
            &mut g,
            &far,
            &FitOptions {
                max_evaluations: 200,
                ..FitOptions::default()
            },
        )
        .unwrap();
        assert!(r.cost_after <= r.cost_before);
        assert!(fit_to_points(&mut g, &[], &FitOptions::default()).is_err());
        let bad = FitOptions {
            component_cost: -1.0,
            ..FitOptions::default()
        };
        assert!(fit_to_points(&mut g, &far, &bad).is_err());
    }

    /// A tower (irregular, a solid 6³ block) mirrored across the plane x = 0, the
    /// pair decoded 0.12 too far apart: both towers come closer to the truth.
    /// (Coordinate descent moves the original and the mirror plane one at a time,
    /// so it does not always reach the truth exactly when both are off.)
    #[test]
    fn fit_moves_an_irregular_tower_and_its_mirror() {
        use crate::node::Irregular;
        use bridgerecon_geom::Aabb;
        let tower = |x0: f64, s: f64| {
            Node::Shape(Leaf::from(Shape::Irregular(Irregular::new(
                Aabb {
                    min: [x0, -0.1 * s, 0.0],
                    max: [x0 + 0.2 * s, 0.1 * s, 0.8 * s],
                },
                [6, 6, 6],
                vec![1.0; 216],
            ))))
        };
        let pair = |x0: f64, s: f64, offset: f64| {
            Node::similar(
                tower(x0, s),
                SimilarParams::Reflect {
                    offset,
                    normal: [1.0, 0.0, 0.0],
                },
            )
        };
        let truth = pair(1.0, 1.0, 0.0);
        let cloud = cloud_of(&truth);
        let mut guess = pair(1.12, 1.0, 0.0);
        let start = assemble(&guess, &LocalFrame::default(), &AssembleOptions::exact()).unwrap();
        let r = fit_to_points(&mut guess, &cloud, &FitOptions::default()).unwrap();
        assert!(r.cost_after < 0.4 * r.cost_before, "{r:?}");
        let comps = assemble(&guess, &LocalFrame::default(), &AssembleOptions::exact()).unwrap();
        let want = assemble(&truth, &LocalFrame::default(), &AssembleOptions::exact()).unwrap();
        let corner_error = |a: &[crate::Component]| -> f64 {
            a.iter()
                .zip(&want)
                .map(|(c, w)| {
                    let (Shape::Irregular(g), Shape::Irregular(t)) = (&c.local, &w.local) else {
                        panic!()
                    };
                    g.corners()
                        .iter()
                        .zip(&t.corners())
                        .map(|(a, b)| crate::node::norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]))
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max)
        };
        let (e0, e1) = (corner_error(&start), corner_error(&comps));
        assert!((e0 - 0.12).abs() < 1e-9);
        assert!(e1 < 0.5 * e0, "corner error {e0} -> {e1}: {r:?}");
        // a kept reflection keeps its plane (read from the cloud): the plane decoded
        // 0.05 off stays, free the fit moves it
        let plane = |n: &Node| match n {
            Node::Similar(_, SimilarParams::Reflect { offset, .. }) => *offset,
            _ => panic!(),
        };
        let mut kept = pair(1.0, 1.0, 0.05);
        fit_to_points_keeping(
            &mut kept,
            &cloud,
            &FitOptions::default(),
            &["/".to_string()],
        )
        .unwrap();
        assert_eq!(plane(&kept), 0.05);
        // a tower kept in height keeps its feet and top (set from the box) where the
        // cloud shows only its middle, and still moves across: free, it shortens
        let z_and_x = |n: &Node| {
            let comps = assemble(n, &LocalFrame::default(), &AssembleOptions::exact()).unwrap();
            let Shape::Irregular(g) = &comps[0].local else {
                panic!()
            };
            let c = g.corners();
            let lo = |k: usize| c.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
            let hi = |k: usize| c.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
            ([lo(2), hi(2)], lo(0))
        };
        let middle: Vec<[f64; 3]> = cloud
            .iter()
            .filter(|p| p[2] > 0.2 && p[2] < 0.6)
            .copied()
            .collect();
        let mut tall = pair(1.05, 1.0, 0.0);
        fit_to_points_keeping(
            &mut tall,
            &middle,
            &FitOptions::default(),
            &[format!("/s{KEEP_HEIGHT}")],
        )
        .unwrap();
        let (z, x) = z_and_x(&tall);
        assert_eq!(z, [0.0, 0.8], "kept in height");
        assert!((x - 1.0).abs() < 0.03, "moved across: {x}");
        let mut short = pair(1.05, 1.0, 0.0);
        fit_to_points(&mut short, &middle, &FitOptions::default()).unwrap();
        let (z, _) = z_and_x(&short);
        assert!(z[1] - z[0] < 0.7, "free, it shortens: {z:?}");
        let mut free = pair(1.0, 1.0, 0.05);
        fit_to_points(&mut free, &cloud, &FitOptions::default()).unwrap();
        assert!(plane(&free) != 0.05);
    }
}
