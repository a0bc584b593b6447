//! The sphere filter of paper §2.2.1: `P_out = { p ∈ P_in : ‖p − μ‖₂ < k σ }`.
//!
//! The paper calls `μ` and `σ` "the mean and standard deviation of `P_in`" without
//! saying which σ of a 3-vector. Here **σ is the RMS distance to the mean**,
//!
//! ```text
//! μ = (1/N) Σ pᵢ,     σ = sqrt( (1/N) Σ ‖pᵢ − μ‖² ) = sqrt(σx² + σy² + σz²),
//! ```
//!
//! i.e. the square root of the trace of the (population) covariance. The same
//! definition is used in training and at inference (the Python binding calls this
//! code). The test is strict (`<`), so a single point or two points are filtered
//! away entirely and reported as [`RoiError::Empty`].
//!
//! Sums are taken in fixed-size chunks in a fixed order, relative to the first point
//! (so UTM-sized coordinates keep their precision): the result is bit-identical for
//! any number of threads.

use crate::error::{check_points, RoiError};
use crate::Result;
use rayon::prelude::*;

/// Points per chunk of the deterministic parallel sums.
const CHUNK: usize = 1 << 15;

/// The filter sphere: centre `μ` (world metres), `σ` (metres, RMS distance to `μ`)
/// and the factor `k`; the radius is `k σ`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sphere {
    pub center: [f64; 3],
    pub sigma: f64,
    pub k: f64,
}

impl Sphere {
    /// Mean and RMS distance of `points` ((N, 3) world metres) with factor `k`.
    ///
    /// Errors: empty input, a non-finite coordinate, or `k` not finite and positive.
    pub fn fit(points: &[[f64; 3]], k: f64) -> Result<Sphere> {
        if !(k.is_finite() && k > 0.0) {
            return Err(RoiError::Invalid(format!(
                "sphere filter: k must be finite and > 0, got {k}"
            )));
        }
        if points.is_empty() {
            return Err(RoiError::Empty {
                stage: "sphere filter",
                detail: "in the input".into(),
            });
        }
        // One pass: Σ(p − o) and Σ‖p − o‖² relative to the first point `o` (inside the
        // cloud, so the cancellation in σ² = E‖p − o‖² − ‖μ − o‖² is harmless).
        let o = points[0];
        let n = points.len() as f64;
        let sums: Vec<[f64; 4]> = points
            .par_chunks(CHUNK)
            .map(|c| {
                let mut s = [0.0; 4];
                for p in c {
                    let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
                    s[0] += d[0];
                    s[1] += d[1];
                    s[2] += d[2];
                    s[3] += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                }
                s
            })
            .collect();
        let mut m = [0.0; 4];
        for s in &sums {
            for j in 0..4 {
                m[j] += s[j];
            }
        }
        if !m.iter().all(|v| v.is_finite()) {
            // Name the offending point (or fail on an overflowing cloud).
            check_points("sphere filter", points)?;
            return Err(RoiError::Invalid(format!(
                "sphere filter: coordinates too large, the sums overflow ({m:?})"
            )));
        }
        let mr = [m[0] / n, m[1] / n, m[2] / n];
        let center = [o[0] + mr[0], o[1] + mr[1], o[2] + mr[2]];
        let var = m[3] / n - (mr[0] * mr[0] + mr[1] * mr[1] + mr[2] * mr[2]);
        let sigma = var.max(0.0).sqrt();
        Ok(Sphere { center, sigma, k })
    }

    /// The radius `k σ`, metres.
    pub fn radius(&self) -> f64 {
        self.k * self.sigma
    }

    /// True when `‖p − μ‖ < k σ` (strict).
    #[inline]
    pub fn contains(&self, p: &[f64; 3]) -> bool {
        let d = [
            p[0] - self.center[0],
            p[1] - self.center[1],
            p[2] - self.center[2],
        ];
        let r = self.radius();
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < r * r
    }

    /// The points inside, in input order.
    pub fn filter(&self, points: &[[f64; 3]]) -> Vec<[f64; 3]> {
        crate::par_filter(points, |p| self.contains(p))
    }

    /// One flag per input point: inside or not.
    pub fn mask(&self, points: &[[f64; 3]]) -> Vec<bool> {
        points.par_iter().map(|p| self.contains(p)).collect()
    }
}

/// Fits the sphere to `points` ((N, 3) world metres) and keeps the points inside it,
/// in input order.
///
/// Errors: empty input, a non-finite coordinate, a bad `k`, or nothing left inside
/// the sphere (a single point, two points, all points on the sphere).
pub fn sphere_filter(points: &[[f64; 3]], k: f64) -> Result<(Sphere, Vec<[f64; 3]>)> {
    let s = Sphere::fit(points, k)?;
    let out = s.filter(points);
    if out.is_empty() {
        return Err(RoiError::Empty {
            stage: "sphere filter",
            detail: format!(
                "left inside the sphere of radius {}·{} m around {:?} (from {} input points)",
                k,
                s.sigma,
                s.center,
                points.len()
            ),
        });
    }
    Ok((s, out))
}
