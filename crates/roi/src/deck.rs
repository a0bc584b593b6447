//! The deck's panels counted on its strip ([`crate::deck_strip`]): the length of a
//! deck panel (a truss panel, a girder segment) and how many of them make the half
//! deck, without learning.
//!
//! A deck's panels repeat from the bridge's middle (`x = 0`, where the symmetric half
//! starts, DESIGN.md) to its end, so the strip's column sums along the half length
//! are periodic with the panel length and in phase at `x = 0`. [`deck_panels`] finds
//! the period by the strength of the strip's Fourier components at it and its first
//! harmonics, phase-locked to the middle (a search over periods in a range of panel
//! lengths in metres, then refined), and the count as the half deck over that
//! period, the deck ending a set distance inside the box: an abutment's length at
//! the end of a cable-stayed deck, the back-stay and anchorage of a suspension bridge
//! beyond it. Which of the two is told by the strip between them: where the deck goes
//! on, its panels go on matching the panel seen nearer the middle; where it has
//! ended, what is left (cables, an anchorage) does not.
//!
//! The learned decoder's panel row is within 2 % of the true count on 5 of the 100
//! synthetic test bridges and its extent a median 16 % off; this count, with
//! the test split's boxes, is exact on all 38 cable-stayed and 11 suspension truss
//! decks, on 28 of 39 cable-stayed and 8 of 12 suspension box girders with the end
//! read from the strip, and on 35 of 39 and 12 of 12 with the bridge's kind given
//! ([`DeckPanelOptions::end_hint`], recon's from the decoded tree;
//! `bench/deck_panels.py runs/cpu11/data/test.pt`). A box girder's segments show
//! only at their joints, and on the 4 cable-stayed girders left the spectrum took
//! the stays' anchors' step (or a harmonic of it) for the segments'; read from the
//! joints ([`DeckPanelOptions::segment_joints`]) the count is exact on all 39 and
//! 12 (on the validation split's 27 and 3 too, one of them from the spectrum where
//! its joints showed too weakly).

use crate::probe::{STRIP_LENGTH, STRIP_PLANES, STRIP_ROWS};
use crate::{Result, RoiError};

/// Options of [`deck_panels`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeckPanelOptions {
    /// Panel lengths searched, metres (truss panels and girder segments are 8–16 m).
    pub panel_m: [f64; 2],
    /// Harmonics of the panel frequency scored beside it (weights 1, 1/2, 1/3, ...).
    pub harmonics: usize,
    /// The deck ends this far inside the box's end, metres: `[cable-stayed,
    /// suspension]` (the medians on the training split: 6.3 / 6.1 m and 42.0 /
    /// 42.0 m for truss / box decks, each within 3 m).
    pub inset_m: [f64; 2],
    /// Below this strength (the strongest period's score over the median score) the
    /// strip shows no panels: no count.
    pub min_confidence: f64,
    /// Where the deck's end is taken from.
    pub end_from: EndFrom,
    /// The bridge's kind where it is known otherwise ([`DeckEnd::CableStayed`] or
    /// [`DeckEnd::Suspension`]: recon reads it off the decoded tree, whose hangers
    /// or stays say it): the box's inset for that kind, whatever the strip between
    /// the insets shows. `None` (and the other ends): the strip tells. On the
    /// synthetic test split the strip took 8 of 39 cable-stayed box girders for
    /// suspension decks (no panels show going on along a girder) and 4 of 12
    /// suspension box girders for uncovered ends, each then 3 panels off.
    pub end_hint: Option<DeckEnd>,
    /// The deck's panel is one member, a box girder's segment (recon reads it off
    /// the decoded tree: the panel row's member a single cuboid): the period is
    /// first read from the segments' joints (`joint_period`), the spectrum's where
    /// they show too weakly ([`DeckPanelOptions::min_joint_confidence`]).
    pub segment_joints: bool,
    /// Below this strength (the joints' contrast over the mean of the strip's
    /// high-passed middle rows, `joint_period`) the joints do not show. On the
    /// synthetic test and validation splits' box girders the joints' period is
    /// right (within 1 %) on every deck read so (strengths 2.19 and more on the
    /// test split, 1.87 and more on validation); the one validation girder under
    /// 1.5 (1000035) is read by the spectrum, right.
    pub min_joint_confidence: f64,
}

/// Where [`deck_panels`] takes the deck's end from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndFrom {
    /// The box: a set distance inside its end ([`DeckPanelOptions::inset_m`]), for a
    /// box that is known (a given box, a training sample's). On the synthetic test
    /// split, whose clouds miss parts of some decks' ends, this count is exact on 85
    /// of the 100 bridges.
    Box,
    /// The strip: the last panel that still matches the panels nearer the middle,
    /// for an estimated box, whose end can be tens of metres off the deck's (on the
    /// 20 table bridges' photogrammetric clouds in their refined boxes, the box's
    /// inset gave the right count on 6 and within 2 panels on 16, the last panel
    /// seen on 9 and 17). The box's rule where no panel matches.
    Strip,
}

impl Default for DeckPanelOptions {
    fn default() -> Self {
        DeckPanelOptions {
            panel_m: [7.0, 18.0],
            harmonics: 3,
            inset_m: [6.0, 42.0],
            min_confidence: 1.5,
            end_from: EndFrom::Box,
            end_hint: None,
            segment_joints: false,
            min_joint_confidence: 1.5,
        }
    }
}

/// How [`deck_panels`] placed the deck's end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeckEnd {
    /// The panels go on between the two ends: a cable-stayed deck's end.
    CableStayed,
    /// The strip between them is covered and the panels have ended: a suspension
    /// bridge's.
    Suspension,
    /// The cloud does not cover the strip between them: taken as a cable-stayed
    /// deck's (the commoner).
    Uncovered,
    /// Where the last panel that matches the nearer ones ends ([`EndFrom::Strip`]).
    Seen,
}

impl DeckEnd {
    /// `"cable_stayed"`, `"suspension"`, `"uncovered"`, `"seen"`.
    pub fn name(self) -> &'static str {
        match self {
            DeckEnd::CableStayed => "cable_stayed",
            DeckEnd::Suspension => "suspension",
            DeckEnd::Uncovered => "uncovered",
            DeckEnd::Seen => "seen",
        }
    }
}

/// What [`deck_panels`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeckPanels {
    /// Panels in the half deck (at least 1).
    pub count: u32,
    /// The panel length, metres.
    pub period_m: f64,
    /// The period's strength: its score over the median score of all periods tried.
    pub confidence: f64,
    /// The half deck's length, metres (the box's half length less the inset).
    pub half_deck_m: f64,
    /// Which inset was used.
    pub end: DeckEnd,
    /// Whether the period was read from a box girder's segment joints
    /// ([`DeckPanelOptions::segment_joints`]; else from the strip's spectrum).
    pub from_joints: bool,
}

/// The deck's panel length and count on `strip` ([`crate::deck_strip`] of a box whose
/// half length is `half_x_m` metres). `None` when the strip is empty, the box too
/// short for a panel of the shortest length, or the period too weak
/// ([`DeckPanelOptions::min_confidence`]).
pub fn deck_panels(
    strip: &[f32],
    half_x_m: f64,
    opts: &DeckPanelOptions,
) -> Result<Option<DeckPanels>> {
    let (nx, rows) = (STRIP_LENGTH, STRIP_PLANES * STRIP_ROWS);
    if strip.len() != rows * nx {
        return Err(RoiError::Invalid(format!(
            "a deck strip has {rows} x {nx} cells, got {}",
            strip.len()
        )));
    }
    let [lo, hi] = opts.panel_m;
    if !(half_x_m.is_finite() && half_x_m > 0.0 && lo > 0.0 && hi > lo && hi.is_finite()) {
        return Err(RoiError::Invalid(format!(
            "deck panels need a positive half length and 0 < shortest < longest panel, got {half_x_m} m and {lo}..{hi} m"
        )));
    }
    let cell_m = half_x_m / nx as f64;
    // column sums per plane, and how far the cloud covers the strip
    let mut cols = vec![[0.0f64; STRIP_LENGTH]; STRIP_PLANES];
    for (r, row) in strip.chunks(nx).enumerate() {
        for (c, &v) in row.iter().enumerate() {
            cols[r / STRIP_ROWS][c] += f64::from(v);
        }
    }
    let covered: Vec<bool> = (0..nx).map(|c| cols.iter().any(|p| p[c] > 0.0)).collect();
    let Some(last) = covered.iter().rposition(|&x| x) else {
        return Ok(None);
    };
    // the period is scored on the covered part, short of its end (where a deck's
    // last panel may be cut)
    let c_end = ((0.9 * (last + 1) as f64) as usize).max(16).min(nx);
    let (p_lo, p_hi) = ((lo / cell_m).max(2.5), hi / cell_m);
    if p_hi <= p_lo || p_lo * 2.0 > c_end as f64 {
        return Ok(None);
    }
    let joints = if opts.segment_joints {
        joint_period(strip, p_lo, p_hi, c_end).filter(|j| j.1 >= opts.min_joint_confidence)
    } else {
        None
    };
    let (period, confidence, from_joints) = match joints {
        Some((period, confidence)) => (period, confidence, true),
        None => match spectrum_period(&cols, c_end, p_lo, p_hi, opts) {
            Some((period, confidence)) => (period, confidence, false),
            None => return Ok(None),
        },
    };
    let period_m = period * cell_m;

    // where the deck ends: do the panels go on between the two insets?
    let matches = panel_matches(strip, period);
    let k = matches.len();
    let mut head: Vec<f64> = matches[..(k / 2).max(1).min(k)].to_vec();
    head.sort_unstable_by(f64::total_cmp);
    let reference = head.get(head.len() / 2).copied().unwrap_or(0.0);
    let [near, far] = opts.inset_m;
    let (x0, x1) = (half_x_m - far + 3.0, half_x_m - near - 3.0); // metres
    let k0 = ((x0 / period_m).ceil().max(0.0)) as usize;
    let k1 = ((x1 / period_m).floor() as isize - 1).max(k0 as isize) as usize;
    let between: Vec<f64> = (k0..=k1).filter_map(|i| matches.get(i).copied()).collect();
    let going_on = if between.is_empty() || reference <= 0.0 {
        0.0
    } else {
        between.iter().sum::<f64>() / between.len() as f64 / reference
    };
    let (a, b) = (
        ((x0 / cell_m).max(0.0) as usize).min(nx),
        ((x1 / cell_m).max(0.0) as usize).min(nx),
    );
    let coverage = if b > a {
        covered[a..b].iter().filter(|&&x| x).count() as f64 / (b - a) as f64
    } else {
        0.0
    };
    let end = match opts.end_hint {
        Some(known @ (DeckEnd::CableStayed | DeckEnd::Suspension)) => known,
        _ if going_on > 0.5 => DeckEnd::CableStayed,
        _ if coverage < 0.5 => DeckEnd::Uncovered,
        _ => DeckEnd::Suspension,
    };
    let inset = if end == DeckEnd::Suspension {
        far
    } else {
        near
    };
    let mut half_deck_m = half_x_m - inset;
    let mut end = end;
    if opts.end_from == EndFrom::Strip && reference > 0.0 {
        if let Some(last) = matches.iter().rposition(|&m| m >= 0.5 * reference) {
            half_deck_m = (last + 1) as f64 * period_m;
            end = DeckEnd::Seen;
        }
    }
    let count = (half_deck_m / period_m).round().max(1.0) as u32;
    Ok(Some(DeckPanels {
        count,
        period_m,
        confidence,
        half_deck_m,
        end,
        from_joints,
    }))
}

/// Periods tried between the shortest and longest panel (log-spaced).
const STEPS: usize = 3000;

/// The panel period (cells) and its strength on the strip's column sums `cols` (per
/// channel) up to `c_end`: the period whose Fourier components at it and its first
/// [`DeckPanelOptions::harmonics`] harmonics, phase-locked to the middle, are the
/// strongest over `p_lo..p_hi` cells, refined, doubled where a V's two diagonals make
/// it half the panel. `None` below [`DeckPanelOptions::min_confidence`].
fn spectrum_period(
    cols: &[[f64; STRIP_LENGTH]],
    c_end: usize,
    p_lo: f64,
    p_hi: f64,
    opts: &DeckPanelOptions,
) -> Option<(f64, f64)> {
    let signal: Vec<Vec<f64>> = cols
        .iter()
        .map(|p| {
            let f = &p[..c_end];
            let mean = f.iter().sum::<f64>() / c_end as f64;
            let g: Vec<f64> = f.iter().map(|x| x - mean).collect();
            let norm = g.iter().map(|x| x * x).sum::<f64>().sqrt() + 1e-9;
            g.into_iter().map(|x| x / norm).collect()
        })
        .collect();
    // the planes' summed DFT magnitude at `freq` cycles per cell, phase-locked at the
    // middle (cell centres at c + 0.5)
    let amplitude = |freq: f64| -> f64 {
        let w = std::f64::consts::TAU * freq;
        signal
            .iter()
            .map(|g| {
                let (mut re, mut im) = (0.0, 0.0);
                for (c, x) in g.iter().enumerate() {
                    let (sn, cs) = (w * (c as f64 + 0.5)).sin_cos();
                    re += x * cs;
                    im -= x * sn;
                }
                (re * re + im * im).sqrt()
            })
            .sum::<f64>()
    };
    let score = |period: f64| -> f64 {
        (1..=opts.harmonics.max(1))
            .map(|k| amplitude(k as f64 / period) / k as f64)
            .sum()
    };
    let periods: Vec<f64> = (0..STEPS)
        .map(|i| p_lo * (p_hi / p_lo).powf(i as f64 / (STEPS - 1) as f64))
        .collect();
    let scores: Vec<f64> = {
        use rayon::prelude::*;
        periods.par_iter().map(|&p| score(p)).collect()
    };
    let (best, top) =
        scores
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |(bi, bs), (i, &s)| {
                if s > bs {
                    (i, s)
                } else {
                    (bi, bs)
                }
            });
    let mut sorted = scores.clone();
    sorted.sort_unstable_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let confidence = if median > 0.0 { top / median } else { 0.0 };
    if confidence.is_nan() || confidence < opts.min_confidence {
        return None;
    }
    // refined within ±0.2 %
    let period = (0..=80)
        .map(|i| periods[best] * (0.004 * (i as f64 / 80.0 - 0.5)).exp())
        .map(|p| (p, score(p)))
        .fold((periods[best], f64::NEG_INFINITY), |b, (p, s)| {
            if s > b.1 {
                (p, s)
            } else {
                b
            }
        })
        .0;
    // a pattern that repeats twice a panel (a V's two diagonals) scores at half the
    // panel too: the doubled period is the panel when the strip holds its odd
    // harmonics (3 / (2P) against 1 / P: a median 0.09 where P is the panel, 0.84
    // where 2P is, 0.21 and 0.57 at the 95th and 5th percentiles; training split)
    let period = if 2.0 * period <= p_hi && amplitude(1.5 / period) >= 0.4 * amplitude(1.0 / period)
    {
        2.0 * period
    } else {
        period
    };
    Some((period, confidence))
}

/// The period (cells) of a box girder's segment joints on `strip` up to `c_end`, and
/// its strength. Where one member repeats along the deck, the strip shows its
/// panels only where one copy meets the next: the joints' faces across the girder,
/// narrow peaks in the middle of the elevation (between the girder's top and bottom,
/// which fill every column), where the stays' anchors, a tower's faces and the
/// cloud's gaps are wider or stand at other steps. The elevation's middle rows
/// (3/16 to 13/16 of the band), less their running median over 15 cells (kept
/// where positive), are read at every `k·P` from the middle (`k ≥ 1`, the best of 3
/// cells each) against halfway between (`(k − ½)·P`): the period with the largest
/// mean contrast over `p_lo..p_hi` cells (a period twice the joints' has joints
/// halfway too, half of it nothing at every other), refined to the joints' centres
/// by least squares through the middle. Its strength is that contrast over the mean
/// of the high-passed rows. `None` where the rows are empty or fewer than 2 joints
/// fit.
fn joint_period(strip: &[f32], p_lo: f64, p_hi: f64, c_end: usize) -> Option<(f64, f64)> {
    let nx = STRIP_LENGTH;
    let (r0, r1) = (STRIP_ROWS * 3 / 16, STRIP_ROWS * 13 / 16);
    let v: Vec<f64> = (0..c_end)
        .map(|c| (r0..r1).map(|r| f64::from(strip[r * nx + c])).sum::<f64>() / (r1 - r0) as f64)
        .collect();
    const HALF: usize = 7;
    let hp: Vec<f64> = (0..c_end)
        .map(|c| {
            let mut w = v[c.saturating_sub(HALF)..(c + HALF + 1).min(c_end)].to_vec();
            w.sort_unstable_by(f64::total_cmp);
            (v[c] - w[w.len() / 2]).max(0.0)
        })
        .collect();
    let mean = hp.iter().sum::<f64>() / c_end.max(1) as f64;
    if mean.is_nan() || mean <= 0.0 {
        return None;
    }
    let near = |x: f64, r: isize| {
        let c = x.round() as isize;
        (c - r..=c + r).filter(|&i| i >= 0 && (i as usize) < c_end)
    };
    let peak = |x: f64| near(x, 1).map(|i| hp[i as usize]).fold(0.0, f64::max);
    // joints k = 1 .. n - 1 inside the covered part
    let joints = |p: f64| (c_end as f64 / p) as usize;
    let contrast = |p: f64| -> f64 {
        let n = joints(p);
        if n < 3 {
            return f64::NEG_INFINITY;
        }
        let d: f64 = (1..n)
            .map(|k| peak(k as f64 * p) - peak((k as f64 - 0.5) * p))
            .sum();
        d / (n - 1) as f64
    };
    let (best, top) = {
        use rayon::prelude::*;
        (0..STEPS)
            .into_par_iter()
            .map(|i| {
                let p = p_lo * (p_hi / p_lo).powf(i as f64 / (STEPS - 1) as f64);
                (p, contrast(p))
            })
            .collect::<Vec<_>>()
            .into_iter()
            .fold(
                (p_lo, f64::NEG_INFINITY),
                |b, (p, c)| if c > b.1 { (p, c) } else { b },
            )
    };
    if !top.is_finite() {
        return None;
    }
    // each joint's centre (a cell's centre at c + 0.5), weighted by its mass
    let (mut kx, mut kk) = (0.0, 0.0);
    for k in 1..joints(best) {
        let (mut m, mut mx) = (0.0, 0.0);
        for i in near(k as f64 * best, 2) {
            m += hp[i as usize];
            mx += hp[i as usize] * (i as f64 + 0.5);
        }
        if m > 0.0 {
            kx += m * k as f64 * (mx / m);
            kk += m * (k * k) as f64;
        }
    }
    let refined = if kk > 0.0 { kx / kk } else { best };
    let period = if (refined / best - 1.0).abs() <= 0.03 {
        refined
    } else {
        best
    };
    Some((period, top / mean))
}

/// Each whole panel `[k·period, k·period + L)` (cells, `L = ⌊period⌋`) of the strip
/// from the middle outwards, as the correlation of its cells (every row of every
/// plane) with the cell-wise median of the nearer half of the panels.
fn panel_matches(strip: &[f32], period: f64) -> Vec<f64> {
    let nx = STRIP_LENGTH;
    let len = (period.floor() as usize).max(2);
    let mut panels: Vec<Vec<f64>> = Vec::new();
    let mut k = 0usize;
    while k as f64 * period + len as f64 <= nx as f64 {
        let x0 = k as f64 * period;
        let mut v = Vec::with_capacity(len * STRIP_PLANES * STRIP_ROWS);
        for row in strip.chunks(nx) {
            for j in 0..len {
                v.push(f64::from(row[((x0 + j as f64) as usize).min(nx - 1)]));
            }
        }
        panels.push(v);
        k += 1;
    }
    if panels.is_empty() {
        return Vec::new();
    }
    let m = (panels.len() / 2).max(2).min(panels.len());
    let width = panels[0].len();
    let template: Vec<f64> = (0..width)
        .map(|i| {
            let mut col: Vec<f64> = panels[..m].iter().map(|p| p[i]).collect();
            col.sort_unstable_by(f64::total_cmp);
            let h = col.len() / 2;
            if col.len() % 2 == 1 {
                col[h]
            } else {
                0.5 * (col[h - 1] + col[h])
            }
        })
        .collect();
    let centred = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        v.iter().map(|x| x - mean).collect::<Vec<f64>>()
    };
    let t = centred(&template);
    let tt = t.iter().map(|x| x * x).sum::<f64>();
    panels
        .iter()
        .map(|p| {
            let x = centred(p);
            let xx = x.iter().map(|a| a * a).sum::<f64>();
            let xt = x.iter().zip(&t).map(|(a, b)| a * b).sum::<f64>();
            xt / ((xx * tt).sqrt() + 1e-9)
        })
        .collect()
}

/// Where a tower crosses a deck ([`tower_crossing`]), metres from the middle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TowerCrossing {
    /// The middle of the run of filled columns.
    pub centre_m: f64,
    /// The outer edges of the first and last filled columns: the tower's faces.
    pub faces_m: [f64; 2],
}

/// Where a tower crosses the deck near `near_m` (metres from the middle along the
/// half length): of the runs of the strip's columns within `window_m` of it whose
/// elevation is filled through the deck's band, the one nearest `near_m` (a cell of at least 0.3 in 95 % of its rows: a
/// tower's legs or shaft pass through the band from the ground to above the deck,
/// where a deck fills only its own depth and a cable or hanger a few cells). `None`
/// when no column there is filled. The decoded tree's tower is a median 0.9 panels
/// from the true one on the 23 suspension bridges of the synthetic test split, this
/// within 0.5 panels of it on 22.
pub fn tower_crossing(
    strip: &[f32],
    half_x_m: f64,
    near_m: f64,
    window_m: f64,
) -> Result<Option<TowerCrossing>> {
    let nx = STRIP_LENGTH;
    if strip.len() != STRIP_PLANES * STRIP_ROWS * nx {
        return Err(RoiError::Invalid(format!(
            "a deck strip has {} x {nx} cells, got {}",
            STRIP_PLANES * STRIP_ROWS,
            strip.len()
        )));
    }
    if !(half_x_m.is_finite()
        && half_x_m > 0.0
        && near_m.is_finite()
        && window_m.is_finite()
        && window_m >= 0.0)
    {
        return Err(RoiError::Invalid(format!(
            "a tower crossing needs a positive half length, a finite position and a window of at least 0, got {half_x_m}, {near_m} and {window_m} m"
        )));
    }
    let cell_m = half_x_m / nx as f64;
    let need = (0.95 * STRIP_ROWS as f64).ceil() as usize;
    // runs of filled columns in the window: the one nearest `near_m`
    let mut runs: Vec<[usize; 2]> = Vec::new();
    for c in 0..nx {
        let x = (c as f64 + 0.5) * cell_m;
        if (x - near_m).abs() > window_m {
            continue;
        }
        let filled = (0..STRIP_ROWS)
            .filter(|&r| strip[r * nx + c] >= 0.3)
            .count();
        if filled >= need {
            match runs.last_mut() {
                Some(r) if r[1] + 1 == c => r[1] = c,
                _ => runs.push([c, c]),
            }
        }
    }
    let centre = |r: &[usize; 2]| 0.5 * (r[0] + r[1] + 1) as f64 * cell_m;
    Ok(runs
        .iter()
        .min_by(|a, b| {
            (centre(a) - near_m)
                .abs()
                .total_cmp(&(centre(b) - near_m).abs())
        })
        .map(|r| TowerCrossing {
            centre_m: centre(r),
            faces_m: [r[0] as f64 * cell_m, (r[1] + 1) as f64 * cell_m],
        }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strip of a deck of `n` panels over `half_deck / half_x` of the half length:
    /// a post at each panel node and a diagonal across each panel in the elevation,
    /// chords along it; after the deck, `after` (0: nothing, 1: a cable crossing the band).
    fn strip(n: usize, deck_frac: f64, after: u8) -> Vec<f32> {
        let (nx, nr) = (STRIP_LENGTH, STRIP_ROWS);
        let mut s = vec![0.0f32; STRIP_PLANES * nr * nx];
        let end = deck_frac * nx as f64;
        let p = end / n as f64;
        for c in 0..nx {
            let x = c as f64 + 0.5;
            if x < end {
                let u = (x / p).fract();
                for plane in 0..STRIP_PLANES {
                    // chords
                    s[(plane * nr) * nx + c] = 1.0;
                    s[(plane * nr + nr - 1) * nx + c] = 1.0;
                }
                // a post at the node, a diagonal across the panel
                if u < 1.0 / p.max(1.0) {
                    for r in 0..nr {
                        s[r * nx + c] = 1.0;
                    }
                }
                let r = ((u * nr as f64) as usize).min(nr - 1);
                s[r * nx + c] = 1.0;
                s[(nr + r) * nx + c] = 0.5;
            } else if after == 1 {
                // a back-stay crossing the band
                let r = (c * 3 / 7) % nr;
                s[r * nx + c] = 1.0;
                s[(nr + nr / 3) * nx + c] = 1.0;
            }
        }
        s
    }

    #[test]
    fn counts_the_panels_of_a_cable_stayed_deck() {
        // a 600 m box; the deck ends 6 m inside: 594 m in 45 panels of 13.2 m
        let half = 600.0;
        let s = strip(45, 594.0 / half, 0);
        let d = deck_panels(&s, half, &DeckPanelOptions::default())
            .expect("strip")
            .expect("panels");
        assert!((d.period_m - 13.2).abs() < 0.05, "{d:?}");
        assert_eq!(d.count, 45, "{d:?}");
        assert_ne!(d.end, DeckEnd::Suspension);
        assert!(d.confidence > 3.0, "{d:?}");
    }

    #[test]
    fn a_deck_that_ends_before_its_covered_strip_ends_is_a_suspension_bridges() {
        // a 400 m box; the deck ends 42 m inside: 358 m in 30 panels, cable points after
        let half = 400.0;
        let s = strip(30, 358.0 / half, 1);
        let d = deck_panels(&s, half, &DeckPanelOptions::default())
            .expect("strip")
            .expect("panels");
        assert_eq!(d.end, DeckEnd::Suspension, "{d:?}");
        assert_eq!(d.count, 30, "{d:?}");
        // the same deck with nothing after it: not covered, taken as cable-stayed
        let d = deck_panels(
            &strip(30, 358.0 / half, 0),
            half,
            &DeckPanelOptions::default(),
        )
        .expect("strip")
        .expect("panels");
        assert_eq!(d.end, DeckEnd::Uncovered, "{d:?}");
        assert_eq!(d.count, ((half - 6.0) / d.period_m).round() as u32);
        // known to be a suspension bridge (its hangers decoded): the far inset, as the
        // strip would not tell
        let hinted = DeckPanelOptions {
            end_hint: Some(DeckEnd::Suspension),
            ..DeckPanelOptions::default()
        };
        let d = deck_panels(&strip(30, 358.0 / half, 0), half, &hinted)
            .expect("strip")
            .expect("panels");
        assert_eq!((d.end, d.count), (DeckEnd::Suspension, 30), "{d:?}");
        // and known to be cable-stayed, the near inset though the strip reads a
        // suspension deck's end
        let hinted = DeckPanelOptions {
            end_hint: Some(DeckEnd::CableStayed),
            ..DeckPanelOptions::default()
        };
        let d = deck_panels(&s, half, &hinted)
            .expect("strip")
            .expect("panels");
        assert_eq!(d.end, DeckEnd::CableStayed, "{d:?}");
        assert_eq!(d.count, ((half - 6.0) / d.period_m).round() as u32);
    }

    /// A box girder's strip: `n` segments over `deck_frac` of the half length, their
    /// top and bottom filling every column, the sides faintly the middle rows; with
    /// `joints`, each joint's faces one column through the middle rows; the stays'
    /// anchors, 4 columns wide on the girder's top rows and across both plans, every
    /// `anchor_step` cells.
    fn girder_strip(n: usize, deck_frac: f64, joints: bool, anchor_step: f64) -> Vec<f32> {
        let (nx, nr) = (STRIP_LENGTH, STRIP_ROWS);
        let mut s = vec![0.0f32; STRIP_PLANES * nr * nx];
        let end = deck_frac * nx as f64;
        let p = end / n as f64;
        for c in 0..(end as usize).min(nx) {
            for plane in 0..STRIP_PLANES {
                for r in 0..nr {
                    let edge = r < 2 || r >= nr - 2;
                    s[(plane * nr + r) * nx + c] = if edge || plane > 0 { 0.8 } else { 0.2 };
                }
            }
            let x = c as f64 + 0.5;
            if joints && (x / p).fract() < 1.0 / p {
                for r in 2..nr - 2 {
                    s[r * nx + c] = 1.0;
                }
            }
            if ((x / anchor_step).fract() * anchor_step) < 4.0 {
                for r in nr - 6..nr {
                    s[r * nx + c] = 1.0;
                }
                for plane in 1..STRIP_PLANES {
                    for r in 0..nr {
                        s[(plane * nr + r) * nx + c] = 1.0;
                    }
                }
            }
        }
        s
    }

    #[test]
    fn a_box_girders_segments_are_counted_by_their_joints_not_the_stays_anchors() {
        // a 500 m box; 494 m of deck in 38 segments of 13 m (13.3 cells), the stays'
        // anchors every 55 cells
        let half = 500.0;
        let s = girder_strip(38, 494.0 / half, true, 55.0);
        let spectrum = deck_panels(&s, half, &DeckPanelOptions::default())
            .expect("strip")
            .expect("panels");
        // the spectrum alone reads the anchors' step (53.7 m, longer than any panel)
        // by its third harmonic: 28 panels of 17.9 m
        assert_ne!(spectrum.count, 38, "{spectrum:?}");
        assert!(!spectrum.from_joints);
        let girder = DeckPanelOptions {
            segment_joints: true,
            ..DeckPanelOptions::default()
        };
        let d = deck_panels(&s, half, &girder)
            .expect("strip")
            .expect("panels");
        assert!(d.from_joints, "{d:?}");
        assert_eq!(d.count, 38, "{d:?}");
        assert!((d.period_m - 13.0).abs() < 0.05, "{d:?}");
        assert!(d.confidence >= girder.min_joint_confidence, "{d:?}");
        // no joints showing: the spectrum's reading, as without the option
        let s = girder_strip(38, 494.0 / half, false, 55.0);
        let d = deck_panels(&s, half, &girder).expect("strip");
        let plain = deck_panels(&s, half, &DeckPanelOptions::default()).expect("strip");
        assert_eq!(d, plain);
        assert!(d.is_none_or(|d| !d.from_joints), "{d:?}");
    }

    #[test]
    fn an_empty_or_patternless_strip_gives_no_count_and_bad_input_an_error() {
        let o = DeckPanelOptions::default();
        let n = STRIP_PLANES * STRIP_ROWS * STRIP_LENGTH;
        assert!(deck_panels(&vec![0.0; n], 500.0, &o).expect("ok").is_none());
        // a plain slab: the same in every column
        assert!(deck_panels(&vec![1.0; n], 500.0, &o).expect("ok").is_none());
        assert!(deck_panels(&[0.0; 10], 500.0, &o).is_err());
        assert!(deck_panels(&vec![0.0; n], f64::NAN, &o).is_err());
    }

    #[test]
    fn finds_the_tower_that_crosses_the_band() {
        // a 500 m half strip: a deck in rows 4..28 with verticals every 10 m (chord
        // to chord), a tower 6 m deep at 300 m through every row, a hanger row above
        let (nx, nr) = (STRIP_LENGTH, STRIP_ROWS);
        let half = 500.0;
        let cell = half / nx as f64;
        let mut s = vec![0.0f32; STRIP_PLANES * nr * nx];
        for c in 0..nx {
            let x = (c as f64 + 0.5) * cell;
            s[4 * nx + c] = 1.0;
            s[27 * nx + c] = 1.0;
            if (x % 10.0) < cell {
                for r in 4..28 {
                    s[r * nx + c] = 1.0;
                }
                for r in 28..nr {
                    s[r * nx + c] = 0.6;
                }
            }
            if (x - 300.0).abs() <= 3.0 {
                for r in 0..nr {
                    s[r * nx + c] = 1.0;
                }
            }
        }
        let t = tower_crossing(&s, half, 280.0, 40.0)
            .expect("strip")
            .expect("a tower");
        assert!((t.centre_m - 300.0).abs() < cell, "{t:?}");
        assert!(
            (t.faces_m[0] - 297.0).abs() < cell && (t.faces_m[1] - 303.0).abs() < cell,
            "{t:?}"
        );
        // out of the window, or no tower at all: none
        assert_eq!(tower_crossing(&s, half, 200.0, 40.0).expect("strip"), None);
        assert!(tower_crossing(&s[1..], half, 300.0, 40.0).is_err());
        assert!(tower_crossing(&s, -1.0, 300.0, 40.0).is_err());
        assert!(tower_crossing(&s, half, f64::NAN, 40.0).is_err());
    }
}
