//! The plane a cable-stayed fan's stays lie in, read from the points along them.
//!
//! [`crate::cable_anchors`] reads where a fan's stays meet the deck along the bridge
//! and [`crate::focus_fan`] where they meet the tower; neither reads where they lie
//! across it. A fan's stays share one plane across the bridge: the middle, or the
//! deck's sides (vertical from H towers, leaning in to the tower's head from A,
//! inverted-Y and diamond towers). Along one stay its offset across the bridge is a
//! straight function of how far up the stay a point lies, so [`fan_plane`] fits
//! that line to the points lying along the fan's stays as seen from the side.
//!
//! On the synthetic test split's 120 fans of the decoded trees (the rows read, the
//! evaluation's 24 000 points of each cloud), the decoded deck anchors lay a median
//! 3.5 m across from the true ones (20 within 1 m), the tower anchors 3.3 m (21); read
//! here (all 120), 0.13 m (110 within 1 m) and 0.02 m (111).

use crate::estimate::quantile;
use crate::{Result, RoiError};

/// A fan's stays as the tree holds them (bridge-local units, either half of the
/// bridge): stay `i` of `count` runs from the tower at `(tower_x, tower_z[0] + i·Δ)`
/// to the deck at `(deck_x[0] + i·δ, deck_z)`, `Δ`, `δ` spreading the first to the last.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FanStays {
    pub tower_x: f64,
    pub tower_z: [f64; 2],
    pub deck_x: [f64; 2],
    pub deck_z: f64,
    pub count: u32,
    /// The decoded deck anchors' offset across the bridge (`|y|` picks the plane).
    pub deck_y: f64,
}

/// Options of [`fan_plane`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneOptions {
    /// A point belongs to the fan when it lies within this many metres of one of its
    /// stays as seen from the side (the `x`–`z` plane).
    pub near_m: f64,
    /// Only points this many metres above the deck's anchors and the deck's band are
    /// read (a truss's top chords stand at the deck's sides).
    pub above_m: f64,
    /// The points in this lower share of the stays' lengths tell which plane shows
    /// ([`PlaneOptions::centre_share`]).
    pub low_share: f64,
    /// The middle plane holds the points within this share of the half width of the
    /// middle; the sides the others.
    pub centre_share: f64,
    /// Fewest points low on the stays for a plane to show there.
    pub min_low: usize,
    /// Fewest points the line is fitted to.
    pub min_points: usize,
    /// Rounds of the fit, each dropping the points farther from the line than this
    /// many times the median distance ([`PlaneOptions::trim`]).
    pub rounds: usize,
    pub trim: f64,
}

impl Default for PlaneOptions {
    fn default() -> Self {
        Self {
            near_m: 1.0,
            above_m: 1.5,
            low_share: 0.3,
            centre_share: 0.25,
            min_low: 5,
            min_points: 10,
            rounds: 4,
            trim: 3.0,
        }
    }
}

/// The plane [`fan_plane`] read: the stays' offsets across the bridge at the deck and
/// at the tower (local units; the sides' as distances from the middle, `>= 0`; the
/// middle's signed), whether it is the middle's, and how many points it was fitted to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FanPlane {
    pub deck_y: f64,
    pub tower_y: f64,
    pub centre: bool,
    pub points: usize,
}

/// The plane across the bridge that the stays of `fan` lie in, read from `local`
/// (the bridge-local normalised frame of a box `2·half_y` wide and `dz_m` metres
/// high), the deck's band topping out at `base_z` ([`crate::DeckCables::base_z`]).
///
/// The points within [`PlaneOptions::near_m`] of a stay seen from the side, above
/// the deck's anchors and band, each give their offset `y` and how far up their
/// stay they lie, `s` (0 at the deck, 1 at the tower). Low on the stays the points
/// show the middle plane (`|y|` within [`PlaneOptions::centre_share`] of the half
/// width) or the sides' or both; the fan takes the one nearest its decoded deck
/// anchors (a bridge of three planes holds a fan for each). Its line `y = y_deck +
/// s·(y_tower − y_deck)` is fitted to the plane's points by least squares, the
/// outliers trimmed ([`PlaneOptions::rounds`]): signed `y` for the middle, `|y|` for
/// the sides (a side fan is mirrored about the middle), there counting only the
/// points at least half the plane's offset low on the stays from the middle, so
/// that a middle fan's points do not pull it in.
///
/// `None` where no plane shows or too few points follow it, or the line leaves the
/// box. Errors on a box or options that are not finite and positive, or a fan
/// without stays.
pub fn fan_plane(
    local: &[[f32; 3]],
    half_y: f64,
    dz_m: f64,
    base_z: f64,
    fan: &FanStays,
    opts: &PlaneOptions,
) -> Result<Option<FanPlane>> {
    if !([half_y, dz_m, opts.near_m, opts.trim]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0)
        && opts.above_m.is_finite()
        && (0.0..=1.0).contains(&opts.low_share)
        && (0.0..=1.0).contains(&opts.centre_share)
        && base_z.is_finite())
    {
        return Err(RoiError::Invalid(format!(
            "a fan's plane needs a box of positive finite width and height, a finite deck and positive options, got half width {half_y}, {dz_m} m high, deck at {base_z}, {opts:?}"
        )));
    }
    let numbers = [
        fan.tower_x,
        fan.tower_z[0],
        fan.tower_z[1],
        fan.deck_x[0],
        fan.deck_x[1],
        fan.deck_z,
        fan.deck_y,
    ];
    if fan.count == 0 || !numbers.iter().all(|v| v.is_finite()) {
        return Err(RoiError::Invalid(format!(
            "a fan's plane needs a fan of finite stays, got {fan:?}"
        )));
    }
    // the stays, folded to x >= 0: (deck x, deck z, tower x, tower z)
    let sign = if fan.deck_x[0] < 0.0 { -1.0 } else { 1.0 };
    let last = f64::from(fan.count - 1).max(1.0);
    let stays: Vec<[f64; 4]> = (0..fan.count)
        .map(|i| {
            let t = f64::from(i) / last;
            [
                sign * (fan.deck_x[0] + t * (fan.deck_x[1] - fan.deck_x[0])),
                fan.deck_z,
                sign * fan.tower_x,
                fan.tower_z[0] + t * (fan.tower_z[1] - fan.tower_z[0]),
            ]
        })
        .collect();
    let lo_x = stays
        .iter()
        .map(|s| s[0].min(s[2]))
        .fold(f64::INFINITY, f64::min);
    let hi_x = stays
        .iter()
        .map(|s| s[0].max(s[2]))
        .fold(f64::NEG_INFINITY, f64::max);
    let lo_z = fan.deck_z.max(base_z) + opts.above_m / dz_m;
    let hi_z = stays.iter().map(|s| s[3]).fold(f64::NEG_INFINITY, f64::max);
    let near = opts.near_m / dz_m;
    // (s, y) of every point along a stay
    let mut along: Vec<[f64; 2]> = Vec::new();
    for p in local {
        let (x, y, z) = (f64::from(p[0]).abs(), f64::from(p[1]), f64::from(p[2]));
        if !(lo_x..=hi_x).contains(&x) || !(lo_z..=hi_z).contains(&z) || y.abs() > half_y {
            continue;
        }
        let mut best = (f64::INFINITY, 0.0);
        for s in &stays {
            let (ux, uz) = (s[2] - s[0], s[3] - s[1]);
            let len2 = ux * ux + uz * uz;
            if len2 <= 0.0 {
                continue;
            }
            let t = (((x - s[0]) * ux + (z - s[1]) * uz) / len2).clamp(0.0, 1.0);
            let d = (x - s[0] - t * ux).hypot(z - s[1] - t * uz);
            if d < best.0 {
                best = (d, t);
            }
        }
        if best.0 < near {
            along.push([best.1, y]);
        }
    }
    // the planes low on the stays: the middle's and the sides' offsets
    let centre_y = opts.centre_share * half_y;
    let low_median = |centre: bool| {
        let mut v: Vec<f64> = along
            .iter()
            .filter(|a| a[0] < opts.low_share && (a[1].abs() < centre_y) == centre)
            .map(|a| a[1].abs())
            .collect();
        (v.len() >= opts.min_low.max(1)).then(|| quantile(&mut v, 0.5))
    };
    let decoded = fan.deck_y.abs();
    let Some((centre, y0)) = [(true, low_median(true)), (false, low_median(false))]
        .into_iter()
        .filter_map(|(c, m)| m.map(|m| (c, m)))
        .min_by(|a, b| (a.1 - decoded).abs().total_cmp(&(b.1 - decoded).abs()))
    else {
        return Ok(None);
    };
    let points: Vec<[f64; 2]> = if centre {
        along
            .iter()
            .filter(|a| a[1].abs() < centre_y)
            .copied()
            .collect()
    } else {
        along
            .iter()
            .filter(|a| a[1].abs() >= 0.5 * y0 * (1.0 - a[0]))
            .map(|a| [a[0], a[1].abs()])
            .collect()
    };
    let Some((line, used)) = trimmed_line(&points, opts) else {
        return Ok(None);
    };
    let (deck_y, tower_y) = (line[0], line[0] + line[1]);
    if deck_y.abs() > half_y || tower_y.abs() > half_y {
        return Ok(None);
    }
    let (deck_y, tower_y) = if centre {
        (deck_y, tower_y)
    } else {
        (deck_y.max(0.0), tower_y.max(0.0))
    };
    Ok(Some(FanPlane {
        deck_y,
        tower_y,
        centre,
        points: used,
    }))
}

/// The least-squares line `y = c₀ + c₁·s` through `points` (`[s, y]`), refitted
/// [`PlaneOptions::rounds`] times to the points within [`PlaneOptions::trim`] median
/// distances of it, and how many it was last fitted to; `None` for fewer than
/// [`PlaneOptions::min_points`] or a degenerate spread of `s`.
fn trimmed_line(points: &[[f64; 2]], opts: &PlaneOptions) -> Option<([f64; 2], usize)> {
    let mut keep: Vec<[f64; 2]> = points.to_vec();
    let mut line = None;
    for _ in 0..opts.rounds.max(1) {
        if keep.len() < opts.min_points.max(2) {
            return None;
        }
        let n = keep.len() as f64;
        let (ms, my) = keep
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p[0] / n, a.1 + p[1] / n));
        let (sxx, sxy) = keep.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + (p[0] - ms).powi(2), a.1 + (p[0] - ms) * (p[1] - my))
        });
        if sxx <= 1e-12 * n {
            return None;
        }
        let c1 = sxy / sxx;
        let c = [my - c1 * ms, c1];
        line = Some((c, keep.len()));
        let mut res: Vec<f64> = keep
            .iter()
            .map(|p| (p[1] - c[0] - c[1] * p[0]).abs())
            .collect();
        let cut = opts.trim * quantile(&mut res, 0.5);
        let next: Vec<[f64; 2]> = keep
            .iter()
            .filter(|p| (p[1] - c[0] - c[1] * p[0]).abs() <= cut)
            .copied()
            .collect();
        if next.len() == keep.len() {
            break;
        }
        keep = next;
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fan of `n` stays from a tower at x = 0.05, heights 0.2–0.4, to the deck at
    /// x = 0.1–0.9, z = −0.2, lying from `y_deck` at the deck to `y_tower` at the
    /// tower, both sides; `per` points along each stay, jittered across by ± `jitter`.
    fn cloud(y_deck: f64, y_tower: f64, n: u32, per: usize, jitter: f64) -> Vec<[f32; 3]> {
        let mut out = Vec::new();
        let mut state = 12345u64;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for i in 0..n {
            let t = f64::from(i) / f64::from(n - 1);
            let (dx, tz) = (0.1 + 0.8 * t, 0.2 + 0.2 * t);
            for k in 0..per {
                let s = (k as f64 + 0.5) / per as f64;
                for side in [-1.0, 1.0] {
                    let x = dx + s * (0.05 - dx);
                    let z = -0.2 + s * (tz + 0.2);
                    let y = side * (y_deck + s * (y_tower - y_deck)) + jitter * rnd();
                    out.push([x as f32, y as f32, z as f32]);
                    out.push([-x as f32, y as f32, z as f32]);
                }
            }
        }
        out
    }

    fn stays(deck_y: f64) -> FanStays {
        FanStays {
            tower_x: 0.05,
            tower_z: [0.2, 0.4],
            deck_x: [0.1, 0.9],
            deck_z: -0.2,
            count: 9,
            deck_y,
        }
    }

    #[test]
    fn a_leaning_side_plane_is_read_at_the_deck_and_the_tower() {
        // a box 0.3 wide: the sides' stays at 0.1 from the middle, leaning to 0.01
        let local = cloud(0.1, 0.01, 9, 200, 0.002);
        let p = fan_plane(
            &local,
            0.15,
            100.0,
            -0.21,
            &stays(0.05),
            &PlaneOptions::default(),
        )
        .expect("read")
        .expect("a plane");
        assert!(!p.centre);
        assert!((p.deck_y - 0.1).abs() < 0.003, "{p:?}");
        assert!((p.tower_y - 0.01).abs() < 0.003, "{p:?}");
        // the fan on the other half reads the same
        let mut other = stays(0.05);
        other.tower_x = -0.05;
        other.deck_x = [-0.1, -0.9];
        let q = fan_plane(&local, 0.15, 100.0, -0.21, &other, &PlaneOptions::default())
            .expect("read")
            .expect("a plane");
        assert!((q.deck_y - p.deck_y).abs() < 0.003 && (q.tower_y - p.tower_y).abs() < 0.003);
    }

    #[test]
    fn three_planes_give_each_fan_its_own() {
        // the middle plane at 0 and the sides at 0.1, vertical
        let mut local = cloud(0.1, 0.1, 9, 200, 0.002);
        local.extend(cloud(0.0, 0.0, 9, 100, 0.002));
        let opts = PlaneOptions::default();
        let side = fan_plane(&local, 0.15, 100.0, -0.21, &stays(0.07), &opts)
            .expect("read")
            .expect("a plane");
        assert!(
            !side.centre && (side.deck_y - 0.1).abs() < 0.003 && (side.tower_y - 0.1).abs() < 0.003,
            "{side:?}"
        );
        let mid = fan_plane(&local, 0.15, 100.0, -0.21, &stays(0.02), &opts)
            .expect("read")
            .expect("a plane");
        assert!(
            mid.centre && mid.deck_y.abs() < 0.003 && mid.tower_y.abs() < 0.003,
            "{mid:?}"
        );
    }

    #[test]
    fn points_off_the_stays_and_a_bad_box_are_refused() {
        // a cloud nowhere near the stays: nothing read
        let local: Vec<[f32; 3]> = (0..500)
            .map(|i| [0.5, 0.01 * (i % 10) as f32, 0.45])
            .collect();
        assert_eq!(
            fan_plane(
                &local,
                0.15,
                100.0,
                -0.21,
                &stays(0.05),
                &PlaneOptions::default()
            )
            .expect("read"),
            None
        );
        assert!(fan_plane(
            &local,
            0.0,
            100.0,
            -0.21,
            &stays(0.05),
            &PlaneOptions::default()
        )
        .is_err());
        let mut bad = stays(0.05);
        bad.deck_z = f64::NAN;
        let e = fan_plane(&local, 0.15, 100.0, -0.21, &bad, &PlaneOptions::default())
            .expect_err("refused");
        assert!(e.to_string().contains("finite stays"), "{e}");
    }
}
