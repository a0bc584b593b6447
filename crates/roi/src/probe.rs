//! Probes: close-ups of the cloud in slabs across the bridge, the encoder's third input.
//!
//! The encoder's global inputs (64² views of a 0.3–3 km bridge, 2,048 points) are
//! 5–50 m per pixel or point: a truss deck and a box girder, one cable plane and three,
//! a centre vertical or none look the same in them, and these decide the tree's
//! structure. A probe is the cloud in a slab across the bridge, as long as the box is
//! wide, at a fixed fraction of the half length; its points are normalised to the slab
//! (`[-1, 1]` along, across and up, for the points inside the box), so the deck's cross-section, the cables crossing
//! it and the members inside it are resolved at the deck's own scale.
//!
//! The trees mirror about `x = 0`, so the probe at fraction `f > 0` holds the slabs at
//! `+f` and `-f`, the second mirrored (`x → -x`). Training (synth's training samples)
//! and inference (recon's encode stage) call [`probe_points`] on the same local-frame
//! points, so the networks see byte-identical inputs.

use crate::{Result, RoiError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Slab centres as fractions of the half length (the shipped networks' layout).
pub const PROBE_POSITIONS: [f64; 4] = [0.0, 0.3, 0.6, 0.9];

/// The probes of `local` (bridge-local normalised frame: the box's centre at the
/// origin, x along the bridge, z up, the box's height 1) for a box of half length
/// `half_x` and half width `half_y` (local units: `dx / 2dz`, `dy / 2dz`).
///
/// Probe `k` holds the points with `|±x − c| ≤ s`, `c = positions[k] · half_x`,
/// `s = half_y`, as `((±x − c) / s, y / half_y, 2z)`; `n` of them sampled without
/// replacement (seeded partial Fisher–Yates), repeated when fewer, zeros when none.
/// Returns `positions.len() × n × 3` floats, probe-major.
pub fn probe_points(
    local: &[[f32; 3]],
    half_x: f64,
    half_y: f64,
    positions: &[f64],
    n: usize,
    seed: u64,
) -> Result<Vec<f32>> {
    if !(half_x.is_finite() && half_y.is_finite() && half_x > 0.0 && half_y > 0.0) {
        return Err(RoiError::Invalid(format!(
            "probes need a box of positive finite half length and width, got {half_x} x {half_y}"
        )));
    }
    if let Some(f) = positions
        .iter()
        .find(|f| !(f.is_finite() && (0.0..=1.0).contains(*f)))
    {
        return Err(RoiError::Invalid(format!(
            "probe position {f} is not a fraction of the half length in [0, 1]"
        )));
    }
    let s = half_y;
    let mut out = Vec::with_capacity(positions.len() * n * 3);
    for (k, &f) in positions.iter().enumerate() {
        let c = f * half_x;
        let mut slab: Vec<[f32; 3]> = Vec::new();
        for p in local {
            let x = f64::from(p[0]);
            let mut push = |xs: f64| {
                slab.push([
                    ((xs - c) / s) as f32,
                    (f64::from(p[1]) / half_y) as f32,
                    (2.0 * f64::from(p[2])) as f32,
                ])
            };
            if (x - c).abs() <= s {
                push(x);
            }
            // the mirrored slab, unless it is the same one (f = 0)
            if c > 0.0 && (-x - c).abs() <= s {
                push(-x);
            }
        }
        if slab.is_empty() {
            out.extend(std::iter::repeat_n(0.0, n * 3));
            continue;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0x5052_4f42_4500_0000 + k as u64));
        let m = slab.len();
        for i in 0..n {
            let j = i % m;
            let r = rng.random_range(j..m);
            slab.swap(j, r);
            out.extend_from_slice(&slab[j]);
        }
    }
    Ok(out)
}

/// Cells of the profile along the half length.
pub const PROFILE_BINS_X: usize = 64;
/// Cells of the profile across (y) and up (z).
pub const PROFILE_BINS: usize = 16;

/// The profile: the cloud folded about `x = 0` (the trees mirror there) and binned
/// along the half length into [`PROFILE_BINS_X`] columns, each holding two
/// [`PROFILE_BINS`]-cell histograms, up (z over the box's height) and across (y over
/// its width). It shows what stands where along the bridge (piers, towers, anchorages)
/// at 1/64 of the half length, where 64² views of the whole bridge blur them.
///
/// A cell's value is `min(1, count / (0.25 · mean))`, `mean` the mean count of the
/// non-empty cells of its histogram kind: the same for a cloud of any density (a
/// training sample's 300 k surface samples, a 5 M-point dense cloud), a stray point
/// near 0. Returns `2 · PROFILE_BINS × PROFILE_BINS_X` floats, channel-major: channels
/// `0..16` the z cells (bottom first), `16..32` the y cells; zeros for no points.
pub fn profile_view(local: &[[f32; 3]], half_x: f64, half_y: f64) -> Result<Vec<f32>> {
    if !(half_x.is_finite() && half_y.is_finite() && half_x > 0.0 && half_y > 0.0) {
        return Err(RoiError::Invalid(format!(
            "a profile needs a box of positive finite half length and width, got {half_x} x {half_y}"
        )));
    }
    let (nx, nb) = (PROFILE_BINS_X, PROFILE_BINS);
    let cell = |t: f64, n: usize| -> Option<usize> {
        (0.0..=1.0)
            .contains(&t)
            .then(|| ((t * n as f64) as usize).min(n - 1))
    };
    let mut counts = vec![0u32; 2 * nb * nx];
    for p in local {
        let Some(ix) = cell(f64::from(p[0]).abs() / half_x, nx) else {
            continue;
        };
        if let Some(iz) = cell(f64::from(p[2]) + 0.5, nb) {
            counts[iz * nx + ix] += 1;
        }
        if let Some(iy) = cell(0.5 * (f64::from(p[1]) / half_y + 1.0), nb) {
            counts[(nb + iy) * nx + ix] += 1;
        }
    }
    Ok(scale_cells(&counts, nb * nx))
}

/// Cells of the deck strip along the half length.
pub const STRIP_LENGTH: usize = 512;
/// Rows of each of the deck strip's channels (up the band; across the box).
pub const STRIP_ROWS: usize = 32;
/// Channels of the deck strip: the elevation, and the plans of the band's lower and
/// upper halves.
pub const STRIP_PLANES: usize = 3;
/// Cells of the height histogram that finds the deck's band.
const DECK_LEVEL_BINS: usize = 256;

/// The deck's band in `local` (bridge-local normalised frame, `z` in `[-0.5, 0.5]`):
/// `(z_lo, z_hi)`. Of [`DECK_LEVEL_BINS`] height cells, each cell's reach along the
/// bridge is the share of the [`STRIP_LENGTH`] cells along the half length (folded
/// about `x = 0`) where it holds a point that [`crate::ground_mask`] does not take
/// for the terrain; the deck's chords, girder, floor beams and bracing run the whole
/// length, a tower's, a pier's or a cable's points stand at a few places. The band
/// spans the height cells reaching at least 0.6 of the farthest-reaching one, within
/// one box width (`2 · half_y`) of it — the bottom and top chords of a truss, a
/// girder — widened by a tenth of its height and two cells each way. `None` when no
/// point counts.
pub fn deck_band(local: &[[f32; 3]], half_x: f64, half_y: f64) -> Option<(f64, f64)> {
    let l64: Vec<[f64; 3]> = local
        .iter()
        .map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
        .collect();
    let ground = crate::ground_mask(&l64, &crate::GroundOptions::default());
    deck_band_of(&l64, &ground, half_x, half_y)
}

/// [`deck_band`] of `l64` with its [`crate::ground_mask`] `ground` (default options)
/// given, for a caller that needs the mask too.
pub(crate) fn deck_band_of(
    l64: &[[f64; 3]],
    ground: &[bool],
    half_x: f64,
    half_y: f64,
) -> Option<(f64, f64)> {
    let (nz, nx) = (DECK_LEVEL_BINS, STRIP_LENGTH);
    let mut seen = vec![false; nz * nx];
    for (p, &g) in l64.iter().zip(ground) {
        let (t, u) = (p[2] + 0.5, p[0].abs() / half_x);
        if g || p[1].abs() > half_y || !(0.0..=1.0).contains(&t) || !(0.0..=1.0).contains(&u) {
            continue;
        }
        let iz = ((t * nz as f64) as usize).min(nz - 1);
        seen[iz * nx + ((u * nx as f64) as usize).min(nx - 1)] = true;
    }
    let reach: Vec<usize> = seen
        .chunks(nx)
        .map(|r| r.iter().filter(|&&v| v).count())
        .collect();
    let (best, &most) = reach
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))?;
    if most == 0 {
        return None;
    }
    let cell = 1.0 / nz as f64;
    let within = ((2.0 * half_y) / cell).ceil() as usize;
    let lo_i = best.saturating_sub(within);
    let hi_i = (best + within).min(nz - 1);
    let keep = |i: &usize| 10 * reach[*i] >= 6 * most;
    let lo = (lo_i..=hi_i).find(keep).unwrap_or(best);
    let hi = (lo_i..=hi_i).rev().find(keep).unwrap_or(best);
    let (z_lo, z_hi) = (lo as f64 * cell - 0.5, (hi + 1) as f64 * cell - 0.5);
    let pad = 0.1 * (z_hi - z_lo) + 2.0 * cell;
    Some((z_lo - pad, z_hi + pad))
}

/// The heights [`deck_band`] widened into its band, from the band: the deck's own
/// bottom and top (its chords' or girder's).
pub fn deck_band_core(band: (f64, f64)) -> (f64, f64) {
    // band = (lo − pad, hi + pad), pad = 0.1·(hi − lo) + 2·cell
    let cell = 1.0 / DECK_LEVEL_BINS as f64;
    let core = ((band.1 - band.0 - 4.0 * cell) / 1.2).max(0.0);
    let pad = 0.1 * core + 2.0 * cell;
    (band.0 + pad, band.1 - pad)
}

/// A deck's section as the cloud shows it ([`deck_section`]), bridge-local units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeckSection {
    /// Its bottom and top.
    pub z: [f64; 2],
    /// Its sides across the box.
    pub y: [f64; 2],
}

/// The deck's section from its band ([`deck_band`]) and its strip ([`deck_strip`] of
/// a box `2·half_y` wide): up the band, its core ([`deck_band_core`]) less one height
/// cell each way (a cell partly on the deck counts whole, and the cloud's noise
/// spreads it: on the synthetic test split's 51 box girders the core's bottom is a
/// median 0.56 m low and its top 0.56 m high, one cell of 0.23-0.75 m; a cell less,
/// 0.14 and 0.16 m off, 90 % within 0.41 and 0.33 m); across, the median over the
/// strip's columns of the outermost rows of either plan holding at least 0.05 (the
/// rows' centres: a row partly on the deck counts too; 1.2-1.9 m rows there; a median
/// 0.7 m wider than the girder, 90 % within 1.4 m). `None` when the core is empty or
/// no column shows two rows.
pub fn deck_section(strip: &[f32], band: (f64, f64), half_y: f64) -> Result<Option<DeckSection>> {
    let (nx, nr) = (STRIP_LENGTH, STRIP_ROWS);
    if strip.len() != STRIP_PLANES * nr * nx {
        return Err(RoiError::Invalid(format!(
            "a deck strip has {} x {nx} cells, got {}",
            STRIP_PLANES * nr,
            strip.len()
        )));
    }
    if !(half_y.is_finite() && half_y > 0.0 && band.0.is_finite() && band.1.is_finite()) {
        return Err(RoiError::Invalid(format!(
            "a deck section needs a positive finite half width and a finite band, got {half_y} and {band:?}"
        )));
    }
    let cell = 1.0 / DECK_LEVEL_BINS as f64;
    let core = deck_band_core(band);
    let z = [core.0 + cell, core.1 - cell];
    if z[1] <= z[0] {
        return Ok(None);
    }
    let (mut first, mut last) = (Vec::new(), Vec::new());
    for c in 0..nx {
        let on = |r: usize| (1..STRIP_PLANES).any(|p| strip[(p * nr + r) * nx + c] >= 0.05);
        let rows: Vec<usize> = (0..nr).filter(|&r| on(r)).collect();
        if rows.len() >= 2 {
            first.push(rows[0] as f64);
            last.push(rows[rows.len() - 1] as f64);
        }
    }
    if first.is_empty() {
        return Ok(None);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let row = 2.0 * half_y / nr as f64;
    let y = [median(&mut first), median(&mut last)].map(|r| (r + 0.5) * row - half_y);
    Ok(Some(DeckSection { z, y }))
}

/// The deck strip: the points of the deck's band ([`deck_band`]), folded about
/// `x = 0` and binned along the half length into [`STRIP_LENGTH`] columns, in
/// [`STRIP_PLANES`] channels of [`STRIP_ROWS`] rows: the elevation (rows up the band,
/// bottom first), the plan of the band's lower half and that of its upper half (rows
/// across the box, `y = -half_y` first). At 512 columns a panel of a truss deck
/// (8–16 m over half lengths of 75–1500 m) spans 3–50 columns, and the band's rows
/// divide the truss depth (6–14 m) in about 25, so the web (a Warren's V, a Pratt's
/// diagonal and vertical, a K) and the verticals show in the elevation, the bottom and
/// top lateral bracing in the two plans, and the panels can be counted — where the
/// profile's 64 columns over the whole height show only where the deck is.
///
/// Cells are scaled as the profile's (`min(1, count / (0.25 · mean))` per channel, over
/// its non-empty cells), so any density gives the same strip. Returns
/// `STRIP_PLANES · STRIP_ROWS × STRIP_LENGTH` floats, channel-major; zeros for no deck.
pub fn deck_strip(local: &[[f32; 3]], half_x: f64, half_y: f64) -> Result<Vec<f32>> {
    if !(half_x.is_finite() && half_y.is_finite() && half_x > 0.0 && half_y > 0.0) {
        return Err(RoiError::Invalid(format!(
            "a deck strip needs a box of positive finite half length and width, got {half_x} x {half_y}"
        )));
    }
    let (nx, nr) = (STRIP_LENGTH, STRIP_ROWS);
    let mut counts = vec![0u32; STRIP_PLANES * nr * nx];
    if let Some((z_lo, z_hi)) = deck_band(local, half_x, half_y) {
        let cell = |t: f64, n: usize| -> Option<usize> {
            (0.0..=1.0)
                .contains(&t)
                .then(|| ((t * n as f64) as usize).min(n - 1))
        };
        for p in local {
            let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            let (Some(ix), Some(iz)) = (
                cell(x.abs() / half_x, nx),
                cell((z - z_lo) / (z_hi - z_lo), nr),
            ) else {
                continue;
            };
            counts[iz * nx + ix] += 1;
            if let Some(iy) = cell(0.5 * (y / half_y + 1.0), nr) {
                let plane = if iz < nr / 2 { 1 } else { 2 };
                counts[(plane * nr + iy) * nx + ix] += 1;
            }
        }
    }
    Ok(scale_cells(&counts, nr * nx))
}

/// Each `per`-cell channel of `counts` as `min(1, count / (0.25 · mean))`, `mean` over
/// the channel's non-empty cells (all zeros for an empty channel).
fn scale_cells(counts: &[u32], per: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; counts.len()];
    for (c, o) in counts.chunks(per).zip(out.chunks_mut(per)) {
        let (sum, n) = c
            .iter()
            .filter(|&&v| v > 0)
            .fold((0.0f64, 0usize), |(s, n), &v| (s + f64::from(v), n + 1));
        if n == 0 {
            continue;
        }
        let scale = 0.25 * sum / n as f64;
        for (v, x) in c.iter().zip(o.iter_mut()) {
            *x = (f64::from(*v) / scale).min(1.0) as f32;
        }
    }
    out
}

/// What [`close_ups`] gives the encoder.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CloseUps {
    /// [`probe_points`] at [`PROBE_POSITIONS`].
    pub probes: Vec<f32>,
    /// [`profile_view`].
    pub profile: Vec<f32>,
    /// [`deck_strip`], empty when not asked for.
    pub strip: Vec<f32>,
}

/// The encoder's close-ups of world points: each mapped by `to_local` into the
/// bridge-local normalised frame of a box `dx × dy × dz`, then [`probe_points`] (`n`
/// per probe at [`PROBE_POSITIONS`], `seed`), [`profile_view`] and, with `strip`,
/// [`deck_strip`]. Training samples (synth) and recon's encode stage both call this,
/// so the inputs are the same bytes.
pub fn close_ups(
    points: &[[f64; 3]],
    to_local: impl Fn([f64; 3]) -> [f64; 3],
    [dx, dy, dz]: [f64; 3],
    n: usize,
    strip: bool,
    seed: u64,
) -> Result<CloseUps> {
    let local: Vec<[f32; 3]> = points
        .iter()
        .map(|&p| {
            let q = to_local(p);
            [q[0] as f32, q[1] as f32, q[2] as f32]
        })
        .collect();
    let (hx, hy) = (0.5 * dx / dz, 0.5 * dy / dz);
    Ok(CloseUps {
        probes: probe_points(&local, hx, hy, &PROBE_POSITIONS, n, seed)?,
        profile: profile_view(&local, hx, hy)?,
        strip: if strip {
            deck_strip(&local, hx, hy)?
        } else {
            Vec::new()
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_decks_section_is_its_band_core_less_a_cell_and_its_plans_outer_rows() {
        let (nx, nr) = (STRIP_LENGTH, STRIP_ROWS);
        let mut strip = vec![0.0f32; STRIP_PLANES * nr * nx];
        // the upper plan's rows 9-22 on every column but the first 100 (a tower leg
        // widens 40 columns to rows 4-27, the lower plan shows rows 10-21)
        for c in 100..nx {
            let rows = if (200..240).contains(&c) {
                4..28
            } else {
                9..23
            };
            for r in rows {
                strip[(2 * nr + r) * nx + c] = 1.0;
            }
            for r in 10..22 {
                strip[(nr + r) * nx + c] = 0.5;
            }
        }
        // a core 0.02 deep from z = -0.2 (the band widened as deck_band widens it)
        let cell = 1.0 / DECK_LEVEL_BINS as f64;
        let pad = 0.1 * 0.02 + 2.0 * cell;
        let band = (-0.2 - pad, -0.18 + pad);
        let s = deck_section(&strip, band, 0.16)
            .expect("ok")
            .expect("a section");
        assert!((s.z[0] - (-0.2 + cell)).abs() < 1e-12 && (s.z[1] - (-0.18 - cell)).abs() < 1e-12);
        let row = 0.32 / nr as f64;
        assert!((s.y[0] - (9.5 * row - 0.16)).abs() < 1e-12, "{s:?}");
        assert!((s.y[1] - (22.5 * row - 0.16)).abs() < 1e-12, "{s:?}");
        // no deck: none; a thin band: none; a wrong strip or width: an error
        let empty = vec![0.0f32; strip.len()];
        assert_eq!(deck_section(&empty, band, 0.16).expect("ok"), None);
        assert_eq!(
            deck_section(&strip, (-0.2, -0.2 + 5.0 * cell), 0.16).expect("ok"),
            None
        );
        assert!(deck_section(&strip[1..], band, 0.16).is_err());
        assert!(deck_section(&strip, band, 0.0).is_err());
    }

    #[test]
    fn slabs_are_normalised_mirrored_and_deterministic() {
        // a line of points along the bridge at y = 0.1, z = -0.2, from x = -4 to 4
        let local: Vec<[f32; 3]> = (0..=800)
            .map(|i| [-4.0 + 0.01 * i as f32, 0.1, -0.2])
            .collect();
        let p = probe_points(&local, 4.0, 0.5, &[0.0, 0.5], 64, 3).expect("ok");
        assert_eq!(p.len(), 2 * 64 * 3);
        for q in p.chunks(3) {
            assert!(q[0].abs() <= 1.0 + 1e-6, "{q:?}");
            assert!(
                (q[1] - 0.2).abs() < 1e-6 && (q[2] + 0.4).abs() < 1e-6,
                "{q:?}"
            );
        }
        // the probe at 0.5 holds slab x in [1.5, 2.5] and its mirror: 2 × 101 points,
        // so 64 distinct samples, each position at most twice
        let xs: Vec<i32> = p[64 * 3..]
            .chunks(3)
            .map(|q| (q[0] * 100.0).round() as i32)
            .collect();
        for x in &xs {
            assert!(xs.iter().filter(|y| *y == x).count() <= 2);
        }
        assert_eq!(
            p,
            probe_points(&local, 4.0, 0.5, &[0.0, 0.5], 64, 3).expect("ok")
        );
        assert_ne!(
            p,
            probe_points(&local, 4.0, 0.5, &[0.0, 0.5], 64, 4).expect("ok")
        );
    }

    #[test]
    fn profile_folds_bins_and_ignores_density() {
        // a deck along the whole bridge at z = 0.1, one pier at x = ±3 (half length 4)
        let mut local: Vec<[f32; 3]> = (0..=800)
            .map(|i| [-4.0 + 0.01 * i as f32, 0.0, 0.1])
            .collect();
        for i in 0..60 {
            let z = -0.5 + 0.01 * i as f32;
            local.push([3.0, 0.0, z]);
            local.push([-3.0, 0.0, z]);
        }
        let p = profile_view(&local, 4.0, 1.0).expect("ok");
        let (nx, nb) = (PROFILE_BINS_X, PROFILE_BINS);
        assert_eq!(p.len(), 2 * nb * nx);
        let z = |iz: usize, ix: usize| p[iz * nx + ix];
        // the deck's z cell is full everywhere; the pier fills its column below it
        let deck = ((0.1 + 0.5) * nb as f32) as usize;
        assert!((0..nx).all(|ix| z(deck, ix) == 1.0));
        let pier = 3 * nx / 4;
        assert!((0..deck - 1).all(|iz| z(iz, pier) > 0.0));
        assert!((0..deck - 1).all(|iz| z(iz, pier / 2) == 0.0));
        // across: everything at y = 0, the middle cell
        assert!((0..nx).all(|ix| p[(nb + nb / 2) * nx + ix] == 1.0));
        // twice the points, the same profile
        let twice: Vec<[f32; 3]> = local.iter().chain(local.iter()).copied().collect();
        assert_eq!(profile_view(&twice, 4.0, 1.0).expect("ok"), p);
        assert!(profile_view(&[], 4.0, 1.0)
            .expect("ok")
            .iter()
            .all(|&v| v == 0.0));
        assert!(profile_view(&local, 4.0, f64::NAN).is_err());
    }

    #[test]
    fn empty_slabs_are_zeros_and_small_slabs_repeat() {
        let local = vec![[0.0f32, 0.0, 0.1], [0.05, 0.0, 0.1]];
        let p = probe_points(&local, 2.0, 0.1, &[0.0, 0.9], 5, 0).expect("ok");
        assert!(p[15..].iter().all(|&v| v == 0.0));
        let mut xs: Vec<f32> = p[..15].chunks(3).map(|q| q[0]).collect();
        xs.sort_by(f32::total_cmp);
        xs.dedup();
        assert_eq!(xs, vec![0.0, 0.5]);
        assert!(probe_points(&local, 0.0, 0.1, &[0.0], 5, 0).is_err());
        assert!(probe_points(&local, 1.0, 0.1, &[1.5], 5, 0).is_err());
    }

    /// A truss-like deck: a plate of points at z = 0.1 (the bottom chord level) and
    /// two top chords at z = 0.2, verticals between them every 0.5 along the bridge,
    /// a tower, and terrain at the bottom of the box that outnumbers the deck.
    fn decked(copies: usize) -> Vec<[f32; 3]> {
        let mut local = Vec::new();
        for _ in 0..copies {
            for i in 0..=1600 {
                let x = -4.0 + 0.005 * i as f32;
                for j in 0..=8 {
                    local.push([x, -0.19 + 0.0475 * j as f32, 0.1]);
                }
                local.push([x, -0.19, 0.2]);
                local.push([x, 0.19, 0.2]);
                for j in 0..=20 {
                    // terrain: more points than the deck
                    local.push([x, -0.2 + 0.02 * j as f32, -0.5 + 0.001 * (i % 5) as f32]);
                }
            }
            for k in -8..=8 {
                for j in 1..=99 {
                    local.push([0.5 * k as f32, 0.19, 0.1 + 0.001 * j as f32]);
                }
            }
            for j in 0..=100 {
                local.push([1.0, 0.0, -0.5 + 0.01 * j as f32]);
            }
        }
        local
    }

    #[test]
    fn the_strip_hugs_the_deck_above_the_terrain_and_resolves_its_verticals() {
        let local = decked(1);
        let (lo, hi) = deck_band(&local, 4.0, 0.2).expect("a deck");
        // the band holds both chord levels and little more (not the tower, nor the terrain)
        assert!(lo < 0.1 && hi > 0.2 && hi - lo < 0.16, "band {lo} .. {hi}");
        let s = deck_strip(&local, 4.0, 0.2).expect("ok");
        let (nx, nr) = (STRIP_LENGTH, STRIP_ROWS);
        assert_eq!(s.len(), STRIP_PLANES * nr * nx);
        let at = |plane: usize, r: usize, ix: usize| s[(plane * nr + r) * nx + ix];
        let row = |z: f64| ((z - lo) / (hi - lo) * nr as f64) as usize;
        let (bottom, top) = (row(0.1), row(0.2));
        assert!(top - bottom >= 20, "the chords {bottom}, {top} rows apart");
        // the chords all along
        assert!((0..nx).all(|ix| at(0, bottom, ix) > 0.0 && at(0, top, ix) > 0.0));
        // between them the verticals only in the columns of |x| = 0.5 k (k · 64; x = 4
        // in the last), the tower's (|x| = 1: 128) among them
        for r in bottom + 2..top - 1 {
            for ix in 0..nx {
                let v = at(0, r, ix) > 0.0;
                assert_eq!(v, ix % 64 == 0 || ix == nx - 1, "row {r} column {ix}");
            }
        }
        // below the bottom chord only the tower
        assert!((0..nx).filter(|&ix| at(0, 0, ix) > 0.0).eq([128]));
        // the plans: the plate's 9 lines across below, the 2 top chords above
        let lines = |plane: usize| (0..nr).filter(|&r| at(plane, r, 300) > 0.0).count();
        assert_eq!((lines(1), lines(2)), (9, 2));
        // any density gives the same strip
        assert_eq!(deck_strip(&decked(3), 4.0, 0.2).expect("ok"), s);
        assert!(deck_strip(&local, 4.0, 0.0).is_err());
        assert!(deck_strip(&[], 4.0, 0.2)
            .expect("ok")
            .iter()
            .all(|&v| v == 0.0));
        let strip = close_ups(
            &local
                .iter()
                .map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
                .collect::<Vec<_>>(),
            |p| p,
            [8.0, 0.4, 1.0],
            16,
            true,
            0,
        )
        .expect("ok")
        .strip;
        assert_eq!(strip, s);
    }
}
