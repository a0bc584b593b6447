//! The 7-DoF box: frames, crop (vs a brute-force twin), IoU (vs Monte Carlo and
//! closed forms), loss.

mod common;

use bridgerecon_roi::obb::{polygon_area, rect_intersection_area, wrap_half_pi};
use bridgerecon_roi::{obb_loss, Obb2, Obb7, RoiError};
use common::*;
use proptest::prelude::*;
use rand::Rng;
use std::f64::consts::PI;

fn sample_box() -> Obb7 {
    Obb7 {
        tx: 512_345.25,
        ty: 5_123_456.5,
        rz: 0.7,
        dx: 120.0,
        dy: 14.0,
        tz: 31.0,
        dz: 9.0,
    }
}

/// Brute-force inside test: the point is on the inner side of all six face planes,
/// built from the corners (independent of `to_local`).
fn inside_brute(b: &Obb7, p: &[f64; 3]) -> bool {
    let c = b.corners();
    // Bottom face corners 0..4 CCW; faces: bottom, top, four sides.
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let crs = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let dt = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let centre = b.center();
    let faces: [[usize; 3]; 6] = [
        [0, 1, 2],
        [4, 5, 6],
        [0, 1, 5],
        [1, 2, 6],
        [2, 3, 7],
        [3, 0, 4],
    ];
    faces.iter().all(|f| {
        let n = crs(sub(c[f[1]], c[f[0]]), sub(c[f[2]], c[f[0]]));
        let side_c = dt(n, sub(centre, c[f[0]]));
        let side_p = dt(n, sub(*p, c[f[0]]));
        // Same side as the centre (with a tolerance for points on the face).
        side_p * side_c.signum() >= -1e-9 * dt(n, n).sqrt()
    })
}

#[test]
fn crop_matches_brute_force_twin() {
    let b = sample_box();
    let pts = uniform(
        [b.tx - 80.0, b.ty - 80.0, b.tz - 8.0],
        [b.tx + 80.0, b.ty + 80.0, b.tz + 8.0],
        20_000,
        3,
    );
    let crop = b.crop(&pts);
    let brute: Vec<[f64; 3]> = pts
        .iter()
        .filter(|p| inside_brute(&b, p))
        .copied()
        .collect();
    assert!(crop.len() > 500, "{}", crop.len());
    assert_eq!(crop, brute);
    let flags = b.inside(&pts);
    assert_eq!(flags.iter().filter(|&&f| f).count(), crop.len());
}

#[test]
fn local_frame_conventions() {
    let b = sample_box();
    // Centre -> origin; top face -> z = 1/2; +dx/2 along the yaw direction -> x = dx/(2dz).
    let o = b.to_local(&b.center());
    assert!(o.iter().all(|v| v.abs() < 1e-9), "{o:?}");
    let (s, c) = b.rz.sin_cos();
    let end = [
        b.tx + 0.5 * b.dx * c,
        b.ty + 0.5 * b.dx * s,
        b.tz + 0.5 * b.dz,
    ];
    let q = b.to_local(&end);
    assert!((q[0] - b.dx / (2.0 * b.dz)).abs() < 1e-9);
    assert!(q[1].abs() < 1e-9 && (q[2] - 0.5).abs() < 1e-12);
    // The height is 1 in the local frame.
    let lo = b.to_local(&[b.tx, b.ty, b.tz - 0.5 * b.dz]);
    assert!((q[2] - lo[2] - 1.0).abs() < 1e-12);
}

#[test]
fn iou_closed_forms() {
    let a = Obb7 {
        tx: 0.0,
        ty: 0.0,
        rz: 0.0,
        dx: 2.0,
        dy: 2.0,
        tz: 0.0,
        dz: 2.0,
    };
    assert!((a.iou(&a).expect("iou") - 1.0).abs() < 1e-12);
    // Shifted by half a side in x: inter 1*2*2 = 4, union 8+8-4 = 12.
    let b = Obb7 { tx: 1.0, ..a };
    assert!((a.iou(&b).expect("iou") - 4.0 / 12.0).abs() < 1e-12);
    // Disjoint in z.
    let c = Obb7 { tz: 5.0, ..a };
    assert_eq!(a.iou(&c).expect("iou"), 0.0);
    // A square rotated 90° (and 180°) is itself.
    for r in [PI / 2.0, PI, -PI / 2.0] {
        let d = Obb7 { rz: r, ..a };
        assert!((a.iou(&d).expect("iou") - 1.0).abs() < 1e-12);
    }
    // A square and itself rotated 45°: the octagon, area 8(√2 − 1) for side 2.
    let e = Obb7 { rz: PI / 4.0, ..a };
    let oct = 8.0 * (2f64.sqrt() - 1.0);
    assert!((rect_intersection_area(&a.footprint(), &e.footprint()) - oct).abs() < 1e-12);
    // Swapping dx/dy with a 90° turn is the same box.
    let f = Obb7 {
        tx: 3.0,
        ty: 1.0,
        rz: 0.2,
        dx: 10.0,
        dy: 2.0,
        tz: 0.0,
        dz: 1.0,
    };
    let g = Obb7 {
        rz: 0.2 + PI / 2.0,
        dx: 2.0,
        dy: 10.0,
        ..f
    };
    assert!((f.iou(&g).expect("iou") - 1.0).abs() < 1e-12);
    let can = g.canonical();
    assert!((can.rz - 0.2).abs() < 1e-12 && can.dx == 10.0 && can.dy == 2.0);
}

#[test]
fn iou_matches_monte_carlo() {
    let a = Obb7 {
        tx: 0.0,
        ty: 0.0,
        rz: 0.3,
        dx: 6.0,
        dy: 2.0,
        tz: 0.0,
        dz: 2.0,
    };
    let b = Obb7 {
        tx: 1.0,
        ty: 0.5,
        rz: -0.6,
        dx: 5.0,
        dy: 3.0,
        tz: 0.7,
        dz: 1.5,
    };
    let mut r = rng(11);
    let n = 400_000;
    let (mut ia, mut ib, mut both) = (0usize, 0usize, 0usize);
    for _ in 0..n {
        let p = [
            -6.0 + 12.0 * r.random::<f64>(),
            -6.0 + 12.0 * r.random::<f64>(),
            -2.0 + 4.0 * r.random::<f64>(),
        ];
        let (x, y) = (inside_brute(&a, &p), inside_brute(&b, &p));
        ia += x as usize;
        ib += y as usize;
        both += (x && y) as usize;
    }
    let mc = both as f64 / (ia + ib - both) as f64;
    let exact = a.iou(&b).expect("iou");
    assert!((mc - exact).abs() < 0.01, "mc {mc} exact {exact}");
    // The sampled volumes agree with dx·dy·dz too.
    let vol = 12.0 * 12.0 * 4.0;
    assert!((ia as f64 / n as f64 * vol - a.volume()).abs() < 0.02 * a.volume());
}

#[test]
fn iou_rejects_bad_boxes() {
    let a = sample_box();
    let bad = Obb7 { dx: 0.0, ..a };
    assert!(matches!(a.iou(&bad), Err(RoiError::InvalidBox { .. })));
    let nan = Obb7 { tx: f64::NAN, ..a };
    assert!(matches!(nan.iou(&a), Err(RoiError::InvalidBox { .. })));
    assert!(Obb7::from_slice(&[1.0; 6]).is_err());
    assert!(Obb7::from_slice(&[0.0, 0.0, 0.0, 1.0, 1.0, 0.0, -1.0]).is_err());
}

#[test]
fn loss_is_relative_error() {
    let gt = [10.0, 20.0, 0.5, 100.0, 10.0, 5.0, 4.0];
    assert_eq!(obb_loss(&gt, &gt).expect("loss"), 0.0);
    let mut pred = gt;
    pred[3] = 110.0; // 10 % on dx
    pred[6] = 3.0; // -25 % on dz
    let e = obb_loss(&pred, &gt).expect("loss");
    assert!((e - (0.1f64 * 0.1 + 0.25 * 0.25).sqrt()).abs() < 1e-12);
    assert!(obb_loss(&pred[..5], &gt).is_err());
    let mut zero = gt;
    zero[0] = 0.0;
    let err = obb_loss(&pred, &zero).expect_err("zero gt");
    assert!(err.to_string().contains("parameter 0 is 0"), "{err}");
}

#[test]
fn polygon_area_signs() {
    let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    assert_eq!(polygon_area(&sq), 1.0);
    let mut rev = sq;
    rev.reverse();
    assert_eq!(polygon_area(&rev), -1.0);
}

fn arb_box() -> impl Strategy<Value = Obb7> {
    (
        -50.0..50.0f64,
        -50.0..50.0f64,
        -4.0..4.0f64,
        0.5..40.0f64,
        0.5..40.0f64,
        -10.0..10.0f64,
        0.5..20.0f64,
    )
        .prop_map(|(tx, ty, rz, dx, dy, tz, dz)| Obb7 {
            tx,
            ty,
            rz,
            dx,
            dy,
            tz,
            dz,
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn local_world_round_trip(b in arb_box(), p in prop::array::uniform3(-100.0..100.0f64)) {
        let q = b.to_local(&p);
        let back = b.to_world(&q);
        for k in 0..3 {
            prop_assert!((back[k] - p[k]).abs() < 1e-9);
        }
        // Inside in the world iff inside the scaled box in the local frame.
        let inside_local = q[0].abs() <= b.dx / (2.0 * b.dz) + 1e-12
            && q[1].abs() <= b.dy / (2.0 * b.dz) + 1e-12
            && q[2].abs() <= 0.5 + 1e-12;
        if b.contains(&p) { prop_assert!(inside_local); }
    }

    #[test]
    fn iou_symmetric_bounded(a in arb_box(), b in arb_box()) {
        let ab = a.iou(&b).expect("iou");
        let ba = b.iou(&a).expect("iou");
        prop_assert!((0.0..=1.0).contains(&ab));
        prop_assert!((ab - ba).abs() < 1e-9, "{} vs {}", ab, ba);
        prop_assert!((a.iou(&a).expect("iou") - 1.0).abs() < 1e-9);
        // Canonical form is the same box.
        prop_assert!((a.iou(&a.canonical()).expect("iou") - 1.0).abs() < 1e-9);
        let c = a.canonical();
        prop_assert!(c.dx >= c.dy && c.rz > -PI / 2.0 - 1e-12 && c.rz <= PI / 2.0 + 1e-12);
    }

    #[test]
    fn intersection_area_bounded(a in arb_box(), b in arb_box()) {
        let (fa, fb) = (a.footprint(), b.footprint());
        let i = rect_intersection_area(&fa, &fb);
        prop_assert!(i >= 0.0);
        prop_assert!(i <= (fa.dx * fa.dy).min(fb.dx * fb.dy) * (1.0 + 1e-9) + 1e-9);
    }

    #[test]
    fn wrap_is_a_half_turn_class(a in -20.0..20.0f64) {
        let w = wrap_half_pi(a);
        prop_assert!(w > -PI / 2.0 - 1e-12 && w <= PI / 2.0 + 1e-12);
        prop_assert!(yaw_diff(w, a) < 1e-9);
    }

    #[test]
    fn crop_equals_flags(b in arb_box(), seed in 0u64..1000) {
        let pts = uniform([-80.0, -80.0, -25.0], [80.0, 80.0, 25.0], 500, seed);
        let crop = b.crop(&pts);
        let brute: Vec<[f64; 3]> = pts.iter().filter(|p| inside_brute(&b, p)).copied().collect();
        prop_assert_eq!(crop, brute);
    }
}

#[test]
fn obb2_contains_matches_corners() {
    let f = Obb2 {
        tx: 1.0,
        ty: 2.0,
        rz: 0.4,
        dx: 4.0,
        dy: 1.0,
    };
    for c in f.corners() {
        // Corners are on the boundary (closed box), nudged outwards they leave it.
        let l = f.xy_to_local(c[0], c[1]);
        assert!((l[0].abs() - 2.0).abs() < 1e-12 && (l[1].abs() - 0.5).abs() < 1e-12);
        let out = [c[0] + (c[0] - f.tx) * 1e-6, c[1] + (c[1] - f.ty) * 1e-6];
        assert!(!f.contains_xy(out[0], out[1]));
    }
}

/// A box twice too long and too wide, shifted, around points that fill a known box
/// (with a few outliers): `tighten` comes back to the known box (the quantiles of
/// a uniform fill lie `q` of the extent inside it); the yaw is kept; its crop is a
/// subset of the loose box's.
#[test]
fn tighten_returns_to_the_points() {
    let truth = sample_box();
    let mut r = rng(11);
    let mut pts: Vec<[f64; 3]> = (0..20_000)
        .map(|_| {
            truth.to_world(&[
                r.random_range(-0.5..0.5) * truth.dx / truth.dz,
                r.random_range(-0.5..0.5) * truth.dy / truth.dz,
                r.random_range(-0.5..0.5),
            ])
        })
        .collect();
    // shifted 20 m along the box's axis
    let loose = Obb7 {
        tx: truth.tx + 20.0 * truth.rz.cos(),
        ty: truth.ty + 20.0 * truth.rz.sin(),
        dx: 2.4 * truth.dx,
        dy: 2.0 * truth.dy,
        dz: 1.6 * truth.dz,
        ..truth
    };
    // a few outliers inside the loose box
    for k in 0..20 {
        pts.push(loose.to_world(&[0.45 * loose.dx / loose.dz, 0.0, 0.02 * k as f64]));
    }
    let inside = loose.crop(&pts);
    assert_eq!(inside.len(), pts.len());
    let q = 0.005;
    let t = loose.tighten(&inside, q).expect("tightened");
    assert_eq!(t.rz, loose.rz);
    for (got, want) in [(t.dx, truth.dx), (t.dy, truth.dy), (t.dz, truth.dz)] {
        assert!(
            (got - want * (1.0 - 2.0 * q)).abs() < 0.01 * want,
            "{got} vs {want}"
        );
    }
    assert!(t.iou(&truth).expect("iou") > 0.95, "{t:?}");
    assert!(loose.iou(&truth).expect("iou") < 0.3);
    let tc = t.crop(&pts);
    assert!(tc.len() < pts.len() && tc.iter().all(|p| inside_brute(&loose, p)));
    // too few points, a bad quantile
    assert!(loose.tighten(&inside[..10], q).is_none());
    assert!(loose.tighten(&inside, 0.5).is_none());
}
