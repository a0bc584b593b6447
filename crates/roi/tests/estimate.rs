//! The classical box estimate recovers known rotated, offset boxes; rotating calipers
//! agree with the brute-force edge enumeration; bad input fails clearly; the
//! estimator trait drives the pipeline.

mod common;

use bridgerecon_roi::estimate::{convex_hull, min_area_rect, rect_on_edge};
use bridgerecon_roi::{
    estimate_roi, BirdInput, BoxEstimator, ClassicalEstimator, FrontInput, Obb2, Obb7,
    RasterOptions, RoiConfig, RoiError,
};
use common::*;
use proptest::prelude::*;

fn check_recovered(est: &Obb7, gt: &Obb7, what: &str) {
    let gt = gt.canonical();
    let dyaw = yaw_diff(est.rz, gt.rz).to_degrees();
    assert!(dyaw < 1.0, "{what}: yaw off by {dyaw}° ({est:?} vs {gt:?})");
    for (name, e, g) in [
        ("dx", est.dx, gt.dx),
        ("dy", est.dy, gt.dy),
        ("dz", est.dz, gt.dz),
    ] {
        assert!((e - g).abs() < 0.01 * g, "{what}: {name} {e} vs {g}");
    }
    let dc =
        ((est.tx - gt.tx).powi(2) + (est.ty - gt.ty).powi(2) + (est.tz - gt.tz).powi(2)).sqrt();
    assert!(dc < 0.01 * gt.dy.min(gt.dz), "{what}: centre off by {dc} m");
    assert!(est.iou(&gt).expect("iou") > 0.97, "{what}: iou");
}

fn boxes() -> Vec<Obb7> {
    vec![
        Obb7 {
            tx: 12.0,
            ty: -7.0,
            rz: 0.3,
            dx: 100.0,
            dy: 10.0,
            tz: 5.0,
            dz: 6.0,
        },
        Obb7 {
            tx: -300.0,
            ty: 45.0,
            rz: -1.2,
            dx: 420.0,
            dy: 25.0,
            tz: 40.0,
            dz: 60.0,
        },
        // dy > dx: the estimate comes back canonical (dx >= dy, yaw turned by 90°).
        Obb7 {
            tx: 512_000.0,
            ty: 5_100_000.0,
            rz: 2.5,
            dx: 30.0,
            dy: 80.0,
            tz: 120.0,
            dz: 15.0,
        },
        Obb7 {
            tx: 0.5,
            ty: 0.25,
            rz: 0.0,
            dx: 50.0,
            dy: 49.0,
            tz: 0.0,
            dz: 3.0,
        },
    ]
}

#[test]
fn recovers_boxes_from_surface_samples_with_noise() {
    let est = ClassicalEstimator::default();
    for (i, b) in boxes().iter().enumerate() {
        let noise = 0.0005 * b.dy.min(b.dz);
        let pts = box_surface(b, 60_000, noise, 100 + i as u64);
        let e = est.estimate(&pts).expect("estimate");
        check_recovered(&e, b, &format!("surface box {i}"));
    }
}

#[test]
fn recovers_boxes_from_volume_samples() {
    let est = ClassicalEstimator::default();
    for (i, b) in boxes().iter().enumerate() {
        let pts = box_volume(b, 60_000, 200 + i as u64);
        let e = est.estimate(&pts).expect("estimate");
        check_recovered(&e, b, &format!("volume box {i}"));
    }
}

#[test]
fn trimming_ignores_stray_points() {
    let b = boxes()[0];
    let mut pts = box_surface(&b, 50_000, 0.0, 7);
    // A few stray points above and beside the box.
    pts.extend(uniform(
        [b.tx - 5.0, b.ty - 5.0, b.tz + 10.0],
        [b.tx + 5.0, b.ty + 5.0, b.tz + 12.0],
        20,
        8,
    ));
    let est = ClassicalEstimator {
        xy_trim: 0.0,
        z_quantiles: [0.002, 0.998],
    };
    let e = est.estimate(&pts).expect("estimate");
    assert!((e.dz - b.dz).abs() < 0.01 * b.dz, "{e:?}");
}

#[test]
fn degenerate_clouds_fail_clearly() {
    let est = ClassicalEstimator::default();
    // Collinear in (x, y): a vertical wall seen from above is a line.
    let line: Vec<[f64; 3]> = (0..100)
        .map(|i| [i as f64, 2.0 * i as f64, (i % 7) as f64])
        .collect();
    let e = est.estimate(&line).expect_err("collinear");
    assert!(
        matches!(e, RoiError::Degenerate { .. }) && e.to_string().contains("collinear"),
        "{e}"
    );
    // Planar (flat terrain): zero height.
    let flat = uniform([0.0, 0.0, 3.0], [10.0, 10.0, 3.0], 1000, 1);
    let e = est.estimate(&flat).expect_err("planar");
    assert!(e.to_string().contains("planar"), "{e}");
    // NaN.
    let mut nan = uniform([0.0; 3], [1.0; 3], 100, 2);
    nan[42][1] = f64::NAN;
    let e = est.estimate(&nan).expect_err("nan");
    assert!(matches!(e, RoiError::NonFinite { index: 42, .. }), "{e}");
    // Empty.
    assert!(matches!(est.estimate(&[]), Err(RoiError::Empty { .. })));
}

#[test]
fn calipers_on_a_known_hull() {
    // A rotated rectangle's hull: the min-area rectangle is the rectangle itself.
    let f = Obb2 {
        tx: 3.0,
        ty: -1.0,
        rz: 0.45,
        dx: 8.0,
        dy: 3.0,
    };
    let hull = convex_hull(&f.corners());
    assert_eq!(hull.len(), 4);
    let r = min_area_rect(&hull).expect("rect");
    assert!((r.area() - 24.0).abs() < 1e-9, "{r:?}");
    // Collinear input: no hull.
    assert!(convex_hull(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).len() < 3);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Rotating calipers (O(h)) equal the brute-force best over every hull edge (O(h²)).
    #[test]
    fn calipers_match_brute_force(pts in prop::collection::vec(prop::array::uniform2(-100.0..100.0f64), 3..200)) {
        let hull = convex_hull(&pts);
        prop_assume!(hull.len() >= 3);
        let fast = min_area_rect(&hull).expect("rect");
        let brute = (0..hull.len())
            .filter_map(|i| rect_on_edge(&hull, i))
            .map(|r| r.area())
            .fold(f64::INFINITY, f64::min);
        prop_assert!((fast.area() - brute).abs() <= 1e-9 * brute.max(1.0), "{} vs {}", fast.area(), brute);
        // Every input point lies in the rectangle.
        let e = fast.dir;
        let n = [-e[1], e[0]];
        for p in &pts {
            let d = [p[0] - fast.center[0], p[1] - fast.center[1]];
            prop_assert!((d[0] * e[0] + d[1] * e[1]).abs() <= 0.5 * fast.len_e + 1e-7);
            prop_assert!((d[0] * n[0] + d[1] * n[1]).abs() <= 0.5 * fast.len_n + 1e-7);
        }
    }

    /// The hull is convex, counter-clockwise, and contains every point.
    #[test]
    fn hull_contains_points(pts in prop::collection::vec(prop::array::uniform2(-10.0..10.0f64), 3..100)) {
        let hull = convex_hull(&pts);
        prop_assume!(hull.len() >= 3);
        let h = hull.len();
        for i in 0..h {
            let (a, b) = (hull[i], hull[(i + 1) % h]);
            for p in &pts {
                let c = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
                prop_assert!(c >= -1e-9);
            }
        }
    }
}

/// An estimator that returns a fixed box, to check the driver's plumbing.
struct Fixed(Obb7);

impl BoxEstimator for Fixed {
    fn footprint(&self, input: &BirdInput<'_>) -> bridgerecon_roi::Result<Obb2> {
        assert!(input.view.points_in_image == input.points.len());
        Ok(self.0.footprint())
    }
    fn height(&self, input: &FrontInput<'_>) -> bridgerecon_roi::Result<[f64; 2]> {
        assert!(input
            .points
            .iter()
            .all(|p| input.footprint.contains_xy(p[0], p[1])));
        assert!(input.view.points_in_image > 0);
        Ok([self.0.tz, self.0.dz])
    }
}

fn scene(b: &Obb7) -> Vec<[f64; 3]> {
    // A bridge box above sparse terrain.
    let mut pts = box_surface(b, 30_000, 0.01, 1);
    pts.extend(uniform(
        [-200.0, -200.0, -20.0],
        [200.0, 200.0, -15.0],
        30_000,
        2,
    ));
    pts
}

#[test]
fn driver_runs_any_estimator() {
    let b = Obb7 {
        tx: 5.0,
        ty: 3.0,
        rz: 0.4,
        dx: 120.0,
        dy: 12.0,
        tz: 10.0,
        dz: 8.0,
    };
    let pts = scene(&b);
    let cfg = RoiConfig {
        k: 2.0,
        bird: RasterOptions {
            width: 128,
            height: 128,
            ..Default::default()
        },
        front: RasterOptions {
            width: 128,
            height: 64,
            height_channel: true,
            ..Default::default()
        },
    };
    let roi = estimate_roi(&pts, &Fixed(b), &cfg).expect("roi");
    assert_eq!(roi.obb, b);
    assert!(roi.cropped.iter().all(|p| b.contains(p)));
    let expect = pts
        .iter()
        .filter(|p| roi.sphere.contains(p) && b.contains(p))
        .count();
    assert_eq!(roi.cropped.len(), expect);
    assert!(expect > 10_000, "{expect}");
    assert_eq!(roi.bird.density.len(), 128 * 128);
    assert_eq!(roi.front.height.as_ref().map(|h| h.len()), Some(128 * 64));
}

#[test]
fn driver_with_classical_estimator_on_a_clean_box() {
    let b = Obb7 {
        tx: 5.0,
        ty: 3.0,
        rz: -0.4,
        dx: 100.0,
        dy: 10.0,
        tz: 10.0,
        dz: 6.0,
    };
    let pts = box_surface(&b, 40_000, 0.0, 3);
    let cfg = RoiConfig {
        k: 3.0,
        bird: RasterOptions {
            width: 64,
            height: 64,
            ..Default::default()
        },
        front: RasterOptions {
            width: 64,
            height: 64,
            ..Default::default()
        },
    };
    let roi = estimate_roi(&pts, &ClassicalEstimator::default(), &cfg).expect("roi");
    check_recovered(&roi.obb, &b, "driver");
    // k = 1 on the bare box cuts its ends off (σ is the RMS distance): a different box.
    let cfg1 = RoiConfig { k: 1.0, ..cfg };
    let roi1 = estimate_roi(&pts, &ClassicalEstimator::default(), &cfg1).expect("roi");
    assert!(roi1.obb.dx < 0.9 * b.dx);
}
