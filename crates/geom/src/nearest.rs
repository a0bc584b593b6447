//! A reusable nearest-neighbour index over a fixed point set (kiddo's immutable
//! KD-tree, `f64`): the one the tree fit queries many times against the same cloud.
//! [`crate::chamfer`] builds its own trees per direction (it drops them as it goes).

use crate::{GeomError, Result};
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// Nearest-neighbour queries against a fixed, non-empty set of points.
pub struct PointIndex {
    tree: ImmutableKdTree<f64, 3>,
    points: Vec<[f64; 3]>,
}

impl std::fmt::Debug for PointIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PointIndex({} points)", self.points.len())
    }
}

impl PointIndex {
    /// Indexes `points` (copied). Errors on an empty set or a non-finite coordinate.
    pub fn new(points: &[[f64; 3]]) -> Result<PointIndex> {
        if points.is_empty() {
            return Err(GeomError::Invalid(
                "a nearest-neighbour index needs at least one point".into(),
            ));
        }
        if let Some(i) = points.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(GeomError::Invalid(format!(
                "point {i} is not finite: {:?}",
                points[i]
            )));
        }
        let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(points)
            .map_err(|e| GeomError::Invalid(format!("KD-tree construction failed: {e:?}")))?;
        Ok(PointIndex {
            tree,
            points: points.to_vec(),
        })
    }

    /// The number of indexed points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always `false` (an index is never empty).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The indexed points, in the order given.
    pub fn points(&self) -> &[[f64; 3]] {
        &self.points
    }

    /// The index of the nearest point to `q` and its Euclidean distance (the
    /// distance recomputed from the point, exact in `f64`).
    pub fn nearest(&self, q: &[f64; 3]) -> (usize, f64) {
        let nn = self
            .tree
            .query(q)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        let i = nn.item as usize;
        let p = &self.points[i];
        let (x, y, z) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
        (i, (x * x + y * y + z * z).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against brute force on a pseudo-random set (with duplicates).
    #[test]
    fn nearest_matches_brute_force() {
        let mut s = 12345u64;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64) / ((1u64 << 53) as f64)
        };
        let mut pts: Vec<[f64; 3]> = (0..500).map(|_| [r(), r(), r() * 0.1]).collect();
        pts.extend_from_within(0..50);
        let idx = PointIndex::new(&pts).unwrap();
        assert_eq!(idx.len(), 550);
        for _ in 0..200 {
            let q = [r() * 1.2 - 0.1, r() * 1.2 - 0.1, r() * 0.3 - 0.1];
            let (_, d) = idx.nearest(&q);
            let best = pts
                .iter()
                .map(|p| {
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            assert!((d - best).abs() < 1e-12, "{d} vs {best}");
        }
        assert!(PointIndex::new(&[]).is_err());
        assert!(PointIndex::new(&[[f64::NAN, 0.0, 0.0]]).is_err());
    }
}
