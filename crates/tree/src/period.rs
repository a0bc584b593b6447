//! The repetition in a cloud along a row of copies, for the fit's period and fill
//! moves ([`crate::fit_to_points`]): a translation's step from the lag at which the
//! cloud's occupancy repeats, and where the cloud in the row's cross-section ends.

/// The cloud points in the cross-section of a row of copies: the points whose
/// position across the unit direction `u` lies within what the row's own surface
/// points span (± a margin of 0.02), in a frame `(t along u, v, w)`.
pub(crate) struct Slab {
    /// `[t, v, w]` of each point inside.
    pub(crate) pts: Vec<[f64; 3]>,
    /// The cross-section, `(v, w)`.
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Slab {
    pub(crate) fn new<'a>(
        cloud: &[[f64; 3]],
        u: [f64; 3],
        region: impl Iterator<Item = &'a [f64; 3]>,
    ) -> Option<Slab> {
        const MARGIN: f64 = 0.02;
        let e = if u[0].abs() <= u[1].abs() && u[0].abs() <= u[2].abs() {
            [1.0, 0.0, 0.0]
        } else if u[1].abs() <= u[2].abs() {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let v = cross(u, e);
        let nv = crate::node::norm(v);
        let v = [v[0] / nv, v[1] / nv, v[2] / nv];
        let w = cross(u, v);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in region {
            for (k, a) in [v, w].into_iter().enumerate() {
                let x = dot(a, *p);
                lo[k] = lo[k].min(x);
                hi[k] = hi[k].max(x);
            }
        }
        if !(lo[0].is_finite() && lo[1].is_finite()) {
            return None;
        }
        for k in 0..2 {
            lo[k] -= MARGIN;
            hi[k] += MARGIN;
        }
        let pts = cloud
            .iter()
            .map(|p| [dot(u, *p), dot(v, *p), dot(w, *p)])
            .filter(|q| (0..2).all(|k| q[k + 1] >= lo[k] && q[k + 1] <= hi[k]))
            .collect();
        Some(Slab { pts, lo, hi })
    }

    /// The 0.5 % and 99.5 % quantiles of the points' `t` (stray points aside);
    /// `None` under 50 points.
    pub(crate) fn extent(&self) -> Option<(f64, f64)> {
        if self.pts.len() < 50 {
            return None;
        }
        let mut t: Vec<f64> = self.pts.iter().map(|q| q[0]).collect();
        t.sort_unstable_by(f64::total_cmp);
        let at = |q: f64| t[((t.len() - 1) as f64 * q).round() as usize];
        Some((at(0.005), at(0.995)))
    }
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The period of the cloud along a row's direction, among the slab's points, at
/// lags from 0.2 to 5 times `step`: the lags at which the slab's occupancy (cells
/// 1/40 of `step` along the row, 0.02 across, each point marking three along) matches itself shifted, where that
/// match stands out of its surroundings by at least 0.03 (normalised), and of those
/// the shortest that stands out at least 0.6 times as much as the most prominent
/// (the fundamental, not a multiple; the most prominent as a second candidate was
/// a multiple that the coarse rounds' parsimony took, 4.5 panels on a truss deck).
/// `None` when nothing repeats.
///
/// A decoder that gets the structure of a truss deck right may miss the panel
/// length by a factor of 3, and the cost along a step is spiky (copies a little off
/// the panels cost as much as copies far off), so the step moves cannot get there.
pub(crate) fn period(slab: &Slab, step: f64) -> Option<f64> {
    const ACROSS: f64 = 0.02;
    const MIN_PROMINENCE: f64 = 0.03;
    if !(step.is_finite() && step > 0.0) || slab.pts.len() < 50 {
        return None;
    }
    let (pts, lo, hi) = (&slab.pts, slab.lo, slab.hi);
    let (t0, t1) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
            (a.min(q[0]), b.max(q[0]))
        });
    let len = t1 - t0;
    let bin = (step / 40.0).clamp(0.002, 0.02).max(len / 8192.0);
    let nt = (len / bin) as usize + 1;
    let cells = |k: usize| (((hi[k] - lo[k]) / ACROSS).ceil() as usize).clamp(1, 64);
    let (ncv, ncw) = (cells(0), cells(1));
    let words = (ncv * ncw).div_ceil(64);
    let mut occ = vec![0u64; nt * words];
    for q in pts {
        let it = (((q[0] - t0) / bin) as usize).min(nt - 1);
        let cell = |k: usize, n: usize| {
            (((q[k + 1] - lo[k]) / (hi[k] - lo[k]) * n as f64) as usize).min(n - 1)
        };
        let c = cell(0, ncv) + ncv * cell(1, ncw);
        // a point marks its cell and the two beside it along the row: points about
        // a cell apart (a regular grid, a depth map's pixels) would otherwise leave
        // every so many cells empty, a beat that repeats like a structure
        for t in it.saturating_sub(1)..=(it + 1).min(nt - 1) {
            occ[t * words + c / 64] |= 1 << (c % 64);
        }
    }
    let ones: Vec<u64> = (0..nt)
        .map(|t| {
            occ[t * words..(t + 1) * words]
                .iter()
                .map(|x| u64::from(x.count_ones()))
                .sum()
        })
        .collect();
    let lmin = ((0.2 * step / bin) as usize).max(2);
    let lmax = ((5.0 * step / bin).ceil() as usize).min(nt / 2);
    if lmax < lmin + 3 {
        return None;
    }
    // the occupancy's match with itself shifted by `l` cells (normalised)
    let matched = |l: usize| {
        let m: u64 = (0..nt - l)
            .map(|t| {
                (0..words)
                    .map(|k| {
                        u64::from((occ[t * words + k] & occ[(t + l) * words + k]).count_ones())
                    })
                    .sum::<u64>()
            })
            .sum();
        let a: u64 = ones[..nt - l].iter().sum();
        let b: u64 = ones[l..].iter().sum();
        if a == 0 || b == 0 {
            0.0
        } else {
            m as f64 / ((a as f64) * (b as f64)).sqrt()
        }
    };
    let r: Vec<f64> = (lmin..=lmax).map(matched).collect();
    // (index into r, prominence) of the local maxima
    let peaks: Vec<(usize, f64)> = (1..r.len() - 1)
        .filter(|&i| r[i] > r[i - 1] && r[i] >= r[i + 1])
        .map(|i| {
            let reach = ((i + lmin) / 4).max(2);
            let base = r[i.saturating_sub(reach)..(i + reach + 1).min(r.len())]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            (i, r[i] - base)
        })
        .filter(|&(_, p)| p >= MIN_PROMINENCE)
        .collect();
    let &(strongest, top) = peaks.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    let fundamental = peaks
        .iter()
        .find(|&&(_, p)| p >= 0.6 * top)
        .map_or(strongest, |&(i, _)| i);
    // a lag to a fraction of a cell: a parabola through its neighbours
    let vertex = |a: f64, b: f64, c: f64| {
        let den = a - 2.0 * b + c;
        if den < 0.0 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    // the period from the peak near its k-th multiple, k about a quarter of the
    // length over it (a cell's error over k periods)
    let refine = |i: usize| {
        let l = i + lmin;
        let k = (nt / (4 * l)).max(1);
        let (from, to) = (
            (k * l).saturating_sub(l / 4).max(1),
            (k * l + l / 4).min(nt - 2),
        );
        let near: Vec<(usize, f64)> = (from..=to).map(|a| (a, matched(a))).collect();
        let Some(&(m, at)) = near.iter().max_by(|a, b| a.1.total_cmp(&b.1)) else {
            return (l as f64 + vertex(r[i - 1], r[i], r[i + 1])) * bin;
        };
        let d = vertex(matched(m - 1), at, matched(m + 1));
        (m as f64 + d) * bin / k as f64
    };
    Some(refine(fundamental))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A deck's top (points every 0.01) and 31 posts standing on it every 4/30.
    fn deck_and_posts(posts: bool) -> Vec<[f64; 3]> {
        let mut pts = Vec::new();
        for i in 0..=400 {
            for j in 0..=60 {
                pts.push([
                    -2.0 + 0.01 * f64::from(i),
                    -0.3 + 0.01 * f64::from(j),
                    0.025,
                ]);
            }
        }
        if posts {
            for k in 0..31 {
                let x = -2.0 + f64::from(k) * 4.0 / 30.0;
                for i in 0..40 {
                    for a in 0..8 {
                        let t = f64::from(a) * std::f64::consts::PI / 4.0;
                        let z = 0.025 + 0.01 * f64::from(i);
                        pts.push([x + 0.01 * t.cos(), 0.25 + 0.01 * t.sin(), z]);
                    }
                }
            }
        }
        pts
    }

    /// The posts' spacing is found from a step guessed 2.8 times too long (the
    /// fundamental, not a multiple), to a thousandth; the slab is the posts'
    /// cross-section and ends where the row does; a plain deck repeats nothing.
    #[test]
    fn the_period_of_a_row_of_posts_and_the_slab_extent() {
        let x = [1.0, 0.0, 0.0];
        let row = [[0.0, 0.25, 0.1], [0.0, 0.25, 0.4]];
        let slab = Slab::new(&deck_and_posts(true), x, row.iter()).unwrap();
        // the posts' points from 0.08 up (the region's ± 0.02), not the deck's
        assert_eq!(slab.pts.len(), 34 * 8 * 31);
        let p = period(&slab, 0.37).unwrap();
        assert!((p - 4.0 / 30.0).abs() < 0.001, "{p}");
        let (t0, t1) = slab.extent().unwrap();
        assert!(
            (t0 + 2.0).abs() < 0.03 && (t1 - 2.0).abs() < 0.03,
            "{t0} {t1}"
        );
        let deck = Slab::new(&deck_and_posts(false), x, [[0.0, 0.0, 0.025]].iter()).unwrap();
        assert!(deck.pts.len() > 1000);
        assert_eq!(period(&deck, 0.37), None);
        // no region, no slab; too few points, no period
        assert!(Slab::new(&deck_and_posts(true), x, [].iter()).is_none());
        assert_eq!(
            period(
                &Slab {
                    pts: vec![[0.0; 3]; 10],
                    ..slab
                },
                0.37
            ),
            None
        );
    }
}
