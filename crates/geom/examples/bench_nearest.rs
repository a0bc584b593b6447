//! Truncated nearest-neighbour distances, `min(d, r)`, the query the tree fit makes
//! millions of times: [`RadiusIndex`] against kiddo's KD-tree ([`PointIndex`]) as
//! an exact nearest query then truncated, and kiddo's own bounded query (nearest
//! one within `r`). One thread; build and query times separately, with the ratio
//! to the KD-tree's, and the three sums compared (they must agree).
//!
//! The points lie on bridge-like surfaces in the fit's local units (box height 1):
//! the skin of a deck 20 × 2 × 0.3 with a row of 40 posts, slightly jittered. The
//! queries are the same kind of surface displaced by up to 0.3, so some are near
//! and some farther than `r`; the sizes are the fit's (a 12,000-point cloud, a
//! 100,000-point model).
//!
//! ```text
//! cargo run --release -p bridgerecon-geom --example bench_nearest [-- --queries 400000]
//! ```

use bridgerecon_geom::{PointIndex, RadiusIndex};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::num::NonZeroUsize;
use std::time::Instant;

/// `n` points on a deck's skin and its posts, jittered by `jitter`.
fn bridge_surface(n: usize, jitter: f64, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| {
            let mut p = if rng.random_bool(0.7) {
                // deck: a box 20 x 2 x 0.3 at z in [0.7, 1.0], a point on one of its faces
                let (x, y, z) = (
                    rng.random_range(0.0..20.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(0.7..1.0),
                );
                match rng.random_range(0..4) {
                    0 => [x, y, 1.0],
                    1 => [x, y, 0.7],
                    2 => [x, -1.0, z],
                    _ => [x, 1.0, z],
                }
            } else {
                // one of 40 posts of radius 0.05 from z = 0 to 0.7
                let i = rng.random_range(0..40) as f64;
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                [
                    0.25 + 0.5 * i + 0.05 * a.cos(),
                    0.05 * a.sin(),
                    rng.random_range(0.0..0.7),
                ]
            };
            for x in &mut p {
                *x += rng.random_range(-jitter..=jitter);
            }
            p
        })
        .collect()
}

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let queries: usize = args
        .iter()
        .position(|a| a == "--queries")
        .and_then(|i| args.get(i + 1))
        .map_or(Ok(400_000), |s| s.parse())?;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let qs: Vec<[f64; 3]> = bridge_surface(queries, 0.3, &mut rng);
    println!("{queries} queries, one thread; seconds (ratio to the KD-tree's)\n");
    println!(
        "| points | r | KD build | grid build | KD nearest, min r | KD nearest within r | grid |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    for n in [12_000usize, 100_000] {
        let pts = bridge_surface(n, 0.01, &mut rng);
        for r in [0.03, 0.0625, 0.125, 0.25] {
            let t = Instant::now();
            let kd = PointIndex::new(&pts)?;
            let kd_build = secs(t);
            let t = Instant::now();
            let grid = RadiusIndex::new(&pts, r)?;
            let grid_build = secs(t);
            let raw: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&pts)?;

            let t = Instant::now();
            let a: f64 = qs.iter().map(|q| kd.nearest(q).1.min(r)).sum();
            let t_kd = secs(t);
            let one = NonZeroUsize::MIN;
            let t = Instant::now();
            let b: f64 = qs
                .iter()
                .map(|q| {
                    let hit = raw
                        .query(q)
                        .nearest_n::<SquaredEuclidean<f64>>(one)
                        .within(r * r)
                        .execute();
                    hit.first().map_or(r, |h| {
                        let p = &pts[h.item as usize];
                        let (x, y, z) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                        (x * x + y * y + z * z).sqrt().min(r)
                    })
                })
                .sum();
            let t_within = secs(t);
            let t = Instant::now();
            let c: f64 = qs.iter().map(|q| grid.distance(q)).sum();
            let t_grid = secs(t);
            let agree = |x: f64| (x - a).abs() <= 1e-9 * a.abs().max(1.0);
            if !(agree(b) && agree(c)) {
                return Err(format!("sums differ at {n} points, r {r}: {a} {b} {c}").into());
            }
            println!(
                "| {n} | {r} | {kd_build:.4} | {grid_build:.4} ({:.2}) | {t_kd:.3} | {t_within:.3} ({:.2}) | {t_grid:.3} ({:.2}) |",
                grid_build / kd_build,
                t_within / t_kd,
                t_grid / t_kd
            );
        }
    }
    Ok(())
}
