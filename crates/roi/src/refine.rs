//! The estimated box's yaw and width refined on the cloud.
//!
//! A box from the networks (or the classical estimate) is a few hundredths of a
//! radian off in yaw, which across a long bridge is tens of metres: on the 20
//! synthetic test bridges the learned boxes of the 2.4–2.9 km bridges were 0.02
//! rad off and 2–3 times as wide as the bridge, because a yawed box must be wide
//! to hold both ends. [`Obb7::tighten`] cannot fix that (it keeps the yaw), and the
//! terrain at the box's bottom, which spans the whole box, holds its width.
//!
//! [`refine_yaw`] takes the points above the ground ([`crate::ground_mask`]) around
//! the box (its width widened by [`RefineOptions::widen`] plus what the largest yaw
//! change sweeps at the ends), tries yaw changes in `[−range, range]` by `step`, and
//! keeps the one under which those points are most concentrated across the bridge:
//! the largest `Σ hᵢ² / (Σ hᵢ)²` of the histogram of their local `y`
//! ([`RefineOptions::bins`] bins over the widened width, the points within the box's
//! length). A deck seen along its axis falls into a few bins; seen a little askew it
//! smears over many; terrain the ground mask missed adds about the same to every
//! bin at every yaw. The box's width and lateral centre then come from the outermost
//! strips along the bridge with a cell that holds [`RefineOptions::width_density`]
//! of the fullest cell's points at the new yaw, within the widened width (or from the `q` and `1 − q`
//! quantiles of their `y`; terrain that rises above the box's bottom tenth there
//! holds the width); its length, heights and centre along the bridge are kept.
//!
//! [`refine_length`] then grows the box along the bridge to where its deck ends:
//! the box networks gave 8–16 % too short a box on 9 of the 20 synthetic test
//! bridges, which cut the abutments (up to 17 % of a bridge's surface) and the
//! approach spans out of the crop, so no later stage could model them. The deck
//! level is the densest height of the points above the ground in the box's middle
//! half; from each end of the box, slices of [`LengthOptions::bins`]ths of its
//! length are added while they hold deck-level points within the box's width
//! ([`LengthOptions::density`] of the middle's median slice) and few beside it
//! ([`LengthOptions::beside`]): a bank or a road at deck level spans the terrain
//! across, a deck only its own width. The box only grows.

use crate::ground::{ground_mask, GroundOptions};
use crate::obb::{quantile_range, wrap_half_pi, Obb7};
use rayon::prelude::*;

/// The `x, y` of the points of `points` (world metres) in `region` that are not
/// ground ([`ground_mask`] in the region's normalised frame): box-centred metres in
/// the region's yaw.
fn above_ground_xy(region: &Obb7, points: &[[f64; 3]], ground: &GroundOptions) -> Vec<[f64; 2]> {
    let local = region.points_to_local(&region.crop(points));
    let mask = ground_mask(&local, ground);
    local
        .iter()
        .zip(&mask)
        .filter(|(_, g)| !**g)
        .map(|(l, _)| [l[0] * region.dz, l[1] * region.dz])
        .collect()
}

/// Settings of [`refine_yaw`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineOptions {
    /// The width searched is the box's times this (the box may also grow to it).
    pub widen: f64,
    /// The largest yaw change tried, radians.
    pub range: f64,
    /// The yaw step, radians.
    pub step: f64,
    /// The quantile that bounds the width (`q` and `1 − q`), in `[0, 0.5)`, when
    /// [`RefineOptions::width_density`] is 0.
    pub q: f64,
    /// Above 0, the width is instead that of the outermost strips (of `2·bins`
    /// along the bridge across the widened width) with a cell (of
    /// [`RefineOptions::width_slabs`] along the box) holding at least this fraction
    /// of the fullest cell's points, and at least 4. The cloud has a floor of stray
    /// points spread over the whole box (on the synthetic test bridges about 1 % of
    /// the deck's per strip), which the 0.5 % quantiles take for bridge: the learned
    /// boxes came out up to 1.8 times too wide. Counted per cell, a tower wider than
    /// the deck stands out from that floor; counted per strip, it does not.
    pub width_density: f64,
    /// Cells along the box's length for [`RefineOptions::width_density`].
    pub width_slabs: usize,
    /// Histogram bins across the widened width (the concentration measure).
    pub bins: usize,
    /// What is ground (in the normalised frame of the searched region).
    pub ground: GroundOptions,
}

impl Default for RefineOptions {
    /// Width × 1.5, ±0.06 rad by 0.001, quantiles 0.5 % / 99.5 %, 64 bins, the
    /// default ground. On the 20 synthetic test bridges the learned boxes' mean IoU
    /// with the ground truth went from 0.63 to 0.83 (0.82 with the narrowest
    /// quantile width as the criterion instead of the concentration).
    fn default() -> Self {
        RefineOptions {
            widen: 1.5,
            range: 0.06,
            step: 0.001,
            q: 0.005,
            width_density: 0.05,
            width_slabs: 64,
            bins: 64,
            ground: GroundOptions::default(),
        }
    }
}

/// What [`refine_yaw`] changed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Refinement {
    pub obb: Obb7,
    /// The yaw change, radians.
    pub yaw_change: f64,
    /// The quantile width of the points above the ground at the old yaw (within the
    /// widened width) and the box's new width (metres).
    pub width_before: f64,
    pub width_after: f64,
    /// Points above the ground that decided it.
    pub points: usize,
}

/// `box` with its yaw, width and lateral centre refined on `points` (world metres,
/// the whole cloud); see the module docs. `None` when the options are not usable,
/// fewer than 16 points lie above the ground around the box, or the result is not
/// a valid box. Deterministic: ties go to the smaller yaw change.
pub fn refine_yaw(b: &Obb7, points: &[[f64; 3]], opts: &RefineOptions) -> Option<Refinement> {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    let usable = ok(opts.widen)
        && opts.range.is_finite()
        && opts.range >= 0.0
        && ok(opts.step)
        && opts.bins > 0
        && (0.0..0.5).contains(&opts.q)
        && (0.0..1.0).contains(&opts.width_density)
        && opts.width_slabs > 0;
    if !usable || b.validate().is_err() {
        return None;
    }
    let half_w = 0.5 * b.dy * opts.widen;
    let sweep = 0.5 * b.dx * opts.range.sin();
    let region = Obb7 {
        dy: 2.0 * (half_w + sweep),
        ..*b
    };
    let xy = above_ground_xy(&region, points, &opts.ground);
    let steps = (opts.range / opts.step).floor() as i64;
    let half_x = 0.5 * b.dx;
    // offsets by |d|, negative first: the first strict maximum wins
    let mut offsets: Vec<i64> = (-steps..=steps).collect();
    offsets.sort_by_key(|&k| (k.abs(), k));
    let turned = |k: i64| -> Vec<f64> {
        let (s, c) = (k as f64 * opts.step).sin_cos();
        xy.iter()
            .filter_map(|p| {
                // the point in the frame turned by d
                let x = c * p[0] + s * p[1];
                let y = -s * p[0] + c * p[1];
                (x.abs() <= half_x && y.abs() <= half_w).then_some(y)
            })
            .collect()
    };
    let bins = opts.bins;
    let concentration: Vec<Option<f64>> = offsets
        .par_iter()
        .map(|&k| {
            let ys = turned(k);
            if ys.len() < 16 {
                return None;
            }
            let mut h = vec![0u64; bins];
            for y in &ys {
                let i = ((y + half_w) / (2.0 * half_w) * bins as f64).floor() as usize;
                h[i.min(bins - 1)] += 1;
            }
            let n = ys.len() as f64;
            Some(h.iter().map(|&c| (c * c) as f64).sum::<f64>() / (n * n))
        })
        .collect();
    let mut best: Option<(usize, f64)> = None;
    for (i, c) in concentration.iter().enumerate() {
        if let Some(c) = *c {
            if best.is_none_or(|(_, b)| c > b) {
                best = Some((i, c));
            }
        }
    }
    let (bi, _) = best?;
    let (lo0, hi0) = quantile_range(&mut turned(0), opts.q)?;
    let mut ys = turned(offsets[bi]);
    let n = ys.len();
    let (lo, hi) = if opts.width_density > 0.0 {
        let (fine, slabs) = (2 * bins, opts.width_slabs.max(1));
        let (s, c) = (offsets[bi] as f64 * opts.step).sin_cos();
        let mut cells = vec![0u64; fine * slabs];
        let mut lo = vec![f64::INFINITY; fine];
        let mut hi = vec![f64::NEG_INFINITY; fine];
        for p in &xy {
            let x = c * p[0] + s * p[1];
            let y = -s * p[0] + c * p[1];
            if !(x.abs() <= half_x && y.abs() <= half_w) {
                continue;
            }
            let i = (((y + half_w) / (2.0 * half_w) * fine as f64).floor() as usize).min(fine - 1);
            let j =
                (((x + half_x) / (2.0 * half_x) * slabs as f64).floor() as usize).min(slabs - 1);
            cells[i * slabs + j] += 1;
            lo[i] = lo[i].min(y);
            hi[i] = hi[i].max(y);
        }
        // (and at least 4 points: in a thin cloud a cell of 1–3 is stray points)
        let least = (opts.width_density * *cells.iter().max()? as f64).max(4.0);
        let full: Vec<usize> = (0..fine)
            .filter(|&i| {
                cells[i * slabs..(i + 1) * slabs]
                    .iter()
                    .any(|&n| n as f64 >= least)
            })
            .collect();
        // the outermost points of the outermost full strips
        (lo[*full.first()?], hi[*full.last()?])
    } else {
        quantile_range(&mut ys, opts.q)?
    };
    let d = offsets[bi] as f64 * opts.step;
    let rz = b.rz + d;
    let (s, c) = rz.sin_cos();
    let my = 0.5 * (lo + hi);
    let out = Obb7 {
        tx: b.tx - s * my,
        ty: b.ty + c * my,
        rz,
        dy: hi - lo,
        ..*b
    };
    out.validate().ok()?;
    Some(Refinement {
        obb: out,
        yaw_change: d,
        width_before: hi0 - lo0,
        width_after: hi - lo,
        points: n,
    })
}

/// Settings of [`refine_length`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LengthOptions {
    /// Slices per box length (the step of the growth).
    pub bins: usize,
    /// Each end grows by at most this fraction of the length.
    pub max_grow: f64,
    /// Half the thickness of the deck band around the deck level, in box heights.
    pub band: f64,
    /// A slice continues the deck when it holds at least this fraction of the
    /// median deck-band slice of the box's middle half …
    pub density: f64,
    /// … and beside the box (as wide a strip on each side, past a margin of a
    /// tenth of the width) fewer than this fraction of its own deck-band points.
    pub beside: f64,
    /// One slice that fails may be stepped over when the next one holds (the
    /// panels of a truss deck).
    pub gap: bool,
    /// What is ground (in the normalised frame of the searched region).
    pub ground: GroundOptions,
}

impl Default for LengthOptions {
    /// 100 slices, at most 30 % per end, a band of ±0.03 box heights, 15 % of the
    /// middle's density, 30 % beside, one gap. On the 20 synthetic test bridges the
    /// mean `|1 − length / true length|` of the refined learned boxes went from
    /// 0.050 to 0.022; the longest grew to 1.031 of the true length.
    fn default() -> Self {
        LengthOptions {
            bins: 100,
            max_grow: 0.3,
            band: 0.03,
            density: 0.15,
            beside: 0.3,
            gap: true,
            ground: GroundOptions::default(),
        }
    }
}

/// What [`refine_length`] changed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LengthRefinement {
    pub obb: Obb7,
    /// Metres added at the box's `−x` and `+x` ends.
    pub grown: [f64; 2],
    /// The deck level, metres above the box's centre.
    pub deck_level: f64,
    /// The median deck-band points of a slice of the middle half.
    pub slice_points: f64,
}

/// `b` grown along its axis to where the deck in `points` (world metres, the whole
/// cloud) ends; see the module docs. `None` when the options are not usable, the
/// box is not valid, or its middle half holds no deck-band points above the
/// ground. Deterministic.
pub fn refine_length(
    b: &Obb7,
    points: &[[f64; 3]],
    opts: &LengthOptions,
) -> Option<LengthRefinement> {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    let grow_ok = opts.max_grow.is_finite() && opts.max_grow >= 0.0;
    if !(ok(opts.band) && ok(opts.density) && ok(opts.beside) && grow_ok)
        || opts.bins < 4
        || b.validate().is_err()
    {
        return None;
    }
    let margin = 0.1 * b.dy;
    let region = Obb7 {
        dx: b.dx * (1.0 + 2.0 * opts.max_grow),
        dy: 3.0 * b.dy + 2.0 * margin,
        ..*b
    };
    let around = region.crop(points);
    let local = region.points_to_local(&around);
    let ground = ground_mask(&local, &opts.ground);
    // above the ground, box-centred metres
    let m: Vec<[f64; 3]> = local
        .iter()
        .zip(&ground)
        .filter(|(_, g)| !**g)
        .map(|(l, _)| [l[0] * b.dz, l[1] * b.dz, l[2] * b.dz])
        .collect();
    let (hx, hy) = (0.5 * b.dx, 0.5 * b.dy);
    // the deck level: the densest of 100 heights in the middle half, within the width
    let levels = 100usize;
    let mut h = vec![0u64; levels];
    for p in m
        .iter()
        .filter(|p| p[0].abs() < 0.5 * hx && p[1].abs() <= hy)
    {
        let i = ((p[2] / b.dz + 0.5) * levels as f64).floor();
        if (0.0..levels as f64).contains(&i) {
            h[i as usize] += 1;
        }
    }
    let (top, &most) = h
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))?;
    if most == 0 {
        return None;
    }
    let deck = ((top as f64 + 0.5) / levels as f64 - 0.5) * b.dz;
    let band = opts.band * b.dz;
    let w = b.dx / opts.bins as f64;
    let far = ((opts.max_grow * opts.bins as f64).floor() as i64).max(0);
    // deck-band points per slice, inside the width and beside it: slice k of the
    // +x side starts at hx + k·w, of the −x side at −hx − k·w; the middle's slices
    // are indexed from −x
    let mid = opts.bins / 2;
    let mut middle = vec![0u64; mid];
    let mut inside = [vec![0u64; far as usize + 2], vec![0u64; far as usize + 2]];
    let mut beside = [vec![0u64; far as usize + 2], vec![0u64; far as usize + 2]];
    for p in m.iter().filter(|p| (p[2] - deck).abs() <= band) {
        let (x, y) = (p[0], p[1].abs());
        let within = y <= hy;
        let next = y > hy + margin && y <= hy + margin + b.dy;
        if x.abs() < 0.5 * hx && within {
            let i = ((x + 0.5 * hx) / w).floor() as usize;
            middle[i.min(mid - 1)] += 1;
        }
        let (side, out) = if x >= hx {
            (1, x - hx)
        } else if x <= -hx {
            (0, -hx - x)
        } else {
            continue;
        };
        let k = (out / w).floor() as usize;
        if k < inside[side].len() {
            if within {
                inside[side][k] += 1;
            } else if next {
                beside[side][k] += 1;
            }
        }
    }
    middle.sort_unstable();
    let slice = middle[mid / 2] as f64;
    if slice <= 0.0 {
        return None;
    }
    let holds = |side: usize, k: i64| -> bool {
        let (i, o) = (
            inside[side][k as usize] as f64,
            beside[side][k as usize] as f64,
        );
        i >= opts.density * slice && o < opts.beside * i
    };
    let grow = |side: usize| -> f64 {
        let (mut k, mut last) = (0i64, 0i64);
        while k < far {
            if holds(side, k) {
                k += 1;
                last = k;
            } else if opts.gap && k + 1 < far && holds(side, k + 1) {
                k += 2;
                last = k;
            } else {
                break;
            }
        }
        last as f64 * w
    };
    let grown = [grow(0), grow(1)];
    let shift = 0.5 * (grown[1] - grown[0]);
    let (s, c) = b.rz.sin_cos();
    let out = Obb7 {
        tx: b.tx + c * shift,
        ty: b.ty + s * shift,
        dx: b.dx + grown[0] + grown[1],
        ..*b
    };
    out.validate().ok()?;
    Some(LengthRefinement {
        obb: out,
        grown,
        deck_level: deck,
        slice_points: slice,
    })
}

/// Settings of [`refine_top`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TopOptions {
    /// Columns along the box's length …
    pub along: usize,
    /// … and across its width.
    pub across: usize,
    /// A column's top is its `k`-th highest point (`k − 1` stray points above a
    /// member are passed over); columns with fewer points have none.
    pub k: usize,
    /// Points up to this many box heights above the box's top are searched.
    pub reach: f64,
}

impl Default for TopOptions {
    /// 64 × 8 columns, the 4th highest point, up to two box heights above. On the 20
    /// synthetic test bridges (seed 0) the refined boxes' tops were 0.5–15.7 m below
    /// the true top (the 99.5 % height quantile cuts the towers' tops, which hold few
    /// points); the columns put them 0.1–0.3 m above it, and the boxes' mean IoU with
    /// the ground truth went from 0.889 to 0.913. On 20 more (seed 1) a tower rose 105
    /// m above a 159 m box: a reach of half a box height gave 0.837, one 0.846, two
    /// 0.857 (from 0.806), the same on seed 0 at each.
    fn default() -> Self {
        TopOptions {
            along: 64,
            across: 8,
            k: 4,
            reach: 2.0,
        }
    }
}

/// What [`refine_top`] changed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TopRefinement {
    pub obb: Obb7,
    /// The box's top before and after (world `z`, metres).
    pub top_before: f64,
    pub top_after: f64,
    /// Columns with at least `k` points.
    pub columns: usize,
}

/// `b` with its top set to the highest column top of `points` (world metres, the
/// whole cloud) over its footprint: the footprint cut into
/// [`TopOptions::along`] × [`TopOptions::across`] columns, each column's top its
/// [`TopOptions::k`]-th highest point between the box's bottom and
/// [`TopOptions::reach`] box heights above its top. A tower's top is a few points
/// in one column, which a height quantile of the whole box passes over, while the
/// stray points of photogrammetry lie scattered, rarely `k` in one column above
/// the bridge. The bottom, footprint and yaw are kept. `None` when the options are
/// not usable, the box is not valid, no column holds `k` points, or the top would
/// not lie above the bottom. Deterministic.
pub fn refine_top(b: &Obb7, points: &[[f64; 3]], opts: &TopOptions) -> Option<TopRefinement> {
    let usable = opts.along > 0
        && opts.across > 0
        && opts.k > 0
        && opts.reach.is_finite()
        && opts.reach >= 0.0;
    if !usable || b.validate().is_err() {
        return None;
    }
    let bottom = b.tz - 0.5 * b.dz;
    let top_before = b.tz + 0.5 * b.dz;
    let region = Obb7 {
        tz: b.tz + 0.5 * opts.reach * b.dz,
        dz: b.dz * (1.0 + opts.reach),
        ..*b
    };
    let around = region.crop(points);
    let (s, c) = b.rz.sin_cos();
    let (na, nc, k) = (opts.along, opts.across, opts.k);
    // each column's k highest heights, highest first
    let mut tops: Vec<Vec<f64>> = vec![Vec::with_capacity(k + 1); na * nc];
    for p in &around {
        let (dx, dy) = (p[0] - b.tx, p[1] - b.ty);
        let x = c * dx + s * dy;
        let y = -s * dx + c * dy;
        let i = (((x / b.dx + 0.5) * na as f64).floor().max(0.0) as usize).min(na - 1);
        let j = (((y / b.dy + 0.5) * nc as f64).floor().max(0.0) as usize).min(nc - 1);
        let t = &mut tops[i * nc + j];
        if t.len() < k || p[2] > t[k - 1] {
            let at = t.partition_point(|&z| z >= p[2]);
            t.insert(at, p[2]);
            t.truncate(k);
        }
    }
    let full: Vec<f64> = tops
        .iter()
        .filter(|t| t.len() == k)
        .map(|t| t[k - 1])
        .collect();
    let top = full.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(top.is_finite() && top > bottom) {
        return None;
    }
    let out = Obb7 {
        tz: 0.5 * (bottom + top),
        dz: top - bottom,
        ..*b
    };
    out.validate().ok()?;
    Some(TopRefinement {
        obb: out,
        top_before,
        top_after: top,
        columns: full.len(),
    })
}

/// Settings of [`refine_axis`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisOptions {
    /// The box is turned when the long axis of the points above the ground lies
    /// more than this many radians off the box's length …
    pub min_angle: f64,
    /// … and they spread at least this many times more along it than across it
    /// (the ratio of the two variances).
    pub min_ratio: f64,
    /// What is ground (in the normalised frame of the searched square).
    pub ground: GroundOptions,
}

impl Default for AxisOptions {
    /// More than π/4 off and a variance ratio of at least 1.5. On 40 synthetic bridges (seeds 0 and 1 of the test preset) the long
    /// axis of the points above the ground lay within 0.36 rad of the true length
    /// on every one, with ratios 1.9–13.0; the one box the networks gave 90° off
    /// (184 m long, 51 m wide: ratio 2.3, 1.55 rad off) was turned.
    fn default() -> Self {
        AxisOptions {
            min_angle: std::f64::consts::FRAC_PI_4,
            min_ratio: 1.5,
            ground: GroundOptions::default(),
        }
    }
}

/// What [`refine_axis`] changed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AxisRefinement {
    pub obb: Obb7,
    /// The yaw change, radians (±π/2).
    pub yaw_change: f64,
    /// The variance ratio of the points above the ground, along their long axis
    /// against across it.
    pub ratio: f64,
    /// Points above the ground that decided it.
    pub points: usize,
}

/// `b` turned onto the long axis of the points above the ground when it lies
/// across it: a box network that takes a short, wide bridge's width for its length
/// gives a box 90° off, beyond what [`refine_yaw`] searches (on one of 40 synthetic
/// test bridges: box IoU 0.16). The points (world metres, the whole cloud) in the
/// square of side `max(dx, dy)` about the box's centre, its heights, less the ground
/// ([`crate::ground_mask`]), give the long axis (the principal axis of their `x, y`);
/// when it lies more than [`AxisOptions::min_angle`] off the box's length and the
/// variance ratio is at least [`AxisOptions::min_ratio`], the box is given a quarter
/// turn towards it about its centre, its extents and heights kept (the axis tells
/// that the box lies across, not the yaw to the hundredth: [`refine_yaw`] finds that): the networks' 90° error is in the
/// yaw (the box of a 184 m × 51 m bridge: 242 m × 52 m across it), and the extents
/// of the points above the ground include the banks the ground mask does not take
/// (243 m × 240 m there); the tightening and the refinements that follow size it. `None` when the box is not turned: the axis agrees, the points do not
/// tell (fewer than 16, a ratio below the bar), the options are not usable or the
/// result is not a valid box. Deterministic.
pub fn refine_axis(b: &Obb7, points: &[[f64; 3]], opts: &AxisOptions) -> Option<AxisRefinement> {
    let usable = opts.min_angle.is_finite()
        && (0.0..=std::f64::consts::FRAC_PI_2).contains(&opts.min_angle)
        && opts.min_ratio.is_finite()
        && opts.min_ratio >= 1.0;
    if !usable || b.validate().is_err() {
        return None;
    }
    let side = b.dx.max(b.dy);
    let square = Obb7 {
        dx: side,
        dy: side,
        ..*b
    };
    let xy = above_ground_xy(&square, points, &opts.ground);
    let n = xy.len();
    if n < 16 {
        return None;
    }
    let m = xy
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
    let m = [m[0] / n as f64, m[1] / n as f64];
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in &xy {
        let (x, y) = (p[0] - m[0], p[1] - m[1]);
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
    }
    // the principal axes of the 2 × 2 covariance
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let half = 0.5 * (sxx + syy);
    let r = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    let (major, minor) = (half + r, half - r);
    let ratio = if minor > 0.0 {
        major / minor
    } else {
        f64::INFINITY
    };
    if theta.abs() <= opts.min_angle || ratio < opts.min_ratio {
        return None;
    }
    // a quarter turn: the axis of the points above the ground tells that the box lies
    // across the bridge, not the yaw to the hundredth (cables, banks and towers pull it
    // up to 0.36 rad off the length), which refine_yaw finds from there
    let turn = std::f64::consts::FRAC_PI_2.copysign(theta);
    let out = Obb7 {
        rz: wrap_half_pi(b.rz + turn),
        ..*b
    };
    out.validate().ok()?;
    Some(AxisRefinement {
        obb: out,
        yaw_change: turn,
        ratio,
        points: n,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A deck 1000 m × 20 m at z 50–52 on a yaw of 0.3, plus terrain at z 0 over a
    /// wide square, a pier at the centre.
    fn scene() -> Vec<[f64; 3]> {
        let yaw: f64 = 0.3;
        let (s, c) = yaw.sin_cos();
        let mut pts = Vec::new();
        let mut put = |x: f64, y: f64, z: f64| pts.push([c * x - s * y, s * x + c * y, z]);
        for i in 0..2000 {
            for j in 0..5 {
                let x = -500.0 + 1000.0 * (i as f64 + 0.5) / 2000.0;
                let y = -10.0 + 20.0 * j as f64 / 4.0;
                put(x, y, 52.0);
            }
        }
        for k in 0..200 {
            put(0.0, 0.0, 50.0 * k as f64 / 200.0);
        }
        for i in 0..300 {
            for j in 0..60 {
                put(-600.0 + 4.0 * i as f64, -120.0 + 4.0 * j as f64, 0.0);
            }
        }
        pts
    }

    /// A short, wide bridge: a deck 184 m × 20 m at z 50–52 on a yaw of 0.3, a
    /// tower of 30 m × 4 m across it at each quarter (up to z 80), terrain at z 0
    /// over a 320 m square.
    fn short_scene() -> Vec<[f64; 3]> {
        let (s, c) = 0.3f64.sin_cos();
        let mut pts = Vec::new();
        let mut put = |x: f64, y: f64, z: f64| pts.push([c * x - s * y, s * x + c * y, z]);
        for i in 0..736 {
            for j in 0..9 {
                put(
                    -92.0 + 184.0 * (i as f64 + 0.5) / 736.0,
                    -10.0 + 2.5 * j as f64,
                    52.0,
                );
            }
        }
        for x in [-46.0, 46.0] {
            for k in 0..80 {
                for j in 0..13 {
                    put(x, -15.0 + 2.5 * j as f64, 80.0 * k as f64 / 80.0);
                }
            }
        }
        for i in 0..80 {
            for j in 0..80 {
                put(-160.0 + 4.0 * i as f64, -160.0 + 4.0 * j as f64, 0.0);
            }
        }
        pts
    }

    #[test]
    fn a_box_across_the_bridge_turns_onto_its_length() {
        let pts = short_scene();
        // what the networks gave a 184 m × 51 m bridge: its width taken for the length
        let b = Obb7 {
            tx: 2.0,
            ty: -3.0,
            rz: wrap_half_pi(0.3 + std::f64::consts::FRAC_PI_2 + 0.02),
            dx: 238.0,
            dy: 75.0,
            tz: 40.0,
            dz: 82.0,
        };
        let r = refine_axis(&b, &pts, &AxisOptions::default()).unwrap();
        // a quarter turn, which leaves the estimate's 0.02 rad for refine_yaw
        assert!(
            (wrap_half_pi(r.obb.rz - 0.3) - 0.02).abs() < 1e-9,
            "yaw {}",
            r.obb.rz
        );
        assert_eq!(r.yaw_change.abs(), std::f64::consts::FRAC_PI_2);
        // turned about its centre, its extents and heights kept
        assert_eq!(
            (r.obb.tx, r.obb.ty, r.obb.dx, r.obb.dy, r.obb.tz, r.obb.dz),
            (b.tx, b.ty, b.dx, b.dy, b.tz, b.dz)
        );
        // which the tightening and the yaw refinement then bring to the bridge
        let inside = r.obb.crop(&pts);
        let t = r.obb.tighten(&inside, 0.005).unwrap();
        let f = refine_yaw(&t, &pts, &RefineOptions::default()).unwrap();
        assert!(
            wrap_half_pi(f.obb.rz - 0.3).abs() < 0.002,
            "yaw {}",
            f.obb.rz
        );
        // (the terrain, which spans the whole box, holds the length: the deck in it)
        assert!(f.obb.dx > 184.0 && f.obb.dx <= b.dx, "length {}", f.obb.dx);
        // (the towers are the widest part above the ground)
        assert!((f.obb.dy - 30.0).abs() < 2.0, "width {}", f.obb.dy);
        assert!(r.ratio > 10.0, "ratio {}", r.ratio);
        // and the turned box is one refine_axis keeps
        assert!(refine_axis(&r.obb, &pts, &AxisOptions::default()).is_none());
    }

    #[test]
    fn a_box_along_the_bridge_or_a_cloud_without_an_axis_is_not_turned() {
        let pts = short_scene();
        let along = Obb7 {
            tx: 0.0,
            ty: 0.0,
            rz: 0.3 + 0.3,
            dx: 200.0,
            dy: 60.0,
            tz: 40.0,
            dz: 82.0,
        };
        // 0.3 rad off: refine_yaw's business, not a turn
        assert!(refine_axis(&along, &pts, &AxisOptions::default()).is_none());
        // a square platform has no long axis: not turned at the default bar, nor at
        // any bar for the towers (92 m apart along the bridge, 30 m wide: a variance
        // ratio of about 28) above 28
        let platform: Vec<[f64; 3]> = (0..900)
            .map(|k| {
                [
                    -30.0 + 2.0 * (k % 30) as f64,
                    -30.0 + 2.0 * (k / 30) as f64,
                    40.0,
                ]
            })
            .chain(pts.iter().filter(|p| p[2] < 1.0).copied())
            .collect();
        let across = Obb7 {
            rz: 0.3 + std::f64::consts::FRAC_PI_2,
            ..along
        };
        assert!(refine_axis(&across, &platform, &AxisOptions::default()).is_none());
        let towers: Vec<[f64; 3]> = pts.iter().filter(|p| p[2] > 53.0).copied().collect();
        let strict = AxisOptions {
            min_ratio: 30.0,
            ..AxisOptions::default()
        };
        assert!(refine_axis(&across, &towers, &strict).is_none());
        assert!(refine_axis(&across, &towers, &AxisOptions::default()).is_some());
        // unusable options, an invalid box, no points
        let bad = AxisOptions {
            min_ratio: 0.5,
            ..AxisOptions::default()
        };
        assert!(refine_axis(&across, &pts, &bad).is_none());
        let flat = Obb7 { dz: 0.0, ..across };
        assert!(refine_axis(&flat, &pts, &AxisOptions::default()).is_none());
        assert!(refine_axis(&across, &[], &AxisOptions::default()).is_none());
    }

    #[test]
    fn a_yawed_wide_box_turns_onto_the_deck_and_narrows() {
        let pts = scene();
        // 0.02 rad off, 3 times too wide, 5 m off centre across
        let b = Obb7 {
            tx: -5.0 * 0.3f64.sin(),
            ty: 5.0 * 0.3f64.cos(),
            rz: 0.32,
            dx: 1000.0,
            dy: 60.0,
            tz: 26.0,
            dz: 53.0,
        };
        let r = refine_yaw(&b, &pts, &RefineOptions::default()).unwrap();
        assert!((r.obb.rz - 0.3).abs() < 0.0015, "yaw {}", r.obb.rz);
        assert!((r.obb.dy - 20.0).abs() < 1.0, "width {}", r.obb.dy);
        // centred on the deck again, length and heights kept
        let c = r.obb.footprint().xy_to_local(0.0, 0.0);
        assert!(c[1].abs() < 0.5, "lateral offset {}", c[1]);
        assert_eq!((r.obb.dx, r.obb.tz, r.obb.dz), (b.dx, b.tz, b.dz));
        assert!(r.width_after < r.width_before);
        // the terrain (which spans 240 m across) did not hold the width
        assert!(r.width_before < 60.0 * 1.5 + 1.0);
    }

    #[test]
    fn a_right_box_stays_and_bad_options_give_none() {
        let pts = scene();
        let b = Obb7 {
            tx: 0.0,
            ty: 0.0,
            rz: 0.3,
            dx: 1000.0,
            dy: 20.0,
            tz: 26.0,
            dz: 53.0,
        };
        let r = refine_yaw(&b, &pts, &RefineOptions::default()).unwrap();
        assert!(r.yaw_change.abs() <= 0.001, "{}", r.yaw_change);
        assert!((r.obb.dy - 20.0).abs() < 0.5);
        let bad = RefineOptions {
            step: 0.0,
            ..RefineOptions::default()
        };
        assert!(refine_yaw(&b, &pts, &bad).is_none());
        assert!(refine_yaw(&b, &pts[..10], &RefineOptions::default()).is_none());
    }

    #[test]
    fn stray_points_across_the_box_do_not_widen_it() {
        let mut pts = scene();
        // a floor of stray points over the whole box, 3 % of the deck's: 300 at
        // mid-height spread 45 m to each side
        let (s, c) = 0.3f64.sin_cos();
        for i in 0..300 {
            let x = -500.0 + 1000.0 * ((i * 37) % 300) as f64 / 300.0;
            let y = -45.0 + 90.0 * i as f64 / 300.0;
            pts.push([c * x - s * y, s * x + c * y, 26.0]);
        }
        let b = Obb7 {
            tx: 0.0,
            ty: 0.0,
            rz: 0.3,
            dx: 1000.0,
            dy: 60.0,
            tz: 26.0,
            dz: 53.0,
        };
        let r = refine_yaw(&b, &pts, &RefineOptions::default()).unwrap();
        // within a strip (0.7 m) of the deck's edges
        assert!((r.obb.dy - 20.0).abs() < 1.5, "width {}", r.obb.dy);
        // a tower 30 m across (the legs 2 m square, 600 points each) is kept whole
        let mut towered = pts.clone();
        for k in 0..600 {
            for leg in [-14.0, 14.0] {
                let (x, y) = (
                    -1.0 + 2.0 * (k % 10) as f64 / 9.0,
                    leg + (k % 7) as f64 / 6.0 - 0.5,
                );
                towered.push([c * x - s * y, s * x + c * y, 52.0 * k as f64 / 600.0]);
            }
        }
        let r = refine_yaw(&b, &towered, &RefineOptions::default()).unwrap();
        assert!((r.obb.dy - 29.0).abs() < 1.5, "towered width {}", r.obb.dy);
        let q = RefineOptions {
            width_density: 0.0,
            ..RefineOptions::default()
        };
        let r = refine_yaw(&b, &pts, &q).unwrap();
        assert!(r.obb.dy > 40.0, "quantile width {}", r.obb.dy);
    }

    fn deck_box(along: f64, dx: f64) -> Obb7 {
        let (s, c) = 0.3f64.sin_cos();
        Obb7 {
            tx: c * along,
            ty: s * along,
            rz: 0.3,
            dx,
            dy: 20.0,
            tz: 26.0,
            dz: 53.0,
        }
    }

    #[test]
    fn a_short_box_grows_to_the_deck_ends() {
        let pts = scene();
        // 800 m of the 1000 m deck, centred
        let r = refine_length(&deck_box(0.0, 800.0), &pts, &LengthOptions::default()).unwrap();
        assert!((r.obb.dx - 1000.0).abs() <= 16.0, "{r:?}");
        assert!((r.grown[0] - r.grown[1]).abs() <= 8.0, "{r:?}");
        assert!((r.deck_level - 26.0).abs() < 1.0, "{r:?}");
        assert_eq!(
            (r.obb.rz, r.obb.dy, r.obb.tz, r.obb.dz),
            (0.3, 20.0, 26.0, 53.0)
        );
        // 800 m of it, 50 m towards +x: grows more at −x, and is centred again
        let r = refine_length(&deck_box(50.0, 800.0), &pts, &LengthOptions::default()).unwrap();
        let along = r.obb.tx * 0.3f64.cos() + r.obb.ty * 0.3f64.sin();
        assert!((r.obb.dx - 1000.0).abs() <= 16.0, "{r:?}");
        assert!(along.abs() <= 8.0, "centre {along} {r:?}");
        assert!(r.grown[0] > r.grown[1] + 80.0, "{r:?}");
        // the right box stays
        let r = refine_length(&deck_box(0.0, 1000.0), &pts, &LengthOptions::default()).unwrap();
        assert_eq!(r.grown, [0.0, 0.0]);
    }

    #[test]
    fn a_bank_at_deck_level_is_not_taken_for_the_deck() {
        let mut pts = scene();
        // banks at the deck's height past both ends, 240 m across
        let (s, c) = 0.3f64.sin_cos();
        for i in 0..60 {
            for j in 0..60 {
                for sign in [-1.0, 1.0] {
                    let x = sign * (500.0 + 2.0 * i as f64);
                    let y = -120.0 + 4.0 * j as f64;
                    pts.push([c * x - s * y, s * x + c * y, 52.0]);
                }
            }
        }
        let r = refine_length(&deck_box(0.0, 1000.0), &pts, &LengthOptions::default()).unwrap();
        assert!(r.grown[0] <= 10.0 && r.grown[1] <= 10.0, "{r:?}");
        let bad = LengthOptions {
            bins: 2,
            ..LengthOptions::default()
        };
        assert!(refine_length(&deck_box(0.0, 800.0), &pts, &bad).is_none());
        // nothing at all in the box's middle: no deck level
        let empty: Vec<[f64; 3]> = pts.iter().filter(|p| p[2] < 1.0).copied().collect();
        assert!(refine_length(&deck_box(0.0, 800.0), &empty, &LengthOptions::default()).is_none());
    }

    /// The scene's deck box, tightened: its top at the deck (z 52).
    fn deck_top_box() -> Obb7 {
        Obb7 {
            tx: 0.0,
            ty: 0.0,
            rz: 0.3,
            dx: 1000.0,
            dy: 30.0,
            tz: 26.0,
            dz: 52.0,
        }
    }

    #[test]
    fn a_thin_tower_sets_the_top_that_a_quantile_cuts() {
        let mut pts = scene();
        let (s, c) = 0.3f64.sin_cos();
        // a tower at x = 200, two legs 12 m apart up to z = 120 with 60 points each:
        // 120 of ~28k points, under the 0.5 % a height quantile passes over
        for k in 0..60 {
            for leg in [-6.0, 6.0] {
                let (x, y, z) = (200.0, leg, 52.0 + 68.0 * k as f64 / 59.0);
                pts.push([c * x - s * y, s * x + c * y, z]);
            }
        }
        let inside = deck_top_box().crop(&pts);
        let tall = Obb7 {
            tz: 60.0,
            dz: 120.0,
            ..deck_top_box()
        };
        let q = tall.tighten(&tall.crop(&pts), 0.005).unwrap();
        assert!(
            q.tz + 0.5 * q.dz < 100.0,
            "the quantile top {}",
            q.tz + 0.5 * q.dz
        );
        assert!(!inside.is_empty());
        // the box's top at the deck: the tower above it is searched (reach 1.5)
        let opts = TopOptions {
            reach: 1.5,
            ..TopOptions::default()
        };
        let r = refine_top(&deck_top_box(), &pts, &opts).unwrap();
        let want = 52.0 + 68.0 * 56.0 / 59.0; // the legs' 4th highest point
        assert!((r.top_after - want).abs() < 1e-9, "{r:?}");
        assert_eq!(r.top_before, 52.0);
        // the bottom, the footprint and the yaw are kept
        let b = deck_top_box();
        assert!((r.obb.tz - 0.5 * r.obb.dz - (b.tz - 0.5 * b.dz)).abs() < 1e-9);
        assert_eq!(
            (r.obb.tx, r.obb.ty, r.obb.rz, r.obb.dx, r.obb.dy),
            (b.tx, b.ty, b.rz, b.dx, b.dy)
        );
    }

    #[test]
    fn stray_points_above_the_deck_do_not_raise_the_top() {
        let mut pts = scene();
        let (s, c) = 0.3f64.sin_cos();
        // 3 stray points in each of the 64 columns along, up to z 78 (k = 4 passes
        // them over)
        for i in 0..64 {
            for j in 0..3 {
                let (x, y, z) = (
                    -500.0 + 15.625 * (i as f64 + 0.5),
                    5.0,
                    60.0 + 6.0 * j as f64,
                );
                pts.push([c * x - s * y, s * x + c * y, z]);
            }
        }
        // the box's top 10 m above the deck: it comes down to the deck's points
        let b = Obb7 {
            tz: 31.0,
            dz: 62.0,
            ..deck_top_box()
        };
        let r = refine_top(&b, &pts, &TopOptions::default()).unwrap();
        assert!((r.top_after - 52.0).abs() < 1e-9, "{r:?}");
        // a fourth in one column is a member
        let (x, y) = (-500.0 + 15.625 * 0.5, 5.0);
        pts.push([c * x - s * y, s * x + c * y, 59.0]);
        let r = refine_top(&b, &pts, &TopOptions::default()).unwrap();
        assert!((r.top_after - 59.0).abs() < 1e-9, "{r:?}");
        let bad = TopOptions {
            k: 0,
            ..TopOptions::default()
        };
        assert!(refine_top(&b, &pts, &bad).is_none());
        // nothing above the bottom: no top
        let below: Vec<[f64; 3]> = pts.iter().filter(|p| p[2] < 0.0).copied().collect();
        assert!(refine_top(&b, &below, &TopOptions::default()).is_none());
    }
}
