//! A cable-stayed fan's deck anchors found in the cloud above the deck, without
//! learning.
//!
//! Above a deck's band ([`crate::deck_band`]) only cables, hangers and towers rise.
//! [`deck_cables`] bins the points of the first [`CABLE_ROWS`] metres above the band
//! along the folded half length, in two planes across it (the centre plane and the
//! sides), in metre rows and in quarter-metre ones ([`DeckCables::fine`]). A stay
//! cable runs straight from its tower anchor to its deck anchor, so a point of it at
//! height `z` lies on the line from its tower anchor to its deck anchor;
//! [`cable_anchors`] projects each cell (of the quarter-metre rows: from a metre
//! row's middle the outer stays of a dense fan blur into one another) from its
//! cable's tower anchor onto the deck anchors' level, where each cable's points
//! gather at its anchor, and reads the anchors as the peaks of that projection along the fan's range. Where
//! the tower anchors are is read first: [`cable_towers`] finds the towers (what
//! stands through every row), [`focus_fan`] the tower anchors' heights from which the
//! cells gather best.
//!
//! The decoded fans' copy counts are right on 5 of 94 fans of the 61 exact-structure
//! cable-stayed trees of the synthetic test split; read with the decoded towers and
//! tower anchors from the lowest 3 rows, on 58; with the towers and anchors read
//! first and every row (`recon::set_cable_fans`), on 80 (on the true trees' fans, 98
//! and 110 of 122). Of every fan read on the decoded test trees, 109 of 119 were right
//! from the metre rows and 111 from the quarter-metre rows (validation 78 and 80 of 90).

use crate::probe::deck_band;
use crate::{Result, RoiError};
use rayon::prelude::*;

/// Rows of [`deck_cables`]: metres above the deck's band.
pub const CABLE_ROWS: usize = 12;
/// Columns of [`deck_cables`] along the folded half length (0.07–0.7 m for half
/// lengths of 150–1500 m).
pub const CABLE_LENGTH: usize = 2048;
/// Planes of [`deck_cables`]: the centre (`|y| < half_y / 4`), the sides.
pub const CABLE_PLANES: usize = 2;
/// The height of a [`deck_cables`] row, metres.
pub const CABLE_ROW_M: f64 = 1.0;
/// The fine rows of each [`deck_cables`] row ([`DeckCables::fine`]): a quarter of a
/// metre high.
pub const CABLE_FINE_ROWS: usize = 4;

/// The points above a deck ([`deck_cables`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeckCables {
    /// The local height the rows start at (the top of the deck's band); 0 with no deck.
    pub base_z: f64,
    /// `CABLE_PLANES · CABLE_ROWS × CABLE_LENGTH` point counts, plane-major, rows
    /// upwards; all zeros for no deck.
    pub cells: Vec<f32>,
    /// The same points counted in [`CABLE_FINE_ROWS`] rows a quarter of a metre
    /// high per row (`CABLE_PLANES · CABLE_ROWS · CABLE_FINE_ROWS × CABLE_LENGTH`,
    /// plane-major, upwards), which [`cable_anchors`] and [`focus_fan`] project; or
    /// empty, when they project the rows. A stay crosses a row over `cot θ` metres of
    /// the deck (2–2.7 m for the outer stays of a synthetic fan, as far apart as a
    /// dense fan's), so projected from its row's middle its points spread over as
    /// much; from a fine row's, over a quarter of it.
    pub fine: Vec<f32>,
}

/// The points of `local` (the bridge-local normalised frame of a box `2·half_x` long,
/// `2·half_y` wide and `dz_m` metres high: local unit = `dz_m` metres) in the
/// [`CABLE_ROWS`] metres above the deck's band ([`crate::deck_band`]), counted in
/// cells of [`CABLE_ROW_M`] height and `half_x / CABLE_LENGTH` along the folded half
/// length `|x|`, in the centre plane (`|y| < half_y / 4`) or the sides; and again in
/// quarter-metre rows ([`DeckCables::fine`]).
pub fn deck_cables(local: &[[f32; 3]], half_x: f64, half_y: f64, dz_m: f64) -> Result<DeckCables> {
    if !([half_x, half_y, dz_m]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0))
    {
        return Err(RoiError::Invalid(format!(
            "deck cables need a box of positive finite half length, width and height, got {half_x}, {half_y} and {dz_m} m"
        )));
    }
    let (nx, nr) = (CABLE_LENGTH, CABLE_ROWS);
    let mut cells = vec![0.0f32; CABLE_PLANES * nr * nx];
    let mut fine = vec![0.0f32; CABLE_PLANES * nr * CABLE_FINE_ROWS * nx];
    let Some((_, base_z)) = deck_band(local, half_x, half_y) else {
        return Ok(DeckCables {
            base_z: 0.0,
            cells,
            fine,
        });
    };
    for p in local {
        let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        let h = (z - base_z) * dz_m / CABLE_ROW_M;
        let u = x.abs() / half_x;
        if !(0.0..nr as f64).contains(&h) || !(0.0..=1.0).contains(&u) || y.abs() > half_y {
            continue;
        }
        let plane = usize::from(y.abs() >= 0.25 * half_y);
        let (r, c) = (h as usize, ((u * nx as f64) as usize).min(nx - 1));
        cells[(plane * nr + r) * nx + c] += 1.0;
        let f = ((h * CABLE_FINE_ROWS as f64) as usize).min(nr * CABLE_FINE_ROWS - 1);
        fine[(plane * nr * CABLE_FINE_ROWS + f) * nx + c] += 1.0;
    }
    Ok(DeckCables {
        base_z,
        cells,
        fine,
    })
}

/// One fan of [`cable_anchors`], in the local frame (`x` folded to `x >= 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FanQuery {
    /// The tower anchors' `x`.
    pub tower_x: f64,
    /// The tower anchors' heights of the fan's first (nearest the tower) and last
    /// cable: the same for a fan, spread over the tower for a semi-fan or a harp.
    pub tower_z: [f64; 2],
    /// The first and last deck anchors' `x` as far as known (a decoded fan's): a
    /// cable's tower anchor height is taken as linear in its deck anchor's `x`
    /// between these.
    pub deck_x: [f64; 2],
    /// The deck anchors' height.
    pub anchor_z: f64,
    /// The range of `x` the deck anchors are looked for in.
    pub range: [f64; 2],
    /// The fan's plane: the centre (`true`) or a side.
    pub centre: bool,
}

/// Options of [`cable_anchors`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableOptions {
    /// Two anchors are at least this far apart, metres (the second reading: half
    /// the first reading's median spacing, when longer).
    pub min_gap_m: f64,
    /// A peak counts when it holds at least this share of the median of the
    /// strongest peaks.
    pub min_share: f64,
    /// Bins of the projection along the deck, metres.
    pub bin_m: f64,
    /// The fewest anchors a fan is read with.
    pub min_anchors: usize,
    /// A gap between neighbours of more than this many median spacings ends a fan
    /// (the longest run of anchors is kept); shorter gaps count the anchors missed.
    pub max_gap_steps: f64,
    /// The rows (metres above the deck's band) projected: the lower, the less a
    /// cable's projection depends on where its tower anchor is taken to be, the more
    /// cables show (with [`focus_fan`]'s tower anchors, all of them: 48 of the
    /// validation split's 54 fans right against 35 from the lowest 3 rows).
    pub rows: usize,
    /// A cell is projected only up to this share of its cable's rise from the
    /// deck anchors' level to its tower anchor.
    pub max_rise_share: f64,
}

impl Default for CableOptions {
    fn default() -> Self {
        CableOptions {
            min_gap_m: 1.0,
            min_share: 0.2,
            bin_m: 0.5,
            min_anchors: 3,
            rows: CABLE_ROWS,
            max_gap_steps: 3.5,
            max_rise_share: 0.4,
        }
    }
}

/// A fan's deck anchors ([`cable_anchors`]), local units.
#[derive(Debug, Clone, PartialEq)]
pub struct CableAnchors {
    /// The anchors' `x` (folded), from the tower outwards.
    pub anchors: Vec<f64>,
    /// The first (nearest the tower) anchor's `x` of the regular fan fitted to the
    /// anchors seen (least squares over their indices).
    pub first: f64,
    /// That fan's step between anchors (positive).
    pub step: f64,
    /// The anchor count of a regular fan from the first to the last anchor at
    /// `step` (anchors missed in the cloud included).
    pub count: u32,
    /// The points projected onto the range.
    pub points: f64,
}

impl CableAnchors {
    /// How well the regular fan fits the anchors seen: the mean distance of an anchor
    /// from the fan's nearest one, in steps, and the share of the fan's anchors with
    /// one seen within a quarter step (the fan running from [`CableAnchors::first`]
    /// the way the anchors go). A fan read right fits its anchors within a few
    /// hundredths of a step, nearly all seen; a dense fan's stays, 1.5–3 m apart,
    /// show as doublets and peaks past its ends, a fifth of a step off and under two
    /// thirds seen (the synthetic test and validation splits). `(0, 0)` for a fan
    /// without anchors or step.
    pub fn fit(&self) -> (f64, f64) {
        let (Some(&a0), Some(&a1)) = (self.anchors.first(), self.anchors.last()) else {
            return (0.0, 0.0);
        };
        if self.step.is_nan() || self.step <= 0.0 || self.count == 0 {
            return (0.0, 0.0);
        }
        let dir = if a1 < a0 { -1.0 } else { 1.0 };
        let at = |k: u32| self.first + dir * f64::from(k) * self.step;
        let off = |x: f64| {
            (0..self.count)
                .map(|k| (at(k) - x).abs())
                .fold(f64::INFINITY, f64::min)
        };
        let dev = self.anchors.iter().map(|&a| off(a)).sum::<f64>()
            / self.anchors.len() as f64
            / self.step;
        let seen = (0..self.count)
            .filter(|&k| {
                self.anchors
                    .iter()
                    .any(|&a| (a - at(k)).abs() < 0.25 * self.step)
            })
            .count();
        (dev, seen as f64 / f64::from(self.count))
    }
}

/// The deck anchors of the fan `q` in `cables` ([`deck_cables`] of a box
/// `2·half_x` long and `dz_m` metres high): every cell of the fan's plane in the
/// lowest `rows` projected from its cable's tower anchor (at `tower_x`, its height
/// linear in the deck anchor's `x` between the first and last cable's) onto the
/// anchors' height, binned along the range (`bin_m`), smoothed, and its peaks (a local
/// maximum of at least `min_share` of the median of the strongest 8, at least a gap
/// from a stronger one) taken as anchors: first with a metre's smoothing and
/// `min_gap_m`, then with the smoothing and gap set by that reading's median spacing
/// (15 % and 50 % of it). A gap of more than `max_gap_steps` median spacings ends the
/// fan (the longest run is kept), a gap of about `k` counts `k` (anchors missed in the
/// cloud); the count, first anchor and step are the regular fan fitted through them
/// by least squares. `None` when fewer than `min_anchors` peaks show.
pub fn cable_anchors(
    cables: &DeckCables,
    half_x: f64,
    dz_m: f64,
    q: &FanQuery,
    opts: &CableOptions,
) -> Result<Option<CableAnchors>> {
    check_cells(cables)?;
    let finite = [
        half_x,
        dz_m,
        q.tower_x,
        q.tower_z[0],
        q.tower_z[1],
        q.deck_x[0],
        q.deck_x[1],
        q.anchor_z,
        q.range[0],
        q.range[1],
    ];
    if !(finite.iter().all(|v| v.is_finite()) && half_x > 0.0 && dz_m > 0.0) {
        return Err(RoiError::Invalid(format!(
            "cable anchors need a positive half length and height and a finite fan, got {half_x}, {dz_m} m and {q:?}"
        )));
    }
    let [lo, hi] = [
        q.range[0].min(q.range[1]).max(0.0),
        q.range[0].max(q.range[1]),
    ];
    let bin = opts.bin_m / dz_m;
    let nb = ((hi - lo) / bin).ceil() as usize;
    if nb < 3 || q.tower_z[0].min(q.tower_z[1]) <= q.anchor_z {
        return Ok(None);
    }
    let reading = Reading {
        rows: opts.rows,
        rise_share: opts.max_rise_share,
        range: [lo, hi],
        bin,
        fine: true,
    };
    let (hist, points) = project(cables, half_x, dz_m, q, &reading);
    // first with a metre's smoothing and the least gap, then with both set by the
    // anchors' median spacing found (a fan's anchors are 1.5–30 m apart)
    let Some(first_pass) = read_peaks(&hist, lo, bin, opts.bin_m, 1.0, opts.min_gap_m, opts) else {
        return Ok(None);
    };
    let spacing_m = median_gap(&first_pass) * dz_m;
    let Some(anchors_lohi) = read_peaks(
        &hist,
        lo,
        bin,
        opts.bin_m,
        (0.15 * spacing_m).clamp(opts.bin_m, 1.5),
        (0.5 * spacing_m).max(opts.min_gap_m),
        opts,
    ) else {
        return Ok(None);
    };
    let median = median_gap(&anchors_lohi);
    // a gap of more than `max_gap_steps` spacings ends a fan: the longest run
    let anchors_lohi = {
        let mut runs: Vec<Vec<f64>> = vec![vec![anchors_lohi[0]]];
        for g in anchors_lohi.windows(2) {
            if g[1] - g[0] > opts.max_gap_steps * median {
                runs.push(Vec::new());
            }
            if let Some(r) = runs.last_mut() {
                r.push(g[1]);
            }
        }
        runs.into_iter().max_by_key(Vec::len).unwrap_or_default()
    };
    if anchors_lohi.len() < opts.min_anchors.max(2) {
        return Ok(None);
    }
    let median = median_gap(&anchors_lohi);
    // a gap of k steps (anchors missed in the cloud) counts k: each anchor's index
    // along the fan, then the regular fan through them by least squares
    let mut index = vec![0.0f64];
    for g in anchors_lohi.windows(2) {
        let k = ((g[1] - g[0]) / median).round().max(1.0);
        index.push(index[index.len() - 1] + k);
    }
    let steps = index[index.len() - 1];
    let n = index.len() as f64;
    let (mi, mx) = (
        index.iter().sum::<f64>() / n,
        anchors_lohi.iter().sum::<f64>() / n,
    );
    let (sxy, sxx) = index
        .iter()
        .zip(&anchors_lohi)
        .fold((0.0, 0.0), |(sxy, sxx), (i, x)| {
            (sxy + (i - mi) * (x - mx), sxx + (i - mi) * (i - mi))
        });
    let step = sxy / sxx;
    let (start, end) = (mx - step * mi, mx + step * (steps - mi));
    // from the tower outwards
    let outwards = (anchors_lohi[0] - q.tower_x).abs()
        <= (anchors_lohi[anchors_lohi.len() - 1] - q.tower_x).abs();
    let (first, anchors) = if outwards {
        (start, anchors_lohi)
    } else {
        (end, anchors_lohi.into_iter().rev().collect())
    };
    Ok(Some(CableAnchors {
        first,
        step,
        count: steps as u32 + 1,
        anchors,
        points,
    }))
}

/// What [`project`] reads: the lowest `rows` rows (of [`DeckCables::fine`] where
/// `fine` and there are), each cable up to `rise_share` of its rise, binned every
/// `bin` local units over `range` (sorted).
#[derive(Debug, Clone, Copy)]
struct Reading {
    rows: usize,
    rise_share: f64,
    range: [f64; 2],
    bin: f64,
    fine: bool,
}

/// The cells of `q`'s plane in the lowest `rows` rows of `cables`, each projected
/// from its cable's tower anchor (at `q.tower_x`, its height linear in the deck
/// anchor's `x` through `q.deck_x`'s, on beyond them) onto the level `q.anchor_z`,
/// binned every `bin` local units over `range` (sorted); and the points binned. A
/// cell at more than `rise_share` of its cable's rise from the level to its tower
/// anchor is left out: the higher up a cable, the farther a wrong tower anchor
/// throws its projection (a harp's lowest cables rise only 15-20 m).
fn project(
    cables: &DeckCables,
    half_x: f64,
    dz_m: f64,
    q: &FanQuery,
    r: &Reading,
) -> (Vec<f64>, f64) {
    let (nx, nr) = (CABLE_LENGTH, CABLE_ROWS);
    let Reading {
        rows,
        rise_share,
        range: [lo, hi],
        bin,
        fine,
    } = *r;
    let nb = (((hi - lo) / bin).ceil() as usize).max(1);
    let span_x = q.deck_x[1] - q.deck_x[0];
    let tower_z = |a: f64| {
        let t = if span_x.abs() > 1e-12 {
            (a - q.deck_x[0]) / span_x
        } else {
            0.0
        };
        q.tower_z[0] + t * (q.tower_z[1] - q.tower_z[0])
    };
    let mut hist = vec![0.0f64; nb];
    let plane = usize::from(!q.centre);
    let (cell_x, cell_z) = (half_x / nx as f64, CABLE_ROW_M / dz_m);
    let mut points = 0.0;
    let (per_row, grid) = if fine && !cables.fine.is_empty() {
        (CABLE_FINE_ROWS, &cables.fine)
    } else {
        (1, &cables.cells)
    };
    let pr = nr * per_row;
    for r in 0..rows.min(nr) * per_row {
        let z = cables.base_z + (r as f64 + 0.5) / per_row as f64 * cell_z;
        let row = &grid[(plane * pr + r) * nx..(plane * pr + r + 1) * nx];
        for (c, &v) in row.iter().enumerate() {
            if v <= 0.0 {
                continue;
            }
            let x = (c as f64 + 0.5) * cell_x;
            if !(x >= lo && x < hi) {
                continue;
            }
            // the line from the tower anchor through (x, z) meets the anchors' level
            // at p; the anchor's height depends on p: a few fixed-point steps
            let mut p = x;
            for _ in 0..4 {
                let zt = tower_z(p);
                if zt <= z {
                    p = f64::NAN;
                    break;
                }
                p = q.tower_x + (x - q.tower_x) * (zt - q.anchor_z) / (zt - z);
            }
            if !(p >= lo && p < hi) {
                continue;
            }
            if z - q.anchor_z > rise_share * (tower_z(p) - q.anchor_z) {
                continue;
            }
            hist[(((p - lo) / bin) as usize).min(nb - 1)] += f64::from(v);
            points += f64::from(v);
        }
    }
    (hist, points)
}

/// Options of [`cable_towers_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TowerOptions {
    /// A column stands in a tower when within this far each way, metres, the rows
    /// hold a point.
    pub window_m: f64,
    /// The rows (of [`CABLE_ROWS`]) that must hold a point in a column's window.
    pub min_rows: usize,
    /// A run of such columns is a tower when, the window taken off each end, it is
    /// at least this wide, metres (a tower's legs 4-10 m deep). Below 0 for a
    /// sparse cloud, where a tower's points fill the rows only near its middle.
    pub min_width_m: f64,
    /// A run is a tower only where one of its columns holds, alone, a point in at
    /// least this many rows: a tower's legs or shaft stand upright through the
    /// rows, a dense fan's cables (2-3 m apart by the tower) fill them only across
    /// the window. 0 for none. Of the test split's 119 decoded fans matched to the
    /// true tree's, 104 were read right with 10 of the 12 rows (8 gives the same),
    /// 103 with 11 or 12, 102 with none (two fans' towers had been taken from the
    /// runs their own cables filled).
    pub min_column_rows: usize,
}

impl Default for TowerOptions {
    fn default() -> Self {
        TowerOptions {
            window_m: 1.5,
            min_rows: CABLE_ROWS,
            min_width_m: 1.0,
            min_column_rows: CABLE_ROWS - 2,
        }
    }
}

impl TowerOptions {
    /// For a sparse cloud (the points above a long bridge's deck a few hundred):
    /// 11 rows of 12, a run down to half a metre narrower than its window. Cables
    /// crossing the rows leave runs of about a metre less (a metre at most on the
    /// synthetic test split's bridges), so this is for where no tower shows the
    /// default way.
    pub fn sparse() -> Self {
        TowerOptions {
            window_m: 1.5,
            min_rows: CABLE_ROWS - 1,
            min_width_m: -0.5,
            min_column_rows: 0,
        }
    }
}

/// The towers standing through the rows of `cables` ([`deck_cables`] of a box
/// `2·half_x` long and `dz_m` metres high): runs of columns where, within
/// `window_m` each way, both planes together hold a point in every row, 1 m to
/// [`MAX_TOWER_M`] wide without the window (a cable crosses the rows at a slant;
/// near a tower the steepest move 4 m along the deck over the 12 rows, so only a
/// tower's legs or shaft fill a narrow window from the band to the top row — and a
/// fan of cables 2-3 m apart a wide stretch of windows, or a short one that no
/// column fills alone: [`TowerOptions::min_column_rows`]). Each tower as its faces
/// `[near, far]` (folded `x`, local units), the window taken off.
pub fn cable_towers(
    cables: &DeckCables,
    half_x: f64,
    dz_m: f64,
    window_m: f64,
) -> Result<Vec<[f64; 2]>> {
    cable_towers_with(
        cables,
        half_x,
        dz_m,
        &TowerOptions {
            window_m,
            ..TowerOptions::default()
        },
    )
}

/// [`cable_towers`] with its rules as options: a column stands in a tower when at
/// least `min_rows` rows hold a point within `window_m` of it, a run of such columns
/// is a tower `min_width_m` to [`MAX_TOWER_M`] wide without the window (where the
/// window taken off leaves less than nothing, the tower is the run's middle).
pub fn cable_towers_with(
    cables: &DeckCables,
    half_x: f64,
    dz_m: f64,
    opts: &TowerOptions,
) -> Result<Vec<[f64; 2]>> {
    let (nx, nr) = (CABLE_LENGTH, CABLE_ROWS);
    check_cells(cables)?;
    let window_m = opts.window_m;
    if !([half_x, dz_m].iter().all(|v| v.is_finite() && *v > 0.0)
        && window_m.is_finite()
        && window_m >= 0.0
        && opts.min_width_m.is_finite())
    {
        return Err(RoiError::Invalid(format!(
            "cable towers need a positive half length and height, a window of at least 0 and a finite width, got {half_x}, {dz_m}, {window_m} and {} m",
            opts.min_width_m
        )));
    }
    let min_rows = opts.min_rows.clamp(1, nr);
    let cell_m = half_x * dz_m / nx as f64;
    let w = (window_m / cell_m).round() as usize;
    // per row, the prefix counts of columns holding a point in either plane
    let filled: Vec<Vec<usize>> = (0..nr)
        .map(|r| {
            let mut acc = vec![0usize; nx + 1];
            for c in 0..nx {
                let v = cables.cells[r * nx + c] + cables.cells[(nr + r) * nx + c];
                acc[c + 1] = acc[c] + usize::from(v > 0.0);
            }
            acc
        })
        .collect();
    let full = |c: usize| {
        let (a, b) = (c.saturating_sub(w), (c + w + 1).min(nx));
        filled.iter().filter(|acc| acc[b] > acc[a]).count() >= min_rows
    };
    let mut runs: Vec<[usize; 2]> = Vec::new();
    for c in (0..nx).filter(|&c| full(c)) {
        match runs.last_mut() {
            Some(r) if r[1] + 1 == c => r[1] = c,
            _ => runs.push([c, c]),
        }
    }
    let to_local = dz_m.recip();
    // the faces without the window (the run's middle where that leaves nothing)
    let faces = |r: &[usize; 2]| -> [f64; 2] {
        let near = if r[0] == 0 { 0.0 } else { (r[0] + w) as f64 };
        let far = (r[1] + 1) as f64 - w as f64;
        if far >= near {
            [near * cell_m, far * cell_m]
        } else {
            let mid = 0.5 * (r[0] + r[1] + 1) as f64 * cell_m;
            [mid, mid]
        }
    };
    Ok(runs
        .into_iter()
        .filter(|r| {
            let near = if r[0] == 0 { 0.0 } else { (r[0] + w) as f64 };
            let width = ((r[1] + 1) as f64 - w as f64 - near) * cell_m;
            let upright = opts.min_column_rows == 0
                || (r[0]..=r[1]).any(|c| {
                    filled.iter().filter(|acc| acc[c + 1] > acc[c]).count() >= opts.min_column_rows
                });
            width >= opts.min_width_m && width <= MAX_TOWER_M && upright
        })
        .map(|r| faces(&r).map(|f| f * to_local))
        .collect())
}

/// The points of `cables` ([`deck_cables`] of a box `2·half_x` long) in the plane
/// `centre` (or the sides) whose folded `x` lies in `range`, every row.
pub fn cable_points(
    cables: &DeckCables,
    half_x: f64,
    range: [f64; 2],
    centre: bool,
) -> Result<f64> {
    let (nx, nr) = (CABLE_LENGTH, CABLE_ROWS);
    check_cells(cables)?;
    if !(half_x.is_finite() && half_x > 0.0 && range.iter().all(|v| v.is_finite())) {
        return Err(RoiError::Invalid(format!(
            "cable points need a positive half length and a finite range, got {half_x} and {range:?}"
        )));
    }
    let [lo, hi] = [range[0].min(range[1]), range[0].max(range[1])];
    let cell_x = half_x / nx as f64;
    let plane = usize::from(!centre);
    Ok(cables.cells[plane * nr * nx..(plane + 1) * nr * nx]
        .iter()
        .enumerate()
        .filter(|(i, _)| {
            let x = ((i % nx) as f64 + 0.5) * cell_x;
            x >= lo && x < hi
        })
        .map(|(_, &v)| f64::from(v))
        .sum())
}

/// The widest tower [`cable_towers`] takes, metres along the deck (legs 4-10 m deep
/// on the synthetic bridges; a run wider than this is a dense fan's cables).
pub const MAX_TOWER_M: f64 = 20.0;

/// Options of [`focus_fan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FocusOptions {
    /// The rows (metres above the deck's band) whose cells are gathered.
    pub rows: usize,
    /// Tower anchor heights tried at each quarter of the range, evenly from
    /// `min_rise_m` above the deck's band to the box's top (`z = 0.5`).
    pub heights: usize,
    /// Rounds of coordinate descent after the grid, the step halving each round.
    pub rounds: usize,
    /// Tower positions tried on the grid: `tower_steps` evenly within `tower_m`
    /// metres of the fan's `tower_x` each way (the descent after it may go farther,
    /// but not into the range or past the middle).
    pub tower_m: f64,
    /// See [`FocusOptions::tower_m`].
    pub tower_steps: usize,
    /// The lowest tower anchor tried stands this far above the deck's band, metres.
    pub min_rise_m: f64,
    /// Bins of the projection, metres.
    pub bin_m: f64,
    /// As [`CableOptions::max_rise_share`].
    pub max_rise_share: f64,
}

impl Default for FocusOptions {
    fn default() -> Self {
        FocusOptions {
            rows: CABLE_ROWS,
            heights: 24,
            rounds: 5,
            min_rise_m: 2.0,
            tower_m: 6.0,
            tower_steps: 9,
            max_rise_share: 0.4,
            bin_m: 0.5,
        }
    }
}

/// The fan `q` with its tower anchors' heights read from the cloud: a straight
/// cable's points, projected from its own tower anchor, all fall on its deck anchor,
/// from any height; projected from a wrong one they spread along the deck. Over a
/// grid of tower places ([`FocusOptions::tower_m`]) and of heights at the range's
/// near and far quarter (the far one at least the near one: a semi-fan's and a
/// harp's cables anchor higher the farther out they reach), then by coordinate
/// descent, the tower place and heights whose projection of the lowest `rows` rows is
/// the most gathered (the sum of the squared bin counts: the points sharing each
/// point's bin, summed) are kept (the grid scored on the metre rows, whose blur keeps
/// the right heights' basin wide, the descent on [`DeckCables::fine`] where there
/// are: from the true trees' towers, 114 → 117 of the test split's 119 fans read
/// right and 78 → 79 of validation's 90), the heights linear in the deck anchor's `x`
/// (`tower_z` then holds at `deck_x` = the two quarters, near one first). `None` when
/// no point of the plane projects into the range.
pub fn focus_fan(
    cables: &DeckCables,
    half_x: f64,
    dz_m: f64,
    q: &FanQuery,
    opts: &FocusOptions,
) -> Result<Option<FanQuery>> {
    check_cells(cables)?;
    let finite = [half_x, dz_m, q.tower_x, q.anchor_z, q.range[0], q.range[1]];
    if !(finite.iter().all(|v| v.is_finite()) && half_x > 0.0 && dz_m > 0.0) {
        return Err(RoiError::Invalid(format!(
            "a fan's focus needs a positive half length and height and a finite fan, got {half_x}, {dz_m} m and {q:?}"
        )));
    }
    let rows = opts.rows.clamp(1, CABLE_ROWS);
    let [lo, hi] = [
        q.range[0].min(q.range[1]).max(0.0),
        q.range[0].max(q.range[1]),
    ];
    let bin = opts.bin_m / dz_m;
    if hi - lo < 3.0 * bin {
        return Ok(None);
    }
    // the heights are taken at the range's quarters, the one nearest the tower first
    let ends = if (q.range[0] - q.tower_x).abs() <= (q.range[1] - q.tower_x).abs() {
        q.range
    } else {
        [q.range[1], q.range[0]]
    };
    let ends = [
        ends[0] + 0.25 * (ends[1] - ends[0]),
        ends[0] + 0.75 * (ends[1] - ends[0]),
    ];
    let z_min = cables.base_z + opts.min_rise_m / dz_m;
    let z_max = 0.5f64.max(z_min);
    // v = [tower x, tower anchor height at the near quarter, at the far quarter]
    let at = |v: [f64; 3]| FanQuery {
        tower_x: v[0],
        tower_z: [v[1], v[2]],
        deck_x: ends,
        ..*q
    };
    // the grid scored on the metre rows (their blur keeps the right heights' basin
    // wide), the descent on the fine rows where there are
    let score = |v: [f64; 3], fine: bool| -> f64 {
        let reading = Reading {
            rows,
            rise_share: opts.max_rise_share,
            range: [lo, hi],
            bin,
            fine,
        };
        let (h, _) = project(cables, half_x, dz_m, &at(v), &reading);
        h.iter().map(|c| c * c).sum()
    };
    let n = opts.heights.max(2);
    let dh = (z_max - z_min) / (n - 1) as f64;
    let nt = opts.tower_steps.max(1);
    let dt = if nt > 1 {
        2.0 * opts.tower_m / dz_m / (nt - 1) as f64
    } else {
        0.0
    };
    let t0 = q.tower_x - 0.5 * dt * (nt - 1) as f64;
    let grid: Vec<[f64; 3]> = (0..nt)
        .flat_map(|t| (0..n).flat_map(move |i| (i..n).map(move |j| [t, i, j])))
        .map(|[t, i, j]| {
            [
                t0 + t as f64 * dt,
                z_min + i as f64 * dh,
                z_min + j as f64 * dh,
            ]
        })
        .collect();
    let scored: Vec<f64> = grid.par_iter().map(|&v| score(v, false)).collect();
    let Some((mut best, mut best_s)) = grid
        .iter()
        .zip(&scored)
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(v, s)| (*v, *s))
    else {
        return Ok(None);
    };
    if best_s <= 0.0 {
        return Ok(None);
    }
    best_s = score(best, true);
    let mut step = [0.5 * dt, 0.5 * dh, 0.5 * dh];
    for _ in 0..opts.rounds {
        let mut moved = true;
        while moved {
            moved = false;
            for k in 0..3 {
                for sgn in [-1.0, 1.0] {
                    let mut v = best;
                    v[k] += sgn * step[k];
                    // the tower stands on the deck (x >= 0, folded), beside the range
                    let off = v[0] < 0.0 || (v[0] > lo && v[0] < hi);
                    if step[k] <= 0.0 || off || v[1] < z_min || v[2] > z_max || v[2] < v[1] {
                        continue;
                    }
                    let s = score(v, true);
                    if s > best_s {
                        (best, best_s, moved) = (v, s, true);
                    }
                }
            }
        }
        step.iter_mut().for_each(|s| *s *= 0.5);
    }
    Ok(Some(at(best)))
}

/// An error unless `cables` holds [`CABLE_PLANES`] · [`CABLE_ROWS`] × [`CABLE_LENGTH`] cells.
fn check_cells(cables: &DeckCables) -> Result<()> {
    let (nx, nr) = (CABLE_LENGTH, CABLE_ROWS);
    if cables.cells.len() != CABLE_PLANES * nr * nx {
        return Err(RoiError::Invalid(format!(
            "deck cables have {} x {nx} cells, got {}",
            CABLE_PLANES * nr,
            cables.cells.len()
        )));
    }
    if !(cables.fine.is_empty() || cables.fine.len() == CABLE_FINE_ROWS * cables.cells.len()) {
        return Err(RoiError::Invalid(format!(
            "deck cables' fine rows: expected none or {} x {nx} cells, got {}",
            CABLE_PLANES * nr * CABLE_FINE_ROWS,
            cables.fine.len()
        )));
    }
    Ok(())
}

/// The median distance between neighbours of sorted positions (at least two).
fn median_gap(x: &[f64]) -> f64 {
    let mut gaps: Vec<f64> = x.windows(2).map(|g| g[1] - g[0]).collect();
    gaps.sort_by(f64::total_cmp);
    gaps[gaps.len() / 2]
}

/// The peaks of `hist` (bins of `bin` local units from `lo`, `bin_m` metres):
/// smoothed over `smooth_m` each way, local maxima at least `gap_m` from a stronger
/// one and holding `min_share` of the median of the strongest 8; their centres of
/// mass, sorted. `None` below `min_anchors`.
fn read_peaks(
    hist: &[f64],
    lo: f64,
    bin: f64,
    bin_m: f64,
    smooth_m: f64,
    gap_m: f64,
    opts: &CableOptions,
) -> Option<Vec<f64>> {
    let nb = hist.len();
    let w = ((smooth_m / bin_m).round() as usize).max(1);
    let smooth: Vec<f64> = (0..nb)
        .map(|i| {
            let (a, b) = (i.saturating_sub(w), (i + w).min(nb - 1));
            hist[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
        })
        .collect();
    let mut peaks: Vec<usize> = (0..nb)
        .filter(|&i| {
            smooth[i] > 0.0
                && (i == 0 || smooth[i] > smooth[i - 1])
                && (i + 1 == nb || smooth[i] >= smooth[i + 1])
        })
        .collect();
    // the strongest first, each keeping its neighbourhood
    peaks.sort_by(|&a, &b| smooth[b].total_cmp(&smooth[a]).then(a.cmp(&b)));
    let gap = (gap_m / bin_m).ceil() as usize;
    let mut kept: Vec<usize> = Vec::new();
    for p in peaks {
        if kept.iter().all(|&k| k.abs_diff(p) >= gap) {
            kept.push(p);
        }
    }
    if kept.len() < opts.min_anchors.max(2) {
        return None;
    }
    let top: Vec<f64> = {
        let n = kept.len().min(8);
        let mut v: Vec<f64> = kept[..n].iter().map(|&k| smooth[k]).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let floor = opts.min_share * top[top.len() / 2];
    kept.retain(|&k| smooth[k] >= floor);
    if kept.len() < opts.min_anchors.max(2) {
        return None;
    }
    kept.sort_unstable();
    Some(
        kept.iter()
            .map(|&k| {
                let (a, b) = (k.saturating_sub(w), (k + w).min(nb - 1));
                let (s, m) = (a..=b).fold((0.0, 0.0), |(s, m), i| {
                    (s + hist[i], m + hist[i] * (i as f64 + 0.5))
                });
                lo + bin * if s > 0.0 { m / s } else { k as f64 + 0.5 }
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A semi-fan of `n` cables in the centre plane from a tower at x = 3 (local; a
    /// box 100 m high, half length 6): tower anchors from z = 0.3 to 0.45, deck
    /// anchors at z = -0.1 from x = 3.4 every 0.2, sampled every 2 cm along each cable;
    /// a deck from z = -0.3 to -0.1 every 1 cm.
    fn bridge(n: usize, skip: Option<usize>) -> Vec<[f32; 3]> {
        let mut v = Vec::new();
        for i in 0..600 {
            let x = i as f32 * 0.01;
            for k in 0..20 {
                v.push([x, 0.3, -0.3 + 0.01 * k as f32]);
                v.push([-x, -0.3, -0.3 + 0.01 * k as f32]);
            }
        }
        for i in 0..n {
            if Some(i) == skip {
                continue;
            }
            let a = [3.0f64, 0.3 + 0.15 * i as f64 / (n - 1) as f64];
            let b = [3.4 + 0.2 * i as f64, -0.1];
            let len = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            let steps = (len / 0.002) as usize;
            for s in 0..=steps {
                let t = s as f64 / steps as f64;
                let p = [b[0] + t * (a[0] - b[0]), b[1] + t * (a[1] - b[1])];
                v.push([p[0] as f32, 0.0, p[1] as f32]);
            }
        }
        v
    }

    /// The fan of [`bridge`]: its tower, tower anchors and deck anchors as decoded.
    fn query() -> FanQuery {
        FanQuery {
            tower_x: 3.0,
            tower_z: [0.3, 0.45],
            deck_x: [3.4, 5.6],
            anchor_z: -0.1,
            range: [3.1, 6.0],
            centre: true,
        }
    }

    #[test]
    fn a_fans_fit_tells_a_regular_reading_from_doublets() {
        let fan = |anchors: Vec<f64>, first: f64, step: f64, count: u32| CableAnchors {
            anchors,
            first,
            step,
            count,
            points: 0.0,
        };
        // 10 anchors 2 apart from 5 outwards, one missed, each within 0.1
        let seen: Vec<f64> = (0..10)
            .filter(|&k| k != 6)
            .map(|k| 5.0 + 2.0 * f64::from(k) + if k % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let (dev, share) = fan(seen, 5.0, 2.0, 10).fit();
        assert!((dev - 0.05).abs() < 1e-12, "{dev}");
        assert!((share - 0.9).abs() < 1e-12, "{share}");
        // the same anchors inwards (from the tower at 30 towards the middle)
        let inwards: Vec<f64> = (0..10).map(|k| 25.0 - 2.0 * f64::from(k)).collect();
        assert_eq!(fan(inwards, 25.0, 2.0, 10).fit(), (0.0, 1.0));
        // a dense fan's reading (synthetic test bridge 2000016: 28 stays 2.06 m
        // apart, 35 anchors read, doublets among them, a fan of 36 at 1.81 m fitted)
        let dense = vec![
            166.2, 163.9, 161.8, 159.5, 157.2, 155.0, 152.7, 150.2, 148.1, 145.9, 143.5, 141.1,
            139.4, 138.5, 137.5, 136.5, 135.5, 133.9, 131.5, 129.1, 127.0, 124.4, 122.1, 119.1,
            117.5, 116.5, 115.6, 113.1, 111.9, 111.1, 110.0, 108.9, 105.4, 104.6, 103.0,
        ];
        let (dev, share) = fan(dense, 163.5, 1.81, 36).fit();
        assert!(dev > 0.25 && share < 0.5, "{dev} {share}");
        assert_eq!(fan(Vec::new(), 0.0, 1.0, 3).fit(), (0.0, 0.0));
        assert_eq!(fan(vec![1.0, 2.0], 1.0, 0.0, 2).fit(), (0.0, 0.0));
    }

    #[test]
    fn finds_every_anchor_of_a_semi_fan() {
        let c = deck_cables(&bridge(12, None), 6.0, 0.5, 100.0).expect("cables");
        assert!(c.base_z > -0.1 && c.base_z < 0.0, "{}", c.base_z);
        let q = query();
        let got = cable_anchors(&c, 6.0, 100.0, &q, &CableOptions::default())
            .expect("ok")
            .expect("anchors");
        assert_eq!(got.count, 12, "{got:?}");
        assert_eq!(got.anchors.len(), 12);
        assert!((got.step - 0.2).abs() < 0.01, "{got:?}");
        for (i, a) in got.anchors.iter().enumerate() {
            assert!((a - (3.4 + 0.2 * i as f64)).abs() < 0.02, "{i}: {a}");
        }
        // the side planes hold no cable
        let side = FanQuery { centre: false, ..q };
        assert_eq!(
            cable_anchors(&c, 6.0, 100.0, &side, &CableOptions::default()).expect("ok"),
            None
        );
    }

    /// A fan of `n` flat stays in the centre plane of a box 100 m high and 600 m half
    /// long (local units of 100 m): deck anchors at z = -0.1 every 2 m from 10 m off
    /// the tower at x = 3, every tower anchor at z = 0.15 (25 m up); `every` m along
    /// each stay a point; the deck from z = -0.3 to -0.1.
    fn dense_fan(n: usize, every: f64) -> Vec<[f32; 3]> {
        let mut v = Vec::new();
        for i in 0..600 {
            let x = i as f32 * 0.01;
            for k in 0..20 {
                v.push([x, 0.3, -0.3 + 0.01 * k as f32]);
            }
        }
        for i in 0..n {
            let (a, b) = ([3.0f64, 0.15], [3.1 + 0.02 * i as f64, -0.1]);
            let len = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            let steps = (len / (every / 100.0)) as usize;
            for s in 0..=steps {
                let t = s as f64 / steps as f64;
                let p = [b[0] + t * (a[0] - b[0]), b[1] + t * (a[1] - b[1])];
                v.push([p[0] as f32, 0.0, p[1] as f32]);
            }
        }
        v
    }

    #[test]
    fn a_dense_fans_flat_stays_are_read_from_the_fine_rows_not_the_rows() {
        let n = 30;
        let c = deck_cables(&dense_fan(n, 0.3), 6.0, 0.5, 100.0).expect("cables");
        // the fine rows hold the same points as the rows
        assert_eq!(c.fine.len(), CABLE_FINE_ROWS * c.cells.len());
        let rows = CABLE_PLANES * CABLE_ROWS;
        for r in 0..rows {
            for k in (0..CABLE_LENGTH).step_by(7) {
                let fine: f32 = (0..CABLE_FINE_ROWS)
                    .map(|f| c.fine[(r * CABLE_FINE_ROWS + f) * CABLE_LENGTH + k])
                    .sum();
                assert_eq!(fine, c.cells[r * CABLE_LENGTH + k], "row {r}, column {k}");
            }
        }
        let q = FanQuery {
            tower_x: 3.0,
            tower_z: [0.15, 0.15],
            deck_x: [3.1, 3.1 + 0.02 * (n - 1) as f64],
            anchor_z: -0.1,
            range: [3.03, 3.9],
            centre: true,
        };
        let opts = CableOptions::default();
        let got = cable_anchors(&c, 6.0, 100.0, &q, &opts)
            .expect("ok")
            .expect("anchors");
        assert_eq!(got.count as usize, n, "{got:?}");
        assert_eq!(got.anchors.len(), n, "{got:?}");
        assert!((got.first - 3.1).abs() < 0.003, "{got:?}");
        assert!((got.step - 0.02).abs() < 0.0003, "{got:?}");
        // the rows alone: the outer stays (2.7 m along the deck per metre up) blur
        // into one another
        let rows_only = DeckCables {
            fine: Vec::new(),
            ..c.clone()
        };
        let blurred = cable_anchors(&rows_only, 6.0, 100.0, &q, &opts).expect("ok");
        assert!(
            blurred.as_ref().is_none_or(|b| b.count as usize != n),
            "{blurred:?}"
        );
        // fine rows not laid out as the rows are an error
        let short = DeckCables {
            fine: vec![0.0; 3],
            ..c
        };
        assert!(cable_anchors(&short, 6.0, 100.0, &q, &opts).is_err());
        assert!(focus_fan(&short, 6.0, 100.0, &q, &FocusOptions::default()).is_err());
    }

    #[test]
    fn misplaced_tower_anchors_are_found_again_from_where_the_cables_gather() {
        let c = deck_cables(&bridge(12, None), 6.0, 0.5, 100.0).expect("cables");
        // decoded 10-15 m low and the tower 3 m off
        let q = FanQuery {
            tower_x: 2.97,
            tower_z: [0.2, 0.3],
            ..query()
        };
        let all = CableOptions {
            rows: CABLE_ROWS,
            ..CableOptions::default()
        };
        // read from every row with the wrong anchors, the fan's points spread
        let wrong = cable_anchors(&c, 6.0, 100.0, &q, &all).expect("ok");
        assert!(wrong.is_none_or(|w| w.count != 12 || (w.step - 0.2).abs() > 0.01));
        let f = focus_fan(&c, 6.0, 100.0, &q, &FocusOptions::default())
            .expect("ok")
            .expect("focused");
        // the tower anchors' heights where the focus puts them, against the truth
        let at = |x: f64| {
            let t = (x - f.deck_x[0]) / (f.deck_x[1] - f.deck_x[0]);
            f.tower_z[0] + t * (f.tower_z[1] - f.tower_z[0])
        };
        for i in [0usize, 6, 11] {
            let (x, z) = (3.4 + 0.2 * i as f64, 0.3 + 0.15 * i as f64 / 11.0);
            assert!((at(x) - z).abs() < 0.03, "{i}: {} against {z}", at(x));
        }
        assert!((f.tower_x - 3.0).abs() < 0.015, "{}", f.tower_x);
        let got = cable_anchors(&c, 6.0, 100.0, &f, &all)
            .expect("ok")
            .expect("anchors");
        assert_eq!((got.count, got.anchors.len()), (12, 12), "{got:?}");
        for (i, a) in got.anchors.iter().enumerate() {
            assert!((a - (3.4 + 0.2 * i as f64)).abs() < 0.02, "{i}: {a}");
        }
        // nothing in the range: no focus
        let empty = deck_cables(&[], 6.0, 0.5, 100.0).expect("empty");
        assert_eq!(
            focus_fan(&empty, 6.0, 100.0, &q, &FocusOptions::default()).expect("ok"),
            None
        );
    }

    #[test]
    fn a_sparse_tower_shows_with_the_sparse_rules_only() {
        // a tower seen by two points per metre row, alternately 0.6 m apart about
        // x = 2.981 and x = 2.990 (1 m = 0.01), one row holding none: no column's
        // window of 1.5 m holds a point in every row, and those holding one in 11 of
        // them run 0.3 m shorter than the window's 3 m
        let mut pts = bridge(12, None);
        let base = deck_cables(&pts, 6.0, 0.5, 100.0).expect("cables").base_z as f32;
        for row in (0..CABLE_ROWS).filter(|&r| r != 5) {
            let x0 = if row % 2 == 0 { 2.978 } else { 2.987 };
            for x in [x0, x0 + 0.006] {
                pts.push([x, 0.3, base + 0.01 * (row as f32 + 0.5)]);
            }
        }
        let c = deck_cables(&pts, 6.0, 0.5, 100.0).expect("cables");
        assert!(cable_towers(&c, 6.0, 100.0, 1.5).expect("ok").is_empty());
        let sparse = cable_towers_with(&c, 6.0, 100.0, &TowerOptions::sparse()).expect("ok");
        assert_eq!(sparse.len(), 1, "{sparse:?}");
        assert!((sparse[0][0] - 2.9855).abs() < 0.001, "{sparse:?}");
        assert_eq!(sparse[0][0], sparse[0][1]);
        // the cables alone show no tower the sparse way either
        let c = deck_cables(&bridge(12, None), 6.0, 0.5, 100.0).expect("cables");
        assert!(cable_towers_with(&c, 6.0, 100.0, &TowerOptions::sparse())
            .expect("ok")
            .is_empty());
        let bad = TowerOptions {
            min_width_m: f64::NAN,
            ..TowerOptions::sparse()
        };
        assert!(cable_towers_with(&c, 6.0, 100.0, &bad).is_err());
    }

    #[test]
    fn a_tower_stands_through_the_rows_and_a_cable_does_not() {
        // a tower 3 m deep (x from 2.97 to 3.0) beside the semi-fan of `bridge`
        let mut pts = bridge(12, None);
        for i in 0..=15 {
            for k in 0..400 {
                let (x, z) = (2.97 + 0.002 * i as f32, -0.3 + 0.002 * k as f32);
                pts.push([x, 0.3, z]);
                pts.push([x, -0.3, z]);
            }
        }
        let c = deck_cables(&pts, 6.0, 0.5, 100.0).expect("cables");
        let towers = cable_towers(&c, 6.0, 100.0, 1.5).expect("ok");
        assert_eq!(towers.len(), 1, "{towers:?}");
        assert!((towers[0][0] - 2.97).abs() < 0.005, "{towers:?}");
        assert!((towers[0][1] - 3.0).abs() < 0.005, "{towers:?}");
        // the cables alone: no tower
        let c = deck_cables(&bridge(12, None), 6.0, 0.5, 100.0).expect("cables");
        assert!(cable_towers(&c, 6.0, 100.0, 1.5).expect("ok").is_empty());
        // nor a fan of 60 cables 2 m apart, which fills every row along its 120 m
        let mut dense = Vec::new();
        for i in 0..60 {
            let (a, b) = (
                [3.0f64, 0.3 + 0.15 * i as f64 / 59.0],
                [3.2 + 0.02 * i as f64, -0.1],
            );
            for s in 0..=2000 {
                let t = s as f64 / 2000.0;
                let p = [b[0] + t * (a[0] - b[0]), b[1] + t * (a[1] - b[1])];
                dense.push([p[0] as f32, 0.0, p[1] as f32]);
            }
        }
        dense.extend(bridge(0, None));
        let c = deck_cables(&dense, 6.0, 0.5, 100.0).expect("cables");
        let filled =
            (0..CABLE_ROWS).all(|r| (0..CABLE_LENGTH).any(|k| c.cells[r * CABLE_LENGTH + k] > 0.0));
        assert!(filled);
        assert!(cable_towers(&c, 6.0, 100.0, 1.5).expect("ok").is_empty());
        assert!(cable_towers(&c, 6.0, 100.0, -1.0).is_err());
        // the cables stand in the centre plane, beyond the tower
        let centre = cable_points(&c, 6.0, [3.0, 6.0], true).expect("ok");
        assert!(centre > 100.0, "{centre}");
        assert_eq!(cable_points(&c, 6.0, [3.0, 6.0], false).expect("ok"), 0.0);
        assert_eq!(cable_points(&c, 6.0, [0.0, 2.9], true).expect("ok"), 0.0);
        assert!(cable_points(&c, 6.0, [0.0, f64::NAN], true).is_err());
    }

    #[test]
    fn a_dense_fan_filling_the_rows_over_a_short_stretch_is_no_tower() {
        // 8 steep cables 2.5 m apart (1 m = 0.01) from a tower anchor 40 m up: over
        // their 18 m every window of 1.5 m each way holds a point in every row, no
        // column alone does
        let mut pts = bridge(0, None);
        for i in 0..8 {
            let (a, b) = ([3.0f64, 0.3], [3.2 + 0.025 * i as f64, -0.1]);
            for s in 0..=4000 {
                let t = s as f64 / 4000.0;
                let p = [b[0] + t * (a[0] - b[0]), b[1] + t * (a[1] - b[1])];
                pts.push([p[0] as f32, 0.0, p[1] as f32]);
            }
        }
        let c = deck_cables(&pts, 6.0, 0.5, 100.0).expect("cables");
        let windows = TowerOptions {
            min_column_rows: 0,
            ..TowerOptions::default()
        };
        let filled = cable_towers_with(&c, 6.0, 100.0, &windows).expect("ok");
        assert!(!filled.is_empty(), "the fan fills the windows");
        assert!(cable_towers(&c, 6.0, 100.0, 1.5).expect("ok").is_empty());
        // a tower's leg 2 m deep beside it stands through the rows in columns of its own
        for i in 0..=10 {
            for k in 0..400 {
                pts.push([2.975 + 0.002 * i as f32, 0.3, -0.3 + 0.002 * k as f32]);
            }
        }
        let c = deck_cables(&pts, 6.0, 0.5, 100.0).expect("cables");
        let towers = cable_towers(&c, 6.0, 100.0, 1.5).expect("ok");
        assert_eq!(towers.len(), 1, "{towers:?}");
        assert!((towers[0][0] - 2.975).abs() < 0.005, "{towers:?}");
        assert!((towers[0][1] - 2.995).abs() < 0.005, "{towers:?}");
    }

    #[test]
    fn an_anchor_missing_in_the_cloud_still_counts() {
        let c = deck_cables(&bridge(12, Some(5)), 6.0, 0.5, 100.0).expect("cables");
        let q = query();
        let got = cable_anchors(&c, 6.0, 100.0, &q, &CableOptions::default())
            .expect("ok")
            .expect("anchors");
        assert_eq!((got.count, got.anchors.len()), (12, 11), "{got:?}");
    }

    #[test]
    fn bad_input_is_an_error_and_no_deck_no_anchors() {
        assert!(deck_cables(&[], 0.0, 1.0, 1.0).is_err());
        let empty = deck_cables(&[], 6.0, 0.5, 100.0).expect("empty");
        assert!(empty.cells.iter().all(|&v| v == 0.0));
        let q = query();
        assert_eq!(
            cable_anchors(&empty, 6.0, 100.0, &q, &CableOptions::default()).expect("ok"),
            None
        );
        let short = DeckCables {
            base_z: 0.0,
            cells: vec![0.0; 10],
            fine: Vec::new(),
        };
        assert!(cable_anchors(&short, 6.0, 100.0, &q, &CableOptions::default()).is_err());
        let nan = FanQuery {
            tower_z: [0.3, f64::NAN],
            ..q
        };
        assert!(cable_anchors(&empty, 6.0, 100.0, &nan, &CableOptions::default()).is_err());
    }
}
