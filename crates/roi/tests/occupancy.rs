//! Occupancy masks (the network's foreground input): exact pixels on a hand-built
//! pinhole camera, output-size scaling, agreement of the one-view and many-view
//! variants, thread-count independence, a brute-force twin, empty views.

mod common;

use bridgerecon_geom::camera::{Camera, CameraModel};
use bridgerecon_geom::colmap::Image;
use bridgerecon_roi::{
    occupancy_mask, occupancy_masks, occupancy_to_bytes, CameraView, EmptyViewPolicy, Obb7,
    RoiError, RoiWarning,
};
use common::*;

/// 64 × 48 pinhole, f = 100, principal point (32, 24), identity pose: the point
/// `(x, y, z)` projects to `(100 x / z + 32, 100 y / z + 24)`.
fn pinhole() -> CameraView {
    let cam = Camera::new(
        1,
        CameraModel::SimplePinhole,
        64,
        48,
        vec![100.0, 32.0, 24.0],
    )
    .expect("camera");
    CameraView::new("pin", cam, [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0]).expect("view")
}

/// The set pixels `(column, row)` of a mask, sorted; asserts every value is 0 or 1.
fn on(data: &[f32], w: usize) -> Vec<(usize, usize)> {
    assert!(data.iter().all(|&v| v == 0.0 || v == 1.0));
    let mut p: Vec<(usize, usize)> = (0..data.len())
        .filter(|&k| data[k] == 1.0)
        .map(|k| (k % w, k / w))
        .collect();
    p.sort_unstable();
    p
}

fn sorted(mut p: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    p.sort_unstable();
    p.dedup();
    p
}

fn plus(c: i64, r: i64, w: i64, h: i64) -> Vec<(usize, usize)> {
    [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)]
        .iter()
        .map(|(dc, dr)| (c + dc, r + dr))
        .filter(|&(c, r)| c >= 0 && r >= 0 && c < w && r < h)
        .map(|(c, r)| (c as usize, r as usize))
        .collect()
}

#[test]
fn pinhole_points_mark_their_pixel_and_four_neighbours() {
    let view = pinhole();
    let pts = [
        [0.0, 0.0, 10.0],     // (32, 24)
        [0.05, 0.02, 10.0],   // (32.5, 24.2) -> same pixel
        [-3.15, -2.35, 10.0], // (0.5, 0.5): corner, neighbours clipped
        [0.3, 0.2, 10.0],     // (35, 26)
        [0.0, 0.0, -10.0],    // behind the camera
        [4.0, 0.0, 10.0],     // (72, 24): outside the image
    ];
    let m = occupancy_mask(&pts, &view, 64, 48).expect("mask");
    assert_eq!(m.visible, 4);
    assert_eq!((m.width, m.height), (64, 48));
    let mut want = plus(32, 24, 64, 48);
    want.extend(plus(0, 0, 64, 48));
    want.extend(plus(35, 26, 64, 48));
    assert_eq!(plus(0, 0, 64, 48).len(), 3);
    assert_eq!(on(&m.data, 64), sorted(want));
    assert!(m.data.iter().all(|&v| v == 0.0 || v == 1.0));
    assert_eq!(m.data.iter().filter(|&&v| v == 1.0).count(), 5 + 3 + 5);
    let b = occupancy_to_bytes(&m.data);
    assert!(b
        .iter()
        .zip(&m.data)
        .all(|(&b, &v)| f32::from(b) / 255.0 == v));

    // Half size: positions scale by 1/2 before the floor.
    let h = occupancy_mask(&pts, &view, 32, 24).expect("half");
    let mut want = plus(16, 12, 32, 24);
    want.extend(plus(0, 0, 32, 24));
    want.extend(plus(17, 13, 32, 24));
    assert_eq!(on(&h.data, 32), sorted(want));
}

fn bridge() -> Obb7 {
    Obb7 {
        tx: 0.0,
        ty: 0.0,
        rz: 0.2,
        dx: 60.0,
        dy: 8.0,
        tz: 10.0,
        dz: 6.0,
    }
}

fn ring(cam: &Camera, n: usize) -> Vec<CameraView> {
    (0..n)
        .map(|i| {
            let a = i as f64 * 0.9;
            let img = Image::look_at(
                1,
                1,
                format!("v{i}"),
                [70.0 * a.cos(), 70.0 * a.sin(), 30.0],
                [0.0, 0.0, 10.0],
                [0.0, 0.0, 1.0],
            )
            .expect("pose");
            CameraView::from_colmap(&img, cam).expect("view")
        })
        .collect()
}

fn radial() -> Camera {
    Camera::new(
        1,
        CameraModel::SimpleRadial,
        640,
        480,
        vec![500.0, 320.0, 240.0, -0.05],
    )
    .expect("camera")
}

#[test]
fn matches_brute_force_twin_single_and_many_views_any_threads() {
    let pts = box_surface(&bridge(), 4000, 0.05, 3);
    let views = ring(&radial(), 5);
    let (w, h) = (80usize, 60usize);
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("pool")
    };
    // fused (one view per task) and split (per-view parallel projection) paths
    let one = pool(1).install(|| occupancy_masks(&pts, &views, w, h, EmptyViewPolicy::Error));
    let four = pool(4).install(|| occupancy_masks(&pts, &views[..2], w, h, EmptyViewPolicy::Error));
    let one = one.expect("masks");
    let four = four.expect("masks");
    assert_eq!(one.masks[..2], four.masks[..]);
    assert!(one.warnings.is_empty());
    for (m, v) in one.masks.iter().zip(&views) {
        assert_eq!(*m, occupancy_mask(&pts, v, w, h).expect("single"));
        // brute force: every pixel within the plus of some visible point
        let (sx, sy) = (w as f64 / 640.0, h as f64 / 480.0);
        let mut twin = vec![0.0f32; w * h];
        let mut visible = 0;
        for p in &pts {
            let Some(px) = v.project(p) else { continue };
            visible += 1;
            let (c, r) = ((px[0] * sx).floor() as i64, (px[1] * sy).floor() as i64);
            for (c, r) in plus(c, r, w as i64, h as i64) {
                twin[r * w + c] = 1.0;
            }
        }
        assert!(visible > 100, "{visible}");
        assert_eq!(m.visible, visible);
        assert_eq!(on(&m.data, w), on(&twin, w));
    }
}

#[test]
fn empty_views_error_or_warn_and_bad_input() {
    let pts = box_surface(&bridge(), 1000, 0.0, 2);
    let cam = radial();
    let good = ring(&cam, 1).remove(0);
    let away = CameraView::from_colmap(
        &Image::look_at(
            1,
            1,
            "DJI_0042.JPG",
            [0.0, -80.0, 20.0],
            [0.0, -200.0, 20.0],
            [0.0, 0.0, 1.0],
        )
        .expect("pose"),
        &cam,
    )
    .expect("view");
    let e = occupancy_mask(&pts, &away, 64, 48).expect_err("empty");
    assert!(
        matches!(e, RoiError::EmptyView { .. }) && e.to_string().contains("DJI_0042.JPG"),
        "{e}"
    );
    let views = vec![good.clone(), away];
    let e = occupancy_masks(&pts, &views, 64, 48, EmptyViewPolicy::Error).expect_err("empty");
    assert!(e.to_string().contains("DJI_0042.JPG"), "{e}");
    let s = occupancy_masks(&pts, &views, 64, 48, EmptyViewPolicy::Warn).expect("warn");
    assert_eq!(
        s.warnings,
        vec![RoiWarning::EmptyView {
            view: "DJI_0042.JPG".into(),
            points: 1000
        }]
    );
    assert_eq!(s.masks[1].visible, 0);
    assert!(s.masks[1].data.iter().all(|&v| v == 0.0));
    assert_eq!(
        s.masks[0],
        occupancy_mask(&pts, &good, 64, 48).expect("good")
    );
    assert!(occupancy_mask(&pts, &good, 0, 48).is_err());
    assert!(occupancy_mask(&[], &good, 4, 4).is_err());
    assert!(occupancy_mask(&[[f64::NAN, 0.0, 0.0]], &good, 4, 4).is_err());
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// Kernel twin on random output-pixel positions (some outside, some NaN).
    #[test]
    fn occupancy_positions_match_twin(
        raw in proptest::collection::vec((-3.0f64..23.0, -3.0f64..17.0, 0u8..10), 0..40),
    ) {
        let (w, h) = (20usize, 14usize);
        let pos: Vec<[f64; 2]> = raw
            .iter()
            .map(|&(x, y, k)| if k == 0 { [f64::NAN, y] } else { [x, y] })
            .collect();
        let (occ, n) = bridgerecon_roi::mask::occupancy_positions(&pos, w, h);
        let mut twin = vec![0.0f32; w * h];
        let mut m = 0;
        for q in &pos {
            if !q[0].is_finite() {
                continue;
            }
            m += 1;
            for r in 0..h {
                for c in 0..w {
                    let (dc, dr) = (c as f64 - q[0].floor(), r as f64 - q[1].floor());
                    if dc.abs() + dr.abs() <= 1.0 {
                        twin[r * w + c] = 1.0;
                    }
                }
            }
        }
        proptest::prop_assert_eq!(n, m);
        proptest::prop_assert_eq!(on(&occ, w), on(&twin, w));
    }
}
