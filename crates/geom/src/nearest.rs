//! Reusable nearest-neighbour indexes over a fixed point set: [`PointIndex`]
//! (kiddo's immutable KD-tree, `f64`, exact distances) and [`RadiusIndex`] (a
//! uniform grid, distances truncated at a radius), the ones the tree fit queries
//! many times. [`crate::chamfer`] builds its own trees per direction (it drops them
//! as it goes).

use crate::{GeomError, Result};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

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

/// Sets at least this large build a [`RadiusIndex`] on the thread pool.
const PARALLEL_BUILD: usize = 20_000;

/// Distances truncated at a fixed radius `r`: `min(distance to the nearest point,
/// r)`, what a truncated cost needs, from a uniform grid whose cells are at least
/// `r` wide, so a query reads only the cells its `r`-ball's box meets (at most 8
/// when the cells are wider than `2r`) and a query farther than `r` from every
/// point reads none. Each cell is sorted along x, so a row of cells is too, and a
/// query binary-searches each row and sweeps out from `q` while `dx²` is below
/// the best so far. Building is a counting sort, O(points + cells); the cells are
/// at most about four per point (wider cells when the points' box is large). The
/// value is the one [`PointIndex::nearest`] gives, truncated: the distance is
/// computed from the point in the same way.
pub struct RadiusIndex {
    radius: f64,
    /// The grid's origin (the points' lower corner) and cell width.
    lo: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    /// `points[start[c]..start[c + 1]]` lie in cell `c` (x fastest).
    start: Vec<u32>,
    points: Vec<[f64; 3]>,
}

impl std::fmt::Debug for RadiusIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "RadiusIndex({} points, radius {}, cells {:?} of {})",
            self.points.len(),
            self.radius,
            self.dims,
            self.cell
        )
    }
}

impl RadiusIndex {
    /// Indexes `points` (copied; none is allowed: every distance is then `radius`)
    /// for distances truncated at `radius`. Errors on a radius that is not finite
    /// and positive, a non-finite coordinate, or more than `u32::MAX` points.
    pub fn new(points: &[[f64; 3]], radius: f64) -> Result<RadiusIndex> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(GeomError::Invalid(format!(
                "a radius index needs a finite radius > 0, got {radius}"
            )));
        }
        if let Some(i) = points.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(GeomError::Invalid(format!(
                "point {i} is not finite: {:?}",
                points[i]
            )));
        }
        if points.len() >= u32::MAX as usize {
            return Err(GeomError::Invalid(format!(
                "a radius index holds fewer than {} points, got {}",
                u32::MAX,
                points.len()
            )));
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if points.is_empty() {
            (lo, hi) = ([0.0; 3], [0.0; 3]);
        }
        let max_cells = (4 * points.len() + 64) as f64;
        let mut cell = radius;
        let count =
            |c: f64| -> [f64; 3] { std::array::from_fn(|k| ((hi[k] - lo[k]) / c).floor() + 1.0) };
        while count(cell).iter().product::<f64>() > max_cells {
            cell *= 1.25;
        }
        let dims = count(cell).map(|n| n as usize);
        let n_cells = dims[0] * dims[1] * dims[2];
        let cell_of = |p: &[f64; 3]| -> usize {
            let c: [usize; 3] = std::array::from_fn(|k| {
                // `as` saturates below at 0 and truncates (floors) above it
                (((p[k] - lo[k]) / cell) as usize).min(dims[k] - 1)
            });
            c[0] + dims[0] * (c[1] + dims[1] * c[2])
        };
        let ids: Vec<usize> = if points.len() >= PARALLEL_BUILD {
            points.par_iter().map(cell_of).collect()
        } else {
            points.iter().map(cell_of).collect()
        };
        let mut start = vec![0u32; n_cells + 1];
        for &c in &ids {
            start[c + 1] += 1;
        }
        for c in 0..n_cells {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let mut sorted = vec![[0.0; 3]; points.len()];
        for (p, &c) in points.iter().zip(&ids) {
            sorted[next[c] as usize] = *p;
            next[c] += 1;
        }
        // x-sorted within each cell, so a row of cells is x-sorted too; large sets
        // in runs of whole cells on the thread pool
        let sort_cells = |cells: std::ops::Range<usize>, slice: &mut [[f64; 3]]| {
            let base = start[cells.start] as usize;
            for c in cells {
                let cell = &mut slice[start[c] as usize - base..start[c + 1] as usize - base];
                if cell.len() <= 12 {
                    // insertion sort: most cells hold a few points
                    for i in 1..cell.len() {
                        let mut j = i;
                        while j > 0 && cell[j - 1][0] > cell[j][0] {
                            cell.swap(j - 1, j);
                            j -= 1;
                        }
                    }
                } else {
                    cell.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]));
                }
            }
        };
        if points.len() >= PARALLEL_BUILD {
            let runs = rayon::current_num_threads() * 4;
            let mut chunks = Vec::with_capacity(runs);
            let mut rest: &mut [[f64; 3]] = &mut sorted;
            let mut c0 = 0;
            for i in 1..=runs {
                // the first cell at or after the i-th share of the points
                let c1 = if i == runs {
                    n_cells
                } else {
                    let goal = (points.len() * i / runs) as u32;
                    start.partition_point(|&s| s < goal).clamp(c0, n_cells)
                };
                let len = (start[c1] - start[c0]) as usize;
                let (head, tail) = rest.split_at_mut(len);
                chunks.push((c0..c1, head));
                rest = tail;
                c0 = c1;
            }
            chunks
                .into_par_iter()
                .for_each(|(cells, slice)| sort_cells(cells, slice));
        } else {
            sort_cells(0..n_cells, &mut sorted);
        }
        Ok(RadiusIndex {
            radius,
            lo,
            cell,
            dims,
            start,
            points: sorted,
        })
    }

    /// The truncation radius.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The number of indexed points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether no point is indexed.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// `min(distance from q to the nearest point, radius)`.
    #[inline]
    pub fn distance(&self, q: &[f64; 3]) -> f64 {
        self.distance_within(q, self.radius)
    }

    /// `min(distance from q to the nearest point, r)` for an `r` up to the radius
    /// (a larger one is taken as the radius): a smaller `r` reads fewer cells, so a
    /// caller that only needs to know whether a point comes closer than a distance
    /// it has asks with that distance.
    #[inline]
    pub fn distance_within(&self, q: &[f64; 3], r: f64) -> f64 {
        let r = r.min(self.radius);
        if r <= 0.0 {
            return r;
        }
        let mut range = [(0usize, 0usize); 3];
        for k in 0..3 {
            let a = (q[k] - r - self.lo[k]) / self.cell;
            let b = (q[k] + r - self.lo[k]) / self.cell;
            // NaN fails both tests: no cell, the radius
            if !(b >= 0.0 && a < self.dims[k] as f64) {
                return r;
            }
            // `as` saturates below at 0 and floors above it (no libm call)
            range[k] = (a as usize, (b as usize).min(self.dims[k] - 1));
        }
        let mut best = r * r;
        let mut found = false;
        // the row of q's own cell first (it most often holds the nearest point)
        let own = |k: usize| (((q[k] - self.lo[k]) / self.cell) as usize).min(self.dims[k] - 1);
        let (oy, oz) = (
            own(1).clamp(range[1].0, range[1].1),
            own(2).clamp(range[2].0, range[2].1),
        );
        let mut rows = [(oy, oz); 9];
        let mut n_rows = 1;
        for z in range[2].0..=range[2].1 {
            for y in range[1].0..=range[1].1 {
                if (y, z) != (oy, oz) && n_rows < 9 {
                    rows[n_rows] = (y, z);
                    n_rows += 1;
                }
            }
        }
        for &(y, z) in &rows[..n_rows] {
            let row = self.dims[0] * (y + self.dims[1] * z);
            let s = self.start[row + range[0].0] as usize;
            let e = self.start[row + range[0].1 + 1] as usize;
            let pts = &self.points[s..e];
            let at = pts.partition_point(|p| p[0] < q[0]);
            let mut visit = |p: &[f64; 3]| -> bool {
                let dx = p[0] - q[0];
                if dx * dx >= best {
                    return false;
                }
                let (dy, dz) = (p[1] - q[1], p[2] - q[2]);
                let d2 = dx * dx + dy * dy + dz * dz;
                if d2 < best {
                    best = d2;
                    found = true;
                }
                true
            };
            for p in &pts[at..] {
                if !visit(p) {
                    break;
                }
            }
            for p in pts[..at].iter().rev() {
                if !visit(p) {
                    break;
                }
            }
        }
        if found {
            best.sqrt().min(r)
        } else {
            r
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded stream of numbers in [0, 1) (a 64-bit LCG's high bits).
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64) / ((1u64 << 53) as f64)
        }
    }

    /// Against brute force on a pseudo-random set (with duplicates).
    #[test]
    fn nearest_matches_brute_force() {
        let mut r = uniform(12345);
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

    /// Truncated distances against brute force and against the KD-tree, for
    /// radii smaller and larger than the points' spread, with duplicates, a flat
    /// set (one extent zero), a set built on the thread pool and queries far
    /// outside the points.
    #[test]
    fn radius_index_matches_brute_force_and_the_kd_tree() {
        let mut r = uniform(987654321);
        let mut pts: Vec<[f64; 3]> = (0..2000).map(|_| [r() * 10.0, r(), r() * 0.5]).collect();
        pts.extend_from_within(0..100);
        let flat: Vec<[f64; 3]> = (0..300).map(|_| [r() * 3.0, r() * 2.0, 0.25]).collect();
        // large enough to be built on the thread pool
        let big: Vec<[f64; 3]> = (0..PARALLEL_BUILD + 5000)
            .map(|_| [r() * 20.0, r() * 2.0, r()])
            .collect();
        for set in [&pts, &flat, &big] {
            let kd = PointIndex::new(set).unwrap();
            for radius in [0.003, 0.03, 0.25, 2.0, 50.0] {
                let idx = RadiusIndex::new(set, radius).unwrap();
                assert_eq!(idx.len(), set.len());
                for i in 0..400 {
                    let q = if i % 5 == 0 {
                        set[i % set.len()]
                    } else {
                        [r() * 14.0 - 2.0, r() * 3.0 - 1.0, r() * 2.0 - 0.75]
                    };
                    let brute = set
                        .iter()
                        .map(|p| {
                            let (x, y, z) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                            (x * x + y * y + z * z).sqrt()
                        })
                        .fold(f64::INFINITY, f64::min)
                        .min(radius);
                    let got = idx.distance(&q);
                    assert_eq!(got, brute, "radius {radius}, query {q:?}");
                    assert_eq!(got, kd.nearest(&q).1.min(radius));
                    // asked within a smaller distance (or a larger one: the radius)
                    let within = radius * 2.0 * r();
                    assert_eq!(
                        idx.distance_within(&q, within),
                        kd.nearest(&q).1.min(within.min(radius)),
                        "radius {radius}, within {within}, query {q:?}"
                    );
                }
                assert_eq!(idx.distance(&[1e9, 0.0, 0.0]), radius);
                assert_eq!(idx.distance(&[f64::NAN, 0.0, 0.0]), radius);
            }
        }
        let idx = RadiusIndex::new(&pts, 0.1).unwrap();
        assert_eq!(idx.distance_within(&pts[0], 0.0), 0.0);
        assert_eq!(idx.distance_within(&pts[0], -1.0), -1.0);
        assert_eq!(idx.distance_within(&[1e9, 0.0, 0.0], f64::NAN), 0.1);
        let empty = RadiusIndex::new(&[], 0.5).unwrap();
        assert!(empty.is_empty());
        assert_eq!(empty.distance(&[0.0; 3]), 0.5);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = RadiusIndex::new(&pts, bad).unwrap_err().to_string();
            assert!(e.contains("radius"), "{e}");
        }
        let e = RadiusIndex::new(&[[0.0, f64::NAN, 0.0]], 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("point 0"), "{e}");
    }
}
