//! The ground inside the box.
//!
//! A box around a bridge reaches down to where its piers stand, so the crop holds
//! the terrain (or water) under the bridge: on the synthetic test bridges 16–24 % of
//! the cropped points lie more than 3 m from the bridge, nearly all of them there.
//! They are right to keep for the networks (they were trained with them), but a fit
//! of the model to the cloud would try to explain them with members.
//!
//! [`ground_mask`] marks them on a grid over the box's footprint: in a cell whose
//! lowest point lies in the bottom [`GroundOptions::bottom`] of the box, the points
//! within [`GroundOptions::band`] above that lowest point are ground. A pier keeps
//! all of itself but its foot; a deck over a cell with no ground points below it is
//! higher than the bottom slab, so it is kept whole.

use rayon::prelude::*;

/// Settings of [`ground_mask`], in the bridge-local normalised frame (box height 1,
/// `z` from −0.5 to 0.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundOptions {
    /// Grid cell size.
    pub cell: f64,
    /// Thickness of the ground layer above a cell's lowest point.
    pub band: f64,
    /// A cell's lowest point must lie below `−0.5 + bottom` for the cell to hold ground.
    pub bottom: f64,
}

impl Default for GroundOptions {
    /// Cells of 0.02, a band of 0.02 and the bottom 0.1 of the box: on the 5 test
    /// bridges measured, 95–100 % of the points more than 3 m from the bridge and
    /// 0.3–2.1 % of the others are marked.
    fn default() -> Self {
        GroundOptions {
            cell: 0.02,
            band: 0.02,
            bottom: 0.1,
        }
    }
}

/// `true` for the points of `local` (bridge-local frame) that are ground; see the
/// module docs. Non-finite points are never ground; options that are not positive
/// and finite mark nothing.
pub fn ground_mask(local: &[[f64; 3]], opts: &GroundOptions) -> Vec<bool> {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(opts.cell) && ok(opts.band) && ok(opts.bottom)) {
        return vec![false; local.len()];
    }
    let key = |p: &[f64; 3]| -> Option<(i64, i64)> {
        p.iter().all(|x| x.is_finite()).then(|| {
            (
                (p[0] / opts.cell).floor() as i64,
                (p[1] / opts.cell).floor() as i64,
            )
        })
    };
    let keys: Vec<Option<(i64, i64)>> = local.par_iter().map(key).collect();
    let floor = -0.5 + opts.bottom;
    let ground = |z0: f64, z: f64| z0 < floor && z < z0 + opts.band;
    // the lowest point per cell: a dense grid over the cells' range when it is not
    // much larger than the points, else a map
    let (mut lo, mut hi) = ([i64::MAX; 2], [i64::MIN; 2]);
    for &(x, y) in keys.iter().flatten() {
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
    }
    let span = |k: usize| (hi[k] as i128 - lo[k] as i128 + 1).max(0);
    if span(0) * span(1) <= 4 * local.len() as i128 + 1024 {
        let nx = span(0) as usize;
        let at = |(x, y): (i64, i64)| (x - lo[0]) as usize + nx * (y - lo[1]) as usize;
        let mut lowest = vec![f64::INFINITY; nx * span(1) as usize];
        for (p, k) in local.iter().zip(&keys) {
            if let Some(k) = k {
                let z = &mut lowest[at(*k)];
                if p[2] < *z {
                    *z = p[2];
                }
            }
        }
        return local
            .par_iter()
            .zip(&keys)
            .map(|(p, k)| k.is_some_and(|k| ground(lowest[at(k)], p[2])))
            .collect();
    }
    let mut lowest: std::collections::HashMap<(i64, i64), f64> = std::collections::HashMap::new();
    for (p, k) in local.iter().zip(&keys) {
        if let Some(k) = k {
            let z = lowest.entry(*k).or_insert(p[2]);
            if p[2] < *z {
                *z = p[2];
            }
        }
    }
    local
        .iter()
        .zip(&keys)
        .map(|(p, k)| {
            k.and_then(|k| lowest.get(&k))
                .is_some_and(|&z0| ground(z0, p[2]))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat noisy ground at the box bottom, a deck above it and a pier standing
    /// on the ground: the ground goes, the deck stays whole, the pier loses only its
    /// foot.
    #[test]
    fn ground_goes_deck_and_pier_stay() {
        let mut pts = Vec::new();
        let mut kind = Vec::new();
        let n = 200;
        for i in 0..n {
            for j in 0..20 {
                let x = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
                let y = -0.1 + 0.2 * (j as f64 + 0.5) / 20.0;
                // ground with ±0.003 of noise
                let e = 0.003 * (((i * 7 + j * 13) % 11) as f64 / 5.0 - 1.0);
                pts.push([x, y, -0.495 + e]);
                kind.push(0);
                if j % 4 == 0 {
                    pts.push([x, y, 0.1]);
                    kind.push(1);
                }
            }
        }
        for k in 0..300 {
            let z = -0.49 + 0.59 * k as f64 / 300.0;
            pts.push([0.301, 0.001, z]);
            kind.push(2);
        }
        let m = ground_mask(&pts, &GroundOptions::default());
        let share = |t: i32| {
            let (mut hit, mut all) = (0, 0);
            for (g, &k) in m.iter().zip(&kind) {
                if k == t {
                    all += 1;
                    hit += usize::from(*g);
                }
            }
            hit as f64 / all as f64
        };
        assert_eq!(share(0), 1.0, "every ground point");
        assert_eq!(share(1), 0.0, "no deck point");
        // the pier's foot: its points within the band above the ground (~3 %)
        let pier = share(2);
        assert!(pier > 0.0 && pier < 0.05, "{pier}");
        // a deck alone (no ground under it) is high in the box: kept whole
        let deck: Vec<[f64; 3]> = pts
            .iter()
            .zip(&kind)
            .filter(|(_, &k)| k == 1)
            .map(|(p, _)| *p)
            .collect();
        assert!(ground_mask(&deck, &GroundOptions::default())
            .iter()
            .all(|g| !g));
        // bad options and bad points mark nothing
        let bad = GroundOptions {
            cell: 0.0,
            ..GroundOptions::default()
        };
        assert!(ground_mask(&pts, &bad).iter().all(|g| !g));
        assert_eq!(
            ground_mask(&[[f64::NAN, 0.0, -0.5]], &GroundOptions::default()),
            [false]
        );
        // two points a kilometre apart (in box heights) make the cells' range too
        // large for the dense grid: the map marks the same points
        let mut far = pts.clone();
        far.push([1e6, 1e6, -0.5]);
        far.push([f64::NAN, 0.0, -0.5]);
        let mf = ground_mask(&far, &GroundOptions::default());
        assert_eq!(mf[..pts.len()], m[..]);
        assert_eq!(mf[pts.len()..], [true, false]);
    }
}
