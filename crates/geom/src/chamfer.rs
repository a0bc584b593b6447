//! Symmetric Chamfer distance, F-score and Hausdorff at 10⁷-point scale, in one pass.
//!
//! Definitions (DESIGN.md; Euclidean, not squared):
//!
//! * `d(a, B) = min_b ‖a − b‖₂`
//! * `chamfer = mean_a d(a, B) + mean_b d(b, A)` — the headline metric, with the two
//!   directional means `accuracy = mean_a d(a, B)` (A → B) and
//!   `completeness = mean_b d(b, A)` (B → A);
//! * `chamfer_squared = mean_a d(a, B)² + mean_b d(b, A)²`;
//! * `hausdorff = max(max_a d(a, B), max_b d(b, A))`;
//! * for each threshold τ: `precision = |{a : d(a, B) ≤ τ}| / |A|`,
//!   `recall = |{b : d(b, A) ≤ τ}| / |B|`, `fscore = 2PR / (P + R)`.
//!
//! Method: one kiddo immutable KD-tree per direction (built, queried, dropped, so only
//! one tree is alive at a time), queries visited in Morton (Z-order) so consecutive
//! queries walk the same leaves, rayon over fixed-size query chunks. Sums are taken per
//! chunk and added in chunk order: the result does not depend on the thread count.
//!
//! Precision: [`Precision::F64`] builds `f64` trees — distances equal a brute-force
//! `f64` computation. [`Precision::F32`] subtracts a common origin (the centre of both
//! clouds' bounding box), builds `f32` trees, and then re-measures every chosen
//! neighbour's distance in `f64` from the original coordinates. Only the choice of
//! neighbour is made in `f32`: a different neighbour is chosen only when two
//! candidates' distances agree to within `f32` rounding of the coordinates (≈ 6·10⁻⁸ ×
//! the cloud's extent), so each distance — and the means — are within that absolute
//! amount of the exact values. `F32` is the default: it halves the tree's memory and is
//! faster.

use crate::{GeomError, Result};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::time::Instant;

/// Coordinate type of the KD-trees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F64,
}

/// Options of [`chamfer`].
#[derive(Debug, Clone, PartialEq)]
pub struct ChamferOptions {
    /// F-score thresholds τ, metres (or the clouds' units).
    pub thresholds: Vec<f64>,
    pub precision: Precision,
}

impl Default for ChamferOptions {
    fn default() -> Self {
        ChamferOptions {
            thresholds: vec![0.05, 0.1, 0.25],
            precision: Precision::F32,
        }
    }
}

/// F-score at one threshold.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FScore {
    pub tau: f64,
    pub precision: f64,
    pub recall: f64,
    pub fscore: f64,
}

/// Everything [`chamfer`] measures. Distances in the clouds' units; times in seconds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChamferReport {
    pub n_a: usize,
    pub n_b: usize,
    /// `mean_a d(a, B) + mean_b d(b, A)`.
    pub chamfer: f64,
    /// `mean_a d(a, B)`.
    pub accuracy: f64,
    /// `mean_b d(b, A)`.
    pub completeness: f64,
    /// `mean_a d(a, B)² + mean_b d(b, A)²`.
    pub chamfer_squared: f64,
    pub hausdorff: f64,
    /// `max_a d(a, B)`.
    pub max_a_to_b: f64,
    /// `max_b d(b, A)`.
    pub max_b_to_a: f64,
    pub fscores: Vec<FScore>,
    pub precision: Precision,
    pub build_seconds: f64,
    pub query_seconds: f64,
}

/// Per-direction sums.
#[derive(Debug, Clone, Default)]
struct Acc {
    sum: f64,
    sum_sq: f64,
    max: f64,
    within: Vec<u64>,
}

impl Acc {
    fn new(k: usize) -> Self {
        Acc {
            within: vec![0; k],
            ..Default::default()
        }
    }
    fn add(&mut self, d2: f64, t2: &[f64]) {
        let d = d2.sqrt();
        self.sum += d;
        self.sum_sq += d2;
        if d > self.max {
            self.max = d;
        }
        for (c, &t) in self.within.iter_mut().zip(t2) {
            if d2 <= t {
                *c += 1;
            }
        }
    }
    fn merge(&mut self, o: &Acc) {
        self.sum += o.sum;
        self.sum_sq += o.sum_sq;
        self.max = self.max.max(o.max);
        for (a, b) in self.within.iter_mut().zip(&o.within) {
            *a += b;
        }
    }
}

const CHUNK: usize = 8192;

/// Spreads the low 21 bits of `v` three apart (Morton encoding).
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f00000000ffff;
    x = (x | (x << 16)) & 0x1f0000ff0000ff;
    x = (x | (x << 8)) & 0x100f00f00f00f00f;
    x = (x | (x << 4)) & 0x10c30c30c30c30c3;
    x = (x | (x << 2)) & 0x1249249249249249;
    x
}

/// The visiting order of `pts` along a Z-order curve over `[lo, hi]`.
fn morton_order(pts: &[[f64; 3]], lo: [f64; 3], hi: [f64; 3]) -> Vec<u32> {
    let scale: Vec<f64> = (0..3)
        .map(|k| {
            let e = hi[k] - lo[k];
            if e > 0.0 {
                2_097_151.0 / e
            } else {
                0.0
            }
        })
        .collect();
    let mut keyed: Vec<(u64, u32)> = pts
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let q = |k: usize| (((p[k] - lo[k]) * scale[k]).clamp(0.0, 2_097_151.0)) as u64;
            (
                spread(q(0)) | (spread(q(1)) << 1) | (spread(q(2)) << 2),
                i as u32,
            )
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_par_iter().map(|(_, i)| i).collect()
}

fn bounds(a: &[[f64; 3]], b: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let f = |s: &[[f64; 3]]| {
        s.par_iter()
            .fold(
                || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
                |(mut lo, mut hi), p| {
                    for k in 0..3 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                    (lo, hi)
                },
            )
            .reduce(
                || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
                |(l1, h1), (l2, h2)| {
                    (
                        [0, 1, 2].map(|k| l1[k].min(l2[k])),
                        [0, 1, 2].map(|k| h1[k].max(h2[k])),
                    )
                },
            )
    };
    let (la, ha) = f(a);
    let (lb, hb) = f(b);
    (
        [0, 1, 2].map(|k| la[k].min(lb[k])),
        [0, 1, 2].map(|k| ha[k].max(hb[k])),
    )
}

fn d2(p: &[f64; 3], q: &[f64; 3]) -> f64 {
    let (x, y, z) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
    x * x + y * y + z * z
}

/// Nearest-neighbour statistics of `queries` against `targets`; returns the
/// accumulator and (build, query) seconds.
fn direction(
    queries: &[[f64; 3]],
    targets: &[[f64; 3]],
    lo: [f64; 3],
    hi: [f64; 3],
    t2: &[f64],
    precision: Precision,
) -> Result<(Acc, f64, f64)> {
    let origin = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let order = morton_order(queries, lo, hi);
    let k = t2.len();
    let t0 = Instant::now();
    macro_rules! run {
        ($ty:ty, $conv:expr) => {{
            let conv = $conv;
            let pts: Vec<[$ty; 3]> = targets.par_iter().map(|p| conv(p)).collect();
            let tree: ImmutableKdTree<$ty, 3> = ImmutableKdTree::new_from_slice_parallel(&pts)
                .map_err(|e| GeomError::Invalid(format!("KD-tree construction failed: {e:?}")))?;
            drop(pts);
            let build = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let chunks: Vec<Acc> = order
                .par_chunks(CHUNK)
                .map(|ids| {
                    let mut acc = Acc::new(k);
                    for &i in ids {
                        let q = &queries[i as usize];
                        let nn = tree
                            .query(&conv(q))
                            .nearest_one::<SquaredEuclidean<$ty>>()
                            .execute();
                        acc.add(d2(q, &targets[nn.item as usize]), t2);
                    }
                    acc
                })
                .collect();
            let mut total = Acc::new(k);
            for c in &chunks {
                total.merge(c);
            }
            Ok((total, build, t1.elapsed().as_secs_f64()))
        }};
    }
    match precision {
        Precision::F32 => run!(f32, |p: &[f64; 3]| [
            (p[0] - origin[0]) as f32,
            (p[1] - origin[1]) as f32,
            (p[2] - origin[2]) as f32
        ]),
        Precision::F64 => run!(f64, |p: &[f64; 3]| [
            p[0] - origin[0],
            p[1] - origin[1],
            p[2] - origin[2]
        ]),
    }
}

/// Symmetric Chamfer distance and friends between clouds `a` (N, 3) and `b` (M, 3).
///
/// Errors when either cloud is empty, holds a non-finite coordinate, has more than
/// 2³² − 1 points, or a threshold is negative or NaN.
///
/// ```
/// use bridgerecon_geom::chamfer::{chamfer, ChamferOptions};
/// let a = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
/// let b = [[0.0, 0.0, 0.5]];
/// let r = chamfer(&a, &b, &ChamferOptions::default()).unwrap();
/// // A→B: (0.5 + √1.25) / 2; B→A: 0.5
/// assert!((r.chamfer - ((0.5 + 1.25f64.sqrt()) / 2.0 + 0.5)).abs() < 1e-12);
/// ```
pub fn chamfer(a: &[[f64; 3]], b: &[[f64; 3]], opts: &ChamferOptions) -> Result<ChamferReport> {
    for (name, s) in [("A", a), ("B", b)] {
        if s.is_empty() {
            return Err(GeomError::Invalid(format!(
                "Chamfer: cloud {name} has no points"
            )));
        }
        if s.len() >= u32::MAX as usize {
            return Err(GeomError::Invalid(format!(
                "Chamfer: cloud {name} has {} points; at most 4294967294 are supported",
                s.len()
            )));
        }
        if let Some(i) = s
            .par_iter()
            .position_any(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(GeomError::Invalid(format!(
                "Chamfer: cloud {name} point {i} has a non-finite coordinate {:?}",
                s[i]
            )));
        }
    }
    if let Some(t) = opts.thresholds.iter().find(|t| t.is_nan() || **t < 0.0) {
        return Err(GeomError::Invalid(format!(
            "Chamfer: F-score threshold {t} must be a non-negative number"
        )));
    }
    let t2: Vec<f64> = opts.thresholds.iter().map(|t| t * t).collect();
    let (lo, hi) = bounds(a, b);
    let (ab, b1, q1) = direction(a, b, lo, hi, &t2, opts.precision)?;
    let (ba, b2, q2) = direction(b, a, lo, hi, &t2, opts.precision)?;
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let accuracy = ab.sum / na;
    let completeness = ba.sum / nb;
    let fscores = opts
        .thresholds
        .iter()
        .enumerate()
        .map(|(i, &tau)| {
            let p = ab.within[i] as f64 / na;
            let r = ba.within[i] as f64 / nb;
            FScore {
                tau,
                precision: p,
                recall: r,
                fscore: if p + r > 0.0 {
                    2.0 * p * r / (p + r)
                } else {
                    0.0
                },
            }
        })
        .collect();
    Ok(ChamferReport {
        n_a: a.len(),
        n_b: b.len(),
        chamfer: accuracy + completeness,
        accuracy,
        completeness,
        chamfer_squared: ab.sum_sq / na + ba.sum_sq / nb,
        hausdorff: ab.max.max(ba.max),
        max_a_to_b: ab.max,
        max_b_to_a: ba.max,
        fscores,
        precision: opts.precision,
        build_seconds: b1 + b2,
        query_seconds: q1 + q2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(a: &[[f64; 3]], b: &[[f64; 3]]) -> (f64, f64, f64) {
        let dir = |p: &[[f64; 3]], q: &[[f64; 3]]| {
            let d: Vec<f64> = p
                .iter()
                .map(|x| {
                    q.iter()
                        .map(|y| d2(x, y))
                        .fold(f64::INFINITY, f64::min)
                        .sqrt()
                })
                .collect();
            (
                d.iter().sum::<f64>() / d.len() as f64,
                d.iter().cloned().fold(0.0, f64::max),
            )
        };
        let (m1, x1) = dir(a, b);
        let (m2, x2) = dir(b, a);
        (m1, m2, x1.max(x2))
    }

    fn cloud(n: usize, seed: u64, offset: f64, clustered: bool) -> Vec<[f64; 3]> {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                if clustered {
                    let c = (r.random_range(0..5) as f64) * 20.0;
                    [
                        offset + c + r.random::<f64>() * 0.1,
                        offset + r.random::<f64>() * 100.0,
                        r.random::<f64>(),
                    ]
                } else {
                    [
                        offset + r.random::<f64>() * 50.0,
                        offset + r.random::<f64>() * 50.0,
                        r.random::<f64>() * 10.0,
                    ]
                }
            })
            .collect()
    }

    #[test]
    fn matches_brute_force_in_both_precisions() {
        for &(offset, clustered) in &[(0.0, false), (0.0, true), (5.0e6, false)] {
            let a = cloud(700, 1, offset, clustered);
            let b = cloud(900, 2, offset, clustered);
            let (m1, m2, h) = brute(&a, &b);
            for prec in [Precision::F64, Precision::F32] {
                let r = chamfer(
                    &a,
                    &b,
                    &ChamferOptions {
                        thresholds: vec![0.5, 2.0],
                        precision: prec,
                    },
                )
                .expect("chamfer");
                let tol = if prec == Precision::F64 { 1e-12 } else { 1e-6 };
                assert!(
                    (r.accuracy - m1).abs() <= tol * m1,
                    "{prec:?} {offset} {} {m1}",
                    r.accuracy
                );
                assert!((r.completeness - m2).abs() <= tol * m2);
                assert!((r.hausdorff - h).abs() <= tol * h);
            }
        }
    }

    #[test]
    fn fscore_counts_and_identity() {
        let a = cloud(500, 3, 0.0, false);
        let r = chamfer(&a, &a, &ChamferOptions::default()).expect("chamfer");
        assert_eq!(r.chamfer, 0.0);
        assert!(r.fscores.iter().all(|f| f.fscore == 1.0));
        let b: Vec<[f64; 3]> = a.iter().map(|p| [p[0], p[1], p[2] + 1.0]).collect();
        let r = chamfer(
            &a,
            &b,
            &ChamferOptions {
                thresholds: vec![0.5, 1.5],
                precision: Precision::F64,
            },
        )
        .expect("chamfer");
        assert!(r.accuracy <= 1.0 + 1e-12);
        assert_eq!(r.fscores[1].fscore, 1.0);
    }

    #[test]
    fn bad_input_is_an_error() {
        let a = [[0.0, 0.0, 0.0]];
        assert!(chamfer(&a, &[], &ChamferOptions::default())
            .unwrap_err()
            .to_string()
            .contains("cloud B has no points"));
        let e = chamfer(&a, &[[f64::NAN, 0.0, 0.0]], &ChamferOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("non-finite"), "{e}");
        let e = chamfer(
            &a,
            &a,
            &ChamferOptions {
                thresholds: vec![-1.0],
                precision: Precision::F32,
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("threshold"), "{e}");
    }

    #[test]
    fn morton_spread_interleaves() {
        assert_eq!(spread(0b111), 0b1001001);
        assert_eq!(spread(0x1f_ffff).count_ones(), 21);
    }

    proptest::proptest! {
        #[test]
        fn symmetric_and_nonnegative(seed in 0u64..1000, n in 1usize..60, m in 1usize..60) {
            let a = cloud(n, seed, 0.0, false);
            let b = cloud(m, seed + 1, 0.0, true);
            let o = ChamferOptions { thresholds: vec![1.0], precision: Precision::F64 };
            let r1 = chamfer(&a, &b, &o).expect("ab");
            let r2 = chamfer(&b, &a, &o).expect("ba");
            proptest::prop_assert!((r1.chamfer - r2.chamfer).abs() < 1e-9);
            proptest::prop_assert!(r1.chamfer >= 0.0 && r1.hausdorff >= r1.accuracy);
            let (m1, m2, _) = brute(&a, &b);
            proptest::prop_assert!((r1.chamfer - (m1 + m2)).abs() < 1e-9);
        }
    }
}
