//! Masks: projection agrees with geom's cameras, bilinear splat vs a per-pixel
//! brute-force twin, mass conservation, output-size scaling, bad views.

mod common;

use bridgerecon_geom::camera::{Camera, CameraModel};
use bridgerecon_geom::colmap::Image;
use bridgerecon_roi::mask::splat_positions;
use bridgerecon_roi::{
    splat_accumulate, splat_mask, splat_masks, CameraView, EmptyViewPolicy, Obb7, RoiError,
    RoiWarning,
};
use common::*;
use proptest::prelude::*;

fn cameras() -> Vec<Camera> {
    let c = |m: CameraModel, v: &[f64]| Camera::new(1, m, 640, 480, v.to_vec()).expect("camera");
    vec![
        c(CameraModel::SimplePinhole, &[500.0, 320.0, 240.0]),
        c(CameraModel::Pinhole, &[500.0, 510.0, 320.0, 240.0]),
        c(CameraModel::SimpleRadial, &[500.0, 320.0, 240.0, -0.05]),
        c(CameraModel::Radial, &[500.0, 320.0, 240.0, -0.05, 0.01]),
        c(
            CameraModel::OpenCv,
            &[500.0, 510.0, 320.0, 240.0, -0.05, 0.01, 0.001, -0.002],
        ),
        c(
            CameraModel::OpenCvFisheye,
            &[500.0, 510.0, 320.0, 240.0, 0.02, -0.01, 0.003, -0.001],
        ),
        c(
            CameraModel::FullOpenCv,
            &[
                500.0, 510.0, 320.0, 240.0, -0.05, 0.01, 0.001, -0.002, 0.001, 0.002, -0.001,
                0.0005,
            ],
        ),
    ]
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

fn look(name: &str, center: [f64; 3], target: [f64; 3]) -> Image {
    let vertical = (center[0] - target[0]).abs() < 1e-9 && (center[1] - target[1]).abs() < 1e-9;
    let up = if vertical {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    Image::look_at(1, 1, name, center, target, up).expect("pose")
}

#[test]
fn projection_agrees_with_geom_cameras() {
    let pts = box_surface(&bridge(), 5000, 0.0, 1);
    let img = look("front", [10.0, -80.0, 25.0], [0.0, 0.0, 10.0]);
    for cam in cameras() {
        let view = CameraView::from_colmap(&img, &cam).expect("view");
        let mut seen = 0;
        for p in &pts {
            let reference = cam.cam_to_pixel(img.world_to_cam(*p));
            match (view.project(p), reference) {
                (Some(a), Some(b)) => {
                    assert!(
                        (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
                        "{:?}",
                        cam.model
                    );
                    seen += 1;
                }
                (None, Some(b)) => {
                    // Only points outside the image are dropped.
                    assert!(
                        b[0] < 0.0 || b[1] < 0.0 || b[0] >= 640.0 || b[1] >= 480.0,
                        "{:?} {b:?}",
                        cam.model
                    );
                }
                (Some(_), None) => panic!("projected a point geom does not"),
                (None, None) => {}
            }
        }
        assert!(seen > 1000, "{:?}: {seen}", cam.model);
    }
}

#[test]
fn folded_far_off_axis_points_are_not_visible() {
    // Strong barrel distortion folds rays beyond r = 1/sqrt(3|k|) back into the image.
    let cam = Camera::new(
        1,
        CameraModel::SimpleRadial,
        640,
        480,
        vec![500.0, 320.0, 240.0, -0.1],
    )
    .expect("cam");
    let view = CameraView::new("fold", cam.clone(), [1.0, 0.0, 0.0, 0.0], [0.0; 3]).expect("view");
    let p = [2.9, 0.0, 1.0]; // r = 2.9, far outside the field of view
    let px = cam.cam_to_pixel(p).expect("front");
    assert!(
        px[0] >= 0.0 && px[0] < 640.0,
        "the model folds it into the image: {px:?}"
    );
    assert_eq!(view.project(&p), None);
}

/// Per-pixel brute-force twin: pixel (c, r) receives the tent weight
/// max(0, 1 − |u − (c + ½)|) · max(0, 1 − |v − (r + ½)|) from every point.
fn splat_brute(pos: &[[f64; 2]], w: usize, h: usize) -> Vec<f64> {
    let mut out = vec![0.0; w * h];
    for r in 0..h {
        for c in 0..w {
            let mut s = 0.0;
            for q in pos {
                let a = (1.0 - (q[0] - (c as f64 + 0.5)).abs()).max(0.0);
                let b = (1.0 - (q[1] - (r as f64 + 0.5)).abs()).max(0.0);
                s += a * b;
            }
            out[r * w + c] = s;
        }
    }
    out
}

#[test]
fn splat_matches_brute_force_twin_through_a_camera() {
    let pts = box_surface(&bridge(), 3000, 0.0, 2);
    let cam = cameras()[4].clone();
    let img = look("oblique", [40.0, -70.0, 40.0], [0.0, 0.0, 10.0]);
    let view = CameraView::from_colmap(&img, &cam).expect("view");
    let (w, h) = (64, 48);
    let (acc, visible) = splat_accumulate(&pts, &view, w, h).expect("splat");
    let pos: Vec<[f64; 2]> = pts
        .iter()
        .filter_map(|p| view.project(p))
        .map(|px| [px[0] * w as f64 / 640.0, px[1] * h as f64 / 480.0])
        .collect();
    assert_eq!(visible, pos.len());
    let brute = splat_brute(&pos, w, h);
    for (a, b) in acc.iter().zip(&brute) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    let m = splat_mask(&pts, &view, w, h).expect("mask");
    let mx = brute.iter().copied().fold(0.0, f64::max);
    for (a, b) in m.data.iter().zip(&brute) {
        assert!((*a as f64 - b / mx).abs() < 1e-6);
    }
    assert_eq!(m.data.iter().copied().fold(0.0f32, f32::max), 1.0);
}

#[test]
fn splat_conserves_mass_away_from_the_border() {
    let b = bridge();
    let pts = box_volume(&b, 20_000, 3);
    // Looking straight down from high up: the whole box lies well inside the image.
    let img = look("nadir", [0.0, 0.0, 400.0], [0.0, 0.0, 0.0]);
    for cam in cameras() {
        let view = CameraView::from_colmap(&img, &cam).expect("view");
        for (w, h) in [(640, 480), (128, 96), (1000, 1000)] {
            let (acc, visible) = splat_accumulate(&pts, &view, w, h).expect("splat");
            assert_eq!(visible, pts.len(), "{:?}", cam.model);
            let total: f64 = acc.iter().sum();
            assert!(
                (total - pts.len() as f64).abs() < 1e-6,
                "{:?} {w}x{h}: {total}",
                cam.model
            );
        }
    }
}

#[test]
fn output_size_equals_scaled_intrinsics() {
    let pts = box_surface(&bridge(), 4000, 0.0, 4);
    let img = look("side", [5.0, -60.0, 15.0], [0.0, 0.0, 10.0]);
    for cam in cameras() {
        let (w, h) = (320u64, 240u64); // same factor on both axes: exact for every model
        let view = CameraView::from_colmap(&img, &cam).expect("view");
        let small = CameraView::from_colmap(&img, &cam.scaled(w, h)).expect("view");
        let (a, na) = splat_accumulate(&pts, &view, w as usize, h as usize).expect("a");
        let (b, nb) = splat_accumulate(&pts, &small, w as usize, h as usize).expect("b");
        assert!(na.abs_diff(nb) <= 2, "{:?}", cam.model); // border points may flip
        let diff: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
        assert!(diff < 2.0 * 4.0, "{:?}: {diff}", cam.model);
    }
    // Different factors on the two axes: exact for two-focal models.
    let cam = cameras()[4].clone();
    let view = CameraView::from_colmap(&img, &cam).expect("view");
    let small = CameraView::from_colmap(&img, &cam.scaled(256, 256)).expect("view");
    let p = pts
        .iter()
        .find_map(|p| view.project(p).map(|q| (p, q)))
        .expect("visible");
    let q = small.project(p.0).expect("visible");
    assert!(
        (q[0] - p.1[0] * 256.0 / 640.0).abs() < 1e-9
            && (q[1] - p.1[1] * 256.0 / 480.0).abs() < 1e-9
    );
}

#[test]
fn empty_views_are_named() {
    let pts = box_surface(&bridge(), 1000, 0.0, 5);
    let cam = cameras()[1].clone();
    let good = CameraView::from_colmap(&look("good", [0.0, -80.0, 20.0], [0.0, 0.0, 10.0]), &cam)
        .expect("v");
    // Looking away from the bridge.
    let away = CameraView::from_colmap(
        &look("DJI_0042.JPG", [0.0, -80.0, 20.0], [0.0, -200.0, 20.0]),
        &cam,
    )
    .expect("v");
    let e = splat_mask(&pts, &away, 64, 48).expect_err("empty");
    assert!(
        matches!(e, RoiError::EmptyView { .. }) && e.to_string().contains("DJI_0042.JPG"),
        "{e}"
    );
    let views = vec![good.clone(), away.clone()];
    let e = splat_masks(&pts, &views, 64, 48, EmptyViewPolicy::Error).expect_err("empty");
    assert!(e.to_string().contains("DJI_0042.JPG"), "{e}");
    let set = splat_masks(&pts, &views, 64, 48, EmptyViewPolicy::Warn).expect("warn");
    assert_eq!(
        set.warnings,
        vec![RoiWarning::EmptyView {
            view: "DJI_0042.JPG".into(),
            points: 1000
        }]
    );
    assert!(set.warnings[0].to_string().contains("DJI_0042.JPG"));
    assert!(set.masks[0].visible > 0 && set.masks[1].visible == 0);
    assert!(set.masks[1].data.iter().all(|&x| x == 0.0));
    // Bad points and sizes.
    let mut nan = pts.clone();
    nan[5][0] = f64::NAN;
    assert!(matches!(
        splat_mask(&nan, &good, 64, 48),
        Err(RoiError::NonFinite { index: 5, .. })
    ));
    assert!(matches!(
        splat_mask(&pts, &good, 0, 48),
        Err(RoiError::Invalid(_))
    ));
    assert!(matches!(
        splat_mask(&[], &good, 4, 4),
        Err(RoiError::Empty { .. })
    ));
}

#[test]
fn masks_do_not_depend_on_thread_count() {
    let pts = box_volume(&bridge(), 50_000, 6);
    let cam = cameras()[6].clone();
    let views: Vec<CameraView> = (0..5)
        .map(|i| {
            let a = i as f64 * 0.9;
            let img = look(
                &format!("v{i}"),
                [70.0 * a.cos(), 70.0 * a.sin(), 30.0],
                [0.0, 0.0, 10.0],
            );
            CameraView::from_colmap(&img, &cam).expect("view")
        })
        .collect();
    let run = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("pool")
            .install(|| splat_masks(&pts, &views, 96, 72, EmptyViewPolicy::Error).expect("masks"))
    };
    assert_eq!(run(1), run(3));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Kernel twin on random positions, and mass conservation for interior points.
    #[test]
    fn splat_kernel_matches_twin(
        pos in prop::collection::vec(prop::array::uniform2(-1.0..13.0f64), 1..40),
        w in 1usize..12,
        h in 1usize..12,
    ) {
        let (acc, n) = splat_positions(&pos, w, h);
        prop_assert_eq!(n, pos.len());
        let brute = splat_brute(&pos, w, h);
        for (a, b) in acc.iter().zip(&brute) {
            prop_assert!((a - b).abs() < 1e-9);
        }
        let interior = pos.iter().filter(|q| q[0] >= 0.5 && q[1] >= 0.5 && q[0] <= w as f64 - 0.5 && q[1] <= h as f64 - 0.5).count();
        let (acc_i, _) = splat_positions(
            &pos.iter().copied().filter(|q| q[0] >= 0.5 && q[1] >= 0.5 && q[0] <= w as f64 - 0.5 && q[1] <= h as f64 - 0.5).collect::<Vec<_>>(),
            w, h,
        );
        prop_assert!((acc_i.iter().sum::<f64>() - interior as f64).abs() < 1e-9);
    }
}

#[test]
fn fused_and_parallel_projection_paths_agree() {
    let pts = box_volume(&bridge(), 30_000, 8);
    let cam = cameras()[5].clone();
    let img = look("one", [60.0, -40.0, 30.0], [0.0, 0.0, 10.0]);
    let views = vec![CameraView::from_colmap(&img, &cam).expect("view")];
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("pool")
    };
    // 1 view on 1 thread: fused path; on 4 threads: parallel projection path.
    let fused = pool(1)
        .install(|| splat_masks(&pts, &views, 80, 60, EmptyViewPolicy::Error).expect("fused"));
    let par =
        pool(4).install(|| splat_masks(&pts, &views, 80, 60, EmptyViewPolicy::Error).expect("par"));
    assert_eq!(fused, par);
    let single = splat_mask(&pts, &views[0], 80, 60).expect("single");
    assert_eq!(single, fused.masks[0]);
}
