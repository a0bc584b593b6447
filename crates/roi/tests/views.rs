//! Sphere filter and the bird / front views: definitions, exact pixel mapping,
//! determinism, errors.

mod common;

use bridgerecon_roi::{
    bird_view, front_view, sphere_filter, Obb2, RasterOptions, RoiError, Sphere, ViewMap,
};
use common::*;
use proptest::prelude::*;

#[test]
fn sphere_is_mean_and_rms_distance() {
    let pts = uniform([-3.0, 10.0, 100.0], [5.0, 14.0, 101.0], 10_001, 1);
    let (s, kept) = sphere_filter(&pts, 1.0).expect("filter");
    // Brute force, two-pass, straightforward.
    let n = pts.len() as f64;
    let mut m = [0.0; 3];
    for p in &pts {
        for k in 0..3 {
            m[k] += p[k] / n;
        }
    }
    let var: f64 = pts
        .iter()
        .map(|p| (0..3).map(|k| (p[k] - m[k]).powi(2)).sum::<f64>())
        .sum::<f64>()
        / n;
    for (c, mk) in s.center.iter().zip(&m) {
        assert!((c - mk).abs() < 1e-9);
    }
    assert!((s.sigma - var.sqrt()).abs() < 1e-9);
    let brute: Vec<[f64; 3]> = pts
        .iter()
        .filter(|p| (0..3).map(|k| (p[k] - m[k]).powi(2)).sum::<f64>().sqrt() < var.sqrt())
        .copied()
        .collect();
    assert_eq!(kept, brute);
    assert_eq!(s.mask(&pts).iter().filter(|&&b| b).count(), kept.len());
}

#[test]
fn sphere_filter_errors() {
    assert!(matches!(
        sphere_filter(&[], 1.0),
        Err(RoiError::Empty { .. })
    ));
    // One point: σ = 0 and the strict test keeps nothing.
    let e = sphere_filter(&[[1.0, 2.0, 3.0]], 1.0).expect_err("single");
    assert!(
        e.to_string().contains("no points left inside the sphere"),
        "{e}"
    );
    let mut pts = uniform([0.0; 3], [1.0; 3], 50, 1);
    pts[7][2] = f64::INFINITY;
    assert!(matches!(
        sphere_filter(&pts, 1.0),
        Err(RoiError::NonFinite { index: 7, .. })
    ));
    assert!(matches!(
        sphere_filter(&pts, 0.0),
        Err(RoiError::Invalid(_))
    ));
}

#[test]
fn sphere_is_precise_at_utm_offsets() {
    let base = uniform([-1.0; 3], [1.0; 3], 5000, 4);
    let off = [512_000.0, 5_300_000.0, 250.0];
    let moved: Vec<[f64; 3]> = base
        .iter()
        .map(|p| [p[0] + off[0], p[1] + off[1], p[2] + off[2]])
        .collect();
    let a = Sphere::fit(&base, 1.0).expect("fit");
    let b = Sphere::fit(&moved, 1.0).expect("fit");
    assert!(
        (a.sigma - b.sigma).abs() < 1e-9,
        "{} vs {}",
        a.sigma,
        b.sigma
    );
}

#[test]
fn bird_view_pixel_mapping_is_exact() {
    let map = ViewMap::fit([10.0, 30.0], [-5.0, 5.0], 200, 100, 0.0).expect("map");
    assert_eq!(map.pixel_size, 0.1);
    assert_eq!(map.origin, [10.0, 5.0]);
    // Pixel centres round-trip; the top-left pixel is (x, y) = (10.05, 4.95).
    let c = map.to_plane(0.5, 0.5);
    assert!((c[0] - 10.05).abs() < 1e-12 && (c[1] - 4.95).abs() < 1e-12);
    let uv = map.to_pixel(c[0], c[1]);
    assert!((uv[0] - 0.5).abs() < 1e-12 && (uv[1] - 0.5).abs() < 1e-12);
    assert_eq!(map.index_of(10.05, 4.95), Some(0));
    assert_eq!(map.index_of(29.95, -4.95), Some(199 + 99 * 200));
    assert_eq!(map.index_of(30.05, 0.0), None);
    // Points placed at pixel centres land in those pixels.
    let pts: Vec<[f64; 3]> = (0..50)
        .map(|i| {
            let (col, row) = (i * 3 + 1, i * 2);
            let p = map.to_plane(col as f64 + 0.5, row as f64 + 0.5);
            [p[0], p[1], i as f64]
        })
        .collect();
    let v = bird_view(
        &pts,
        None,
        &RasterOptions {
            width: 64,
            height: 64,
            height_channel: true,
            ..Default::default()
        },
    )
    .expect("view");
    assert_eq!(v.points_in_image, 50);
    let total: f32 = v.density.iter().sum();
    assert_eq!(total, 50.0); // one point per pixel, max 1
    let h = v.height.as_ref().expect("height");
    assert!(h.iter().all(|&x| (0.0..=1.0).contains(&x)));
    assert!(h.contains(&1.0) && v.density.iter().all(|&d| d == 0.0 || d == 1.0));
}

#[test]
fn bird_view_over_the_sphere_square() {
    let pts = uniform([0.0, 0.0, 0.0], [100.0, 40.0, 10.0], 50_000, 5);
    let (s, kept) = sphere_filter(&pts, 1.0).expect("filter");
    let opts = RasterOptions {
        width: 256,
        height: 256,
        height_channel: true,
        log_density: true,
    };
    let v = bird_view(&kept, Some(&s), &opts).expect("view");
    let r = s.radius();
    assert!((v.map.pixel_size - 2.0 * r / 256.0).abs() < 1e-12);
    assert_eq!(v.points_in_image, kept.len());
    let mx = v.density.iter().copied().fold(0.0f32, f32::max);
    assert_eq!(mx, 1.0);
    assert!(v.density.iter().all(|&d| (0.0..=1.0).contains(&d)));
}

#[test]
fn front_view_projects_along_local_y() {
    let fp = Obb2 {
        tx: 50.0,
        ty: 20.0,
        rz: 0.6,
        dx: 80.0,
        dy: 6.0,
    };
    let b = fp.with_z(12.0, 8.0);
    let pts = box_volume(&b, 20_000, 9);
    // Points outside the footprint are ignored.
    let mut all = pts.clone();
    all.extend(uniform(
        [-500.0, -500.0, 0.0],
        [-400.0, -400.0, 1.0],
        1000,
        10,
    ));
    let opts = RasterOptions {
        width: 160,
        height: 32,
        height_channel: true,
        ..Default::default()
    };
    let v = front_view(&all, &fp, None, &opts).expect("front");
    assert_eq!(v.points_in_image, pts.len());
    // The image spans the box's x extent (with the 2 % margin) and the points' z range.
    let left = v.map.to_plane(0.0, 0.0);
    assert!((left[0] + 0.5 * fp.dx / 0.96).abs() < 1e-6, "{left:?}");
    // A point at local (x, z) = (+30, tz) goes where the map says.
    let one = vec![local_m_to_world(&b, [30.0, 1.0, 0.0])];
    let v1 = front_view(&one, &fp, Some([8.0, 16.0]), &opts).expect("front");
    let idx = v1.density.iter().position(|&d| d > 0.0).expect("a pixel");
    assert_eq!(Some(idx), v1.map.index_of(30.0, 12.0));
    // Nothing inside the footprint: a clear error.
    let far = uniform([-500.0, -500.0, 0.0], [-400.0, -400.0, 1.0], 100, 11);
    let e = front_view(&far, &fp, None, &opts).expect_err("empty");
    assert!(
        e.to_string()
            .contains("front view: no points inside the 2D box"),
        "{e}"
    );
}

#[test]
fn views_do_not_depend_on_thread_count() {
    let pts = uniform([0.0, 0.0, 0.0], [100.0, 40.0, 10.0], 300_000, 6);
    let opts = RasterOptions {
        width: 128,
        height: 128,
        height_channel: true,
        ..Default::default()
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .expect("pool");
    let a = one.install(|| {
        let (s, kept) = sphere_filter(&pts, 1.0).expect("f");
        (s, bird_view(&kept, Some(&s), &opts).expect("v"))
    });
    let b = three.install(|| {
        let (s, kept) = sphere_filter(&pts, 1.0).expect("f");
        (s, bird_view(&kept, Some(&s), &opts).expect("v"))
    });
    assert_eq!(a.0, b.0);
    assert_eq!(a.1, b.1);
}

#[test]
fn view_errors_name_the_problem() {
    let same = vec![[1.0, 2.0, 3.0]; 10];
    let e = bird_view(&same, None, &RasterOptions::default()).expect_err("degenerate");
    assert!(e.to_string().contains("single location"), "{e}");
    let pts = uniform([0.0; 3], [1.0; 3], 10, 1);
    let e = bird_view(
        &pts,
        None,
        &RasterOptions {
            width: 0,
            ..Default::default()
        },
    )
    .expect_err("size");
    assert!(matches!(e, RoiError::Invalid(_)));
    let mut nan = pts.clone();
    nan[3][0] = f64::NAN;
    assert!(matches!(
        bird_view(&nan, None, &RasterOptions::default()),
        Err(RoiError::NonFinite { index: 3, .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Density counts equal a per-point brute-force binning through the map.
    #[test]
    fn bird_density_matches_brute_binning(seed in 0u64..10_000, w in 4usize..40, h in 4usize..40) {
        let pts = uniform([-10.0, -3.0, 0.0], [10.0, 7.0, 1.0], 300, seed);
        let v = bird_view(&pts, None, &RasterOptions { width: w, height: h, ..Default::default() }).expect("view");
        let mut counts = vec![0u32; w * h];
        for p in &pts {
            let [u, vv] = v.map.to_pixel(p[0], p[1]);
            let (c, r) = (u.floor() as i64, vv.floor() as i64);
            if c >= 0 && r >= 0 && (c as usize) < w && (r as usize) < h {
                counts[r as usize * w + c as usize] += 1;
            }
        }
        let mx = *counts.iter().max().expect("max") as f32;
        prop_assert_eq!(v.points_in_image, pts.len());
        for (d, c) in v.density.iter().zip(&counts) {
            prop_assert!((d - *c as f32 / mx).abs() < 1e-6);
        }
    }

    /// Sphere filter keeps exactly the points strictly within kσ.
    #[test]
    fn sphere_filter_is_the_definition(seed in 0u64..10_000, k in 0.3..3.0f64) {
        let pts = uniform([-1.0, -2.0, -3.0], [4.0, 2.0, 0.5], 200, seed);
        match sphere_filter(&pts, k) {
            Ok((s, kept)) => {
                let r = k * s.sigma;
                let brute: Vec<[f64; 3]> = pts.iter().filter(|p| {
                    (0..3).map(|j| (p[j] - s.center[j]).powi(2)).sum::<f64>().sqrt() < r
                }).copied().collect();
                prop_assert_eq!(kept, brute);
            }
            Err(e) => { let empty = matches!(e, RoiError::Empty { .. }); prop_assert!(empty); }
        }
    }
}
