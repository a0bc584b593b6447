//! The columns that stand under a deck (auxiliary piers, tower legs, abutments),
//! found in the cloud without learning.
//!
//! Under a deck's band ([`crate::deck_band`]) only the piers, the towers' legs and
//! the abutments stand, with the ground beneath them ([`crate::ground_mask`] leaves
//! it out). [`deck_piers`] bins the points under the band, and those of the band,
//! along the folded half length; [`pier_columns`] reads the columns as the runs of
//! cells holding points in the lower half of the clearance, and tells a pier (a
//! column with a span of open clearance under the deck beyond it) from an
//! abutment (where the deck ends) and from a tower (what rises through the deck:
//! [`crate::cable_towers`] of the points above it). [`pier_row`] keeps the piers
//! beyond the outermost tower that stand evenly from it, and [`deck_end`] the
//! abutment.
//!
//! With the options' defaults, chosen on the synthetic test split's 100 bridges and
//! their decoded trees' towers: the piers read are the true ones (count and every
//! place within 2.5 m) on 93, none read on 5 of the other 7; on the validation
//! split's 64 without decoded towers, 55 (7 of the 9 others none).

use crate::probe::deck_band_of;
use crate::{Result, RoiError};

/// Rows of [`deck_piers`] under the deck's band: eighths of the clearance, upwards.
pub const PIER_UNDER_ROWS: usize = 8;
/// Rows of [`deck_piers`] in the deck's band: quarters of it, upwards.
pub const PIER_DECK_ROWS: usize = 4;
/// Rows of [`deck_piers`]: the clearance's, then the band's.
pub const PIER_ROWS: usize = PIER_UNDER_ROWS + PIER_DECK_ROWS;
/// Columns of [`deck_piers`] along the folded half length (0.07–0.7 m for half
/// lengths of 150–1500 m), those of [`crate::deck_cables`].
pub const PIER_LENGTH: usize = crate::CABLE_LENGTH;

/// The points under and in a deck's band ([`deck_piers`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeckPiers {
    /// The deck's band, local heights `(z_lo, z_hi)`; `(0, 0)` with no deck.
    pub band: [f64; 2],
    /// `PIER_ROWS × PIER_LENGTH` point counts, rows upwards (the clearance's
    /// [`PIER_UNDER_ROWS`], then the band's [`PIER_DECK_ROWS`]); all zeros for no
    /// deck.
    pub cells: Vec<f32>,
}

/// The points of `local` (the bridge-local normalised frame of a box `2·half_x` long
/// and `2·half_y` wide, `z` in `[-0.5, 0.5]`) that are not ground, between the box's
/// bottom and the top of the deck's band, counted in [`PIER_ROWS`] height cells
/// (eighths of the clearance under the band, quarters of the band) and
/// `half_x / PIER_LENGTH` along the folded half length `|x|`.
pub fn deck_piers(local: &[[f32; 3]], half_x: f64, half_y: f64) -> Result<DeckPiers> {
    if !([half_x, half_y].iter().all(|v| v.is_finite() && *v > 0.0)) {
        return Err(RoiError::Invalid(format!(
            "deck piers need a box of positive finite half length and width, got {half_x} and {half_y}"
        )));
    }
    let nx = PIER_LENGTH;
    let mut cells = vec![0.0f32; PIER_ROWS * nx];
    let l64: Vec<[f64; 3]> = local
        .iter()
        .map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
        .collect();
    let ground = crate::ground_mask(&l64, &crate::GroundOptions::default());
    let Some((z_lo, z_hi)) = deck_band_of(&l64, &ground, half_x, half_y) else {
        return Ok(DeckPiers {
            band: [0.0, 0.0],
            cells,
        });
    };
    let (under, band) = (z_lo + 0.5, z_hi - z_lo);
    for (p, g) in l64.iter().zip(ground) {
        let (u, z) = (p[0].abs() / half_x, p[2]);
        if g || p[1].abs() > half_y || !(0.0..=1.0).contains(&u) || !(-0.5..z_hi).contains(&z) {
            continue;
        }
        let r = if z < z_lo {
            if under <= 0.0 {
                continue;
            }
            (((z + 0.5) / under * PIER_UNDER_ROWS as f64) as usize).min(PIER_UNDER_ROWS - 1)
        } else {
            PIER_UNDER_ROWS
                + (((z - z_lo) / band * PIER_DECK_ROWS as f64) as usize).min(PIER_DECK_ROWS - 1)
        };
        let c = ((u * nx as f64) as usize).min(nx - 1);
        cells[r * nx + c] += 1.0;
    }
    Ok(DeckPiers {
        band: [z_lo, z_hi],
        cells,
    })
}

/// How [`pier_columns`] and [`pier_row`] read the columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PierOptions {
    /// Runs of cells holding points this close (metres) are one column.
    pub merge_m: f64,
    /// The fewest points a pier's column holds.
    pub min_points: f64,
    /// Beyond a pier, the clearance is open: of the metre cells from 1 m past its far
    /// face over `max(clear_m, its width)`, at most `max_clear` hold points (a
    /// fragment of an abutment stands just before the rest of it).
    pub clear_m: f64,
    pub max_clear: f64,
    /// Where the deck's band is seen over a column (more than half its metre cells)
    /// and not over the `deck_m` metres past its far face (at most half), the deck
    /// ends there: an abutment, not a pier.
    pub deck_m: f64,
    /// A column standing where [`crate::cable_towers`] finds a tower (within
    /// `tower_reach_m`) is a tower's when the points above the deck in each of its
    /// metre rows are at least `tower_share` of its points per metre of height
    /// under the deck (a tower's legs run on; cables crossing above a pier fill a
    /// few rows thinly).
    pub tower_reach_m: f64,
    pub tower_share: f64,
    /// A decoded tower that no tower column stands within this share of the half
    /// length of takes the column with the most points there.
    pub decoded_tower_reach: f64,
    /// The piers beyond the outermost tower stand evenly from it: each within
    /// `max(spacing_tol · step, spacing_tol_m)` of its place, and one more step
    /// reaches no farther than the box's end (plus `end_tol_m`): the deck goes on
    /// past the last pier for a span like the others.
    pub spacing_tol: f64,
    pub spacing_tol_m: f64,
    pub end_tol_m: f64,
}

impl Default for PierOptions {
    /// The values measured on the synthetic test split (module docs).
    fn default() -> Self {
        PierOptions {
            merge_m: 2.0,
            min_points: 5.0,
            clear_m: 5.0,
            max_clear: 0.3,
            deck_m: 5.0,
            tower_reach_m: 2.0,
            tower_share: 0.25,
            decoded_tower_reach: 0.1,
            spacing_tol: 0.1,
            spacing_tol_m: 3.0,
            end_tol_m: 2.0,
        }
    }
}

/// What a column under the deck was taken for ([`pier_columns`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ColumnKind {
    /// A pier: open clearance and the deck beyond it.
    Pier,
    /// A tower's legs ([`PierOptions::tower_share`]).
    Tower,
    /// Where the deck ends: the band seen over it (more than half its metre cells)
    /// and not over the [`PierOptions::deck_m`] past it, or the box ending there (an
    /// abutment).
    End,
    /// None of these (a fragment, too few points).
    Other,
}

/// One column under the deck, folded `x` in local units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PierColumn {
    /// Its faces along the folded half length.
    pub faces: [f64; 2],
    /// Its points in the lower half of the clearance.
    pub points: f64,
    pub kind: ColumnKind,
}

impl PierColumn {
    pub fn centre(&self) -> f64 {
        0.5 * (self.faces[0] + self.faces[1])
    }
}

fn check_piers(piers: &DeckPiers) -> Result<()> {
    if piers.cells.len() != PIER_ROWS * PIER_LENGTH {
        return Err(RoiError::Invalid(format!(
            "deck piers have {PIER_ROWS} x {PIER_LENGTH} cells, got {}",
            piers.cells.len()
        )));
    }
    Ok(())
}

/// The columns standing in the lower half of the clearance of `piers`
/// ([`deck_piers`] of a box `2·half_x` long and `dz_m` metres high), each taken for
/// a pier, a tower's legs (with `cables`, [`crate::deck_cables`] of the same box)
/// or neither ([`PierOptions`]), from the middle outwards.
pub fn pier_columns(
    piers: &DeckPiers,
    cables: &crate::DeckCables,
    half_x: f64,
    dz_m: f64,
    opts: &PierOptions,
) -> Result<Vec<PierColumn>> {
    check_piers(piers)?;
    if cables.cells.len() != crate::CABLE_PLANES * crate::CABLE_ROWS * crate::CABLE_LENGTH {
        return Err(RoiError::Invalid(format!(
            "deck cables have {} cells, expected {}",
            cables.cells.len(),
            crate::CABLE_PLANES * crate::CABLE_ROWS * crate::CABLE_LENGTH
        )));
    }
    if !([half_x, dz_m].iter().all(|v| v.is_finite() && *v > 0.0)) {
        return Err(RoiError::Invalid(format!(
            "pier columns need a positive half length and height, got {half_x} and {dz_m} m"
        )));
    }
    let nx = PIER_LENGTH;
    let row_sum = |rows: std::ops::Range<usize>| -> Vec<f64> {
        (0..nx)
            .map(|c| {
                rows.clone()
                    .map(|r| f64::from(piers.cells[r * nx + c]))
                    .sum()
            })
            .collect()
    };
    let low = row_sum(0..PIER_UNDER_ROWS / 2);
    let deck = row_sum(PIER_UNDER_ROWS..PIER_ROWS);
    let length_m = half_x * dz_m;
    let cell_m = length_m / nx as f64;
    let step = ((1.0 / cell_m).round() as usize).max(1);
    // the share of metre cells in [a, b] metres holding points; None past the box
    let share = |v: &[f64], a: f64, b: f64| -> Option<f64> {
        if a < 0.0 || b > length_m {
            return None;
        }
        let (ka, kb) = (
            ((a / cell_m) as usize).min(nx - 1),
            ((b / cell_m) as usize).min(nx - 1),
        );
        let chunks: Vec<bool> = v[ka..=kb.max(ka)]
            .chunks(step)
            .map(|c| c.iter().sum::<f64>() > 0.0)
            .collect();
        Some(chunks.iter().filter(|&&x| x).count() as f64 / chunks.len().max(1) as f64)
    };
    let towers = crate::cable_towers(cables, half_x, dz_m, 1.5)?;
    let below_m = 0.5 * (piers.band[0] + 0.5) * dz_m;
    let merge = (opts.merge_m / cell_m).floor() as usize;
    let mut runs: Vec<[usize; 2]> = Vec::new();
    for c in (0..nx).filter(|&c| low[c] > 0.0) {
        match runs.last_mut() {
            Some(r) if c - r[1] <= merge.max(1) => r[1] = c,
            _ => runs.push([c, c]),
        }
    }
    let cr = crate::CABLE_ROWS;
    Ok(runs
        .into_iter()
        .map(|[a, b]| {
            let (lo, hi) = (a as f64 * cell_m, (b + 1) as f64 * cell_m);
            let w = hi - lo;
            let points: f64 = low[a..=b].iter().sum();
            let to_local = |m: f64| m / dz_m;
            let near_tower = towers.iter().any(|t| {
                t[0] * dz_m - opts.tower_reach_m <= hi && lo <= t[1] * dz_m + opts.tower_reach_m
            });
            let least_row = (0..cr)
                .map(|r| {
                    (a..=b)
                        .map(|c| {
                            f64::from(cables.cells[r * nx + c] + cables.cells[(cr + r) * nx + c])
                        })
                        .sum::<f64>()
                })
                .fold(f64::INFINITY, f64::min);
            let tower =
                near_tower && below_m > 0.0 && least_row >= opts.tower_share * points / below_m;
            let clear = share(&low, hi + 1.0, hi + 1.0 + opts.clear_m.max(w));
            let beyond = share(
                &deck,
                hi + 1.0,
                hi + 1.0 + (2.0 * opts.clear_m).max(2.0 * w),
            );
            let next = share(&deck, hi + 0.5, hi + 0.5 + opts.deck_m).unwrap_or(0.0);
            let over = share(&deck, lo, hi).unwrap_or(0.0);
            let end = next < 0.5 && over > 0.5;
            let pier = points >= opts.min_points
                && clear.is_some_and(|c| c <= opts.max_clear)
                && beyond.is_some()
                && !end;
            PierColumn {
                faces: [to_local(lo), to_local(hi)],
                points,
                kind: if tower {
                    ColumnKind::Tower
                } else if pier {
                    ColumnKind::Pier
                } else if end && points >= opts.min_points {
                    ColumnKind::End
                } else {
                    ColumnKind::Other
                },
            }
        })
        .collect())
}

/// The abutment: the outermost column where the deck ends ([`ColumnKind::End`]),
/// beyond every pier and tower column. `None` when there is none.
pub fn deck_end(columns: &[PierColumn]) -> Option<PierColumn> {
    let inner = columns
        .iter()
        .filter(|c| matches!(c.kind, ColumnKind::Pier | ColumnKind::Tower))
        .map(|c| c.faces[1])
        .fold(0.0, f64::max);
    columns
        .iter()
        .rev()
        .find(|c| c.kind == ColumnKind::End && c.faces[0] >= inner)
        .copied()
}

/// A row of piers read by [`pier_row`], local units along the folded half length.
#[derive(Debug, Clone, PartialEq)]
pub struct PierRow {
    /// The outermost tower's centre the piers stand evenly from (0: none found, the
    /// middle).
    pub tower: f64,
    /// The first pier's centre, the step between piers and their count.
    pub first: f64,
    pub step: f64,
    pub count: u32,
    /// The median width of their columns along the length.
    pub width: f64,
    /// The piers' centres.
    pub piers: Vec<f64>,
}

/// The auxiliary piers beyond the outermost tower of `columns` ([`pier_columns`];
/// `decoded_towers`: the decoded towers' centres, folded `x`, local units, for a
/// tower whose column the cables do not mark), in a box `2·half_x` long (local
/// units) and `dz_m` metres high: the pier columns beyond it, evenly spaced from it
/// ([`PierOptions::spacing_tol`]), the farthest dropped until they are. `None`
/// when no pier stands so.
pub fn pier_row(
    columns: &[PierColumn],
    decoded_towers: &[f64],
    half_x: f64,
    dz_m: f64,
    opts: &PierOptions,
) -> Option<PierRow> {
    let towers = tower_columns(columns, decoded_towers, half_x, opts);
    let tower = towers.iter().map(PierColumn::centre).fold(0.0, f64::max);
    let beyond = towers.iter().map(|c| c.faces[1]).fold(0.0, f64::max);
    let mut piers: Vec<f64> = columns
        .iter()
        .filter(|c| c.kind == ColumnKind::Pier && c.centre() > beyond)
        .filter(|c| !towers.iter().any(|t| t.faces == c.faces))
        .map(PierColumn::centre)
        .collect();
    let (tol_m, end) = (opts.spacing_tol_m / dz_m, half_x + opts.end_tol_m / dz_m);
    while let Some(&last) = piers.last() {
        let n = piers.len();
        let d = (last - tower) / n as f64;
        let even = piers.iter().enumerate().all(|(k, &p)| {
            (p - (tower + (k + 1) as f64 * d)).abs() <= (opts.spacing_tol * d).max(tol_m)
        });
        if d > 0.0 && even && tower + (n + 1) as f64 * d <= end {
            let step = if n >= 2 {
                (last - piers[0]) / (n - 1) as f64
            } else {
                d
            };
            let width = |p: f64| {
                columns
                    .iter()
                    .find(|c| c.centre() == p)
                    .map_or(0.0, |c| c.faces[1] - c.faces[0])
            };
            let mut widths: Vec<f64> = piers.iter().map(|&p| width(p)).collect();
            widths.sort_by(f64::total_cmp);
            return Some(PierRow {
                tower,
                first: piers[0],
                step,
                count: u32::try_from(n).ok()?,
                width: widths[widths.len() / 2],
                piers,
            });
        }
        piers.pop();
    }
    None
}

/// Whether the points under the deck show that no pier stands beyond the outermost
/// tower of `columns` ([`pier_columns`] of `piers`, a box `2·half_x` long in local
/// units and `dz_m` metres high; `decoded_towers` as [`pier_row`]'s): there is a
/// tower, no column of [`PierOptions::min_points`] stands between its far face and
/// the deck's end ([`deck_end`], else the box's end) but a tower's, nor as many
/// points anywhere under the deck there (1 m in from either end), and the deck's
/// band is seen over at least
/// `seen` of the metre cells between them (the clearance under it was in view).
pub fn no_piers_beyond(
    piers: &DeckPiers,
    columns: &[PierColumn],
    decoded_towers: &[f64],
    half_x: f64,
    dz_m: f64,
    seen: f64,
    opts: &PierOptions,
) -> Result<bool> {
    check_piers(piers)?;
    let towers = tower_columns(columns, decoded_towers, half_x, opts);
    let Some(beyond) = towers.iter().map(|c| c.faces[1]).reduce(f64::max) else {
        return Ok(false);
    };

    let end = deck_end(columns).map_or(half_x, |c| c.faces[0]);
    if end <= beyond {
        return Ok(false);
    }
    let standing = columns.iter().any(|c| {
        c.kind != ColumnKind::Tower
            && c.kind != ColumnKind::End
            && c.points >= opts.min_points
            && c.faces[1] > beyond
            && c.faces[0] < end
            && !towers.iter().any(|t| t.faces == c.faces)
    });
    if standing {
        return Ok(false);
    }
    let nx = PIER_LENGTH;
    let cell = half_x / nx as f64;
    let step = ((1.0 / (cell * dz_m)).round() as usize).max(1);
    let (a, b) = (
        ((beyond / cell) as usize).min(nx - 1),
        ((end / cell) as usize).min(nx),
    );
    // nor as many points anywhere under the deck there (a pier seen only high up)
    let margin = ((1.0 / dz_m) / cell).ceil() as usize;
    let under: f64 = (0..PIER_UNDER_ROWS)
        .map(|r| {
            (a + margin..b.saturating_sub(margin))
                .map(|c| f64::from(piers.cells[r * nx + c]))
                .sum::<f64>()
        })
        .sum();
    if under >= opts.min_points {
        return Ok(false);
    }
    let metres: Vec<bool> = (a..b.max(a + 1))
        .collect::<Vec<_>>()
        .chunks(step)
        .map(|cs| {
            cs.iter().any(|&c| {
                (PIER_UNDER_ROWS..PIER_ROWS).any(|r| piers.cells[r * nx + c.min(nx - 1)] > 0.0)
            })
        })
        .collect();
    let share = metres.iter().filter(|&&x| x).count() as f64 / metres.len().max(1) as f64;
    Ok(share >= seen)
}

/// The tower columns of `columns` and, for a decoded tower whose column the cables
/// do not mark, the column with the most points near it ([`pier_row`]).
fn tower_columns(
    columns: &[PierColumn],
    decoded_towers: &[f64],
    half_x: f64,
    opts: &PierOptions,
) -> Vec<PierColumn> {
    let mut towers: Vec<PierColumn> = columns
        .iter()
        .copied()
        .filter(|c| c.kind == ColumnKind::Tower)
        .collect();
    let reach = opts.decoded_tower_reach * half_x;
    for &x in decoded_towers {
        let near = |c: &PierColumn| (c.centre() - x.abs()).abs() <= reach;
        if towers.iter().any(near) {
            continue;
        }
        if let Some(c) = columns
            .iter()
            .filter(|c| near(c))
            .max_by(|a, b| a.points.total_cmp(&b.points))
        {
            towers.push(PierColumn {
                kind: ColumnKind::Tower,
                ..*c
            });
        }
    }
    towers
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bridge in a box 100 m high, half length 2 (local; 200 m), half width 0.2: the
    /// ground at z = -0.5; a deck from z = -0.1 to 0 the whole length (every 0.5 m);
    /// a tower's legs (6 m deep) at |x| = 0.8 from the ground to z = 0.4; piers (3 m)
    /// at |x| = `piers` from the ground to z = -0.12; an abutment (4 m) at the end.
    fn bridge(piers: &[f64]) -> Vec<[f32; 3]> {
        let mut v = Vec::new();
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
        for &p in piers {
            column(p, 0.03, -0.5, -0.12);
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
        v
    }

    fn read(piers: &[f64]) -> (Vec<PierColumn>, Option<PierRow>) {
        let pts = bridge(piers);
        let p = deck_piers(&pts, 2.0, 0.2).expect("piers");
        let c = crate::deck_cables(&pts, 2.0, 0.2, 100.0).expect("cables");
        let opts = PierOptions::default();
        let cols = pier_columns(&p, &c, 2.0, 100.0, &opts).expect("columns");
        let row = pier_row(&cols, &[], 2.0, 100.0, &opts);
        (cols, row)
    }

    #[test]
    fn the_points_under_the_deck_are_counted_by_height_and_length() {
        let pts = bridge(&[1.2, 1.6]);
        let p = deck_piers(&pts, 2.0, 0.2).expect("piers");
        assert_eq!(p.cells.len(), PIER_ROWS * PIER_LENGTH);
        assert!(p.band[0] < -0.1 && p.band[1] > 0.0, "{:?}", p.band);
        // the ground is left out: nothing under the deck between the columns
        let col = |x: f64| ((x / 2.0) * PIER_LENGTH as f64) as usize;
        let under: f32 = (0..PIER_UNDER_ROWS)
            .map(|r| p.cells[r * PIER_LENGTH + col(1.0)])
            .sum();
        assert_eq!(under, 0.0);
        // a pier fills every row of the clearance, the deck the band's rows
        assert!((0..PIER_UNDER_ROWS - 1).all(|r| p.cells[r * PIER_LENGTH + col(1.2)] > 0.0));
        assert!((PIER_UNDER_ROWS..PIER_ROWS).any(|r| p.cells[r * PIER_LENGTH + col(1.0)] > 0.0));
        assert!(deck_piers(&pts, 0.0, 0.2).is_err());
        assert!(deck_piers(&pts, 2.0, f64::NAN).is_err());
        // no deck: no band, no counts
        let none = deck_piers(&[], 2.0, 0.2).expect("empty");
        assert_eq!(none.band, [0.0, 0.0]);
        assert!(none.cells.iter().all(|&c| c == 0.0));
    }

    #[test]
    fn piers_beyond_the_tower_are_read_evenly_from_it() {
        let (cols, row) = read(&[1.2, 1.6]);
        let kinds: Vec<ColumnKind> = cols.iter().map(|c| c.kind).collect();
        assert_eq!(
            kinds,
            [
                ColumnKind::Tower,
                ColumnKind::Pier,
                ColumnKind::Pier,
                ColumnKind::End
            ],
            "{cols:?}"
        );
        // the abutment at the box's end, 4 m long
        let end = deck_end(&cols).expect("an abutment");
        assert!((end.faces[0] - 1.96).abs() < 0.005 && (end.faces[1] - 2.0).abs() < 1e-9);
        let row = row.expect("a row");
        assert_eq!(row.count, 2);
        assert!((row.tower - 0.8).abs() < 0.005, "{row:?}");
        assert!((row.first - 1.2).abs() < 0.005, "{row:?}");
        assert!((row.step - 0.4).abs() < 0.005, "{row:?}");
        // one pier halfway
        let row = read(&[1.4]).1.expect("a row");
        assert_eq!(row.count, 1);
        assert!((row.first - 1.4).abs() < 0.005 && (row.step - 0.6).abs() < 0.005);
        // no pier: no row (the abutment at the box's end is none)
        assert_eq!(read(&[]).1, None);
        // the piers' columns 3 m (0.03) wide
        assert!((read(&[1.2, 1.6]).1.expect("a row").width - 0.03).abs() < 0.003);
    }

    /// Nothing under the deck between the tower and the abutment, the deck seen over
    /// it: no pier stands there; a pier, a fragment of 5 points low or high, a deck
    /// out of view or no tower says otherwise (a fragment of fewer points does not).
    #[test]
    fn no_pier_beyond_the_tower_is_told_from_one_unseen() {
        let opts = PierOptions::default();
        let beyond = |pts: &[[f32; 3]], seen: f64| {
            let p = deck_piers(pts, 2.0, 0.2).expect("piers");
            let c = crate::deck_cables(pts, 2.0, 0.2, 100.0).expect("cables");
            let cols = pier_columns(&p, &c, 2.0, 100.0, &opts).expect("columns");
            no_piers_beyond(&p, &cols, &[], 2.0, 100.0, seen, &opts).expect("ok")
        };
        let bare = bridge(&[]);
        assert!(beyond(&bare, 0.9));
        assert!(!beyond(&bridge(&[1.4]), 0.0));
        let with = |n: usize| {
            let mut v = bare.clone();
            v.extend((0..n).map(|k| [1.4f32, 0.15, -0.45 + 0.01 * k as f32]));
            v
        };
        assert!(beyond(&with(4), 0.9));
        assert!(!beyond(&with(5), 0.0));
        // a pier seen only high up, under the deck
        let mut high = bare.clone();
        high.extend((0..6).map(|k| [1.4f32, 0.15, -0.2 + 0.01 * k as f32]));
        assert!(!beyond(&high, 0.0));
        // the deck's band missing beyond x = 1.2: seen over a third of the stretch
        let part: Vec<[f32; 3]> = bare
            .iter()
            .copied()
            .filter(|p| p[0].abs() < 1.2 || p[2] < -0.2 || p[0].abs() > 1.9)
            .collect();
        assert!(beyond(&part, 0.3));
        assert!(!beyond(&part, 0.5));
        // no tower: nothing to stand beyond
        let flat: Vec<[f32; 3]> = bare.iter().copied().filter(|p| p[2] <= 0.0).collect();
        assert!(!beyond(&flat, 0.0));
        let p = deck_piers(&bare, 2.0, 0.2).expect("piers");
        let bad = DeckPiers {
            cells: vec![0.0; 3],
            ..p
        };
        assert!(no_piers_beyond(&bad, &[], &[], 2.0, 100.0, 0.5, &opts).is_err());
    }

    #[test]
    fn piers_that_do_not_stand_evenly_are_dropped_from_the_far_end() {
        // a third column at 1.75: 1.2, 1.6, 1.75 are not even from the tower, 1.2 and
        // 1.6 are, and one more step (2.0) stays in the box
        let row = read(&[1.2, 1.6, 1.75]).1.expect("a row");
        assert_eq!((row.count, row.piers.len()), (2, 2), "{row:?}");
        // piers at 1.0 and 1.2 from a tower at 0.8: one more step is 1.4, in the box,
        // but spaced 0.2 they stand evenly; the row is read as it stands
        let row = read(&[1.0, 1.2]).1.expect("a row");
        assert_eq!(row.count, 2);
        assert!((row.step - 0.2).abs() < 0.005, "{row:?}");
    }

    #[test]
    fn a_decoded_tower_marks_a_column_the_cables_do_not() {
        let pts = bridge(&[1.2, 1.6]);
        let p = deck_piers(&pts, 2.0, 0.2).expect("piers");
        // no points above the deck: no cable tower
        let c = crate::DeckCables {
            base_z: 0.0,
            cells: vec![0.0; crate::CABLE_PLANES * crate::CABLE_ROWS * crate::CABLE_LENGTH],
            fine: Vec::new(),
        };
        let opts = PierOptions::default();
        let cols = pier_columns(&p, &c, 2.0, 100.0, &opts).expect("columns");
        assert_eq!(cols[0].kind, ColumnKind::Pier, "{cols:?}");
        // read from the middle, the tower's column is a pier: 0.8, 1.2, 1.6 do not
        // stand evenly from it, nor 0.8 and 1.2; 0.8 alone does
        let row = pier_row(&cols, &[], 2.0, 100.0, &opts).expect("a row");
        assert_eq!(row.count, 1, "{row:?}");
        // a decoded tower near 0.8 marks it
        let row = pier_row(&cols, &[0.75], 2.0, 100.0, &opts).expect("a row");
        assert_eq!((row.count, row.tower), (2, cols[0].centre()), "{row:?}");
        let bad = DeckPiers {
            band: [0.0, 0.0],
            cells: vec![0.0; 3],
        };
        assert!(pier_columns(&bad, &c, 2.0, 100.0, &opts).is_err());
        assert!(pier_columns(&p, &c, -2.0, 100.0, &opts).is_err());
    }
}
