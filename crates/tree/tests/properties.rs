//! Property tests: copy-count products, reflection involution, frame round trips,
//! JSON and 16-vector round trips, typed-vs-JSON validation agreement.

use std::collections::BTreeMap;

use bridgerecon_geom::{Aabb, Cuboid, Cylinder};
use bridgerecon_tree::{
    assemble, path, shape_to_local, shape_to_world, similar_copy, AssembleOptions, Irregular,
    LocalFrame, Node, Shape, SimilarParams, TreeDoc,
};
use proptest::prelude::*;

fn coord() -> impl Strategy<Value = f64> {
    -2.0..2.0f64
}
fn p3() -> impl Strategy<Value = [f64; 3]> {
    [coord(), coord(), coord()]
}
fn dir() -> impl Strategy<Value = [f64; 3]> {
    p3().prop_filter("non-zero", |d| {
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() > 0.1
    })
}
fn size() -> impl Strategy<Value = f64> {
    0.001..0.5f64
}

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        (p3(), dir(), size(), size()).prop_map(|(a, d, w, h)| Shape::Cuboid(Cuboid {
            a,
            b: [a[0] + d[0], a[1] + d[1], a[2] + d[2]],
            w,
            h
        })),
        (p3(), dir(), size()).prop_map(|(a, d, r)| Shape::Cylinder(Cylinder {
            a,
            b: [a[0] + d[0], a[1] + d[1], a[2] + d[2]],
            r
        })),
        (p3(), [size(), size(), size()], 1usize..3).prop_map(|(min, e, n)| {
            Shape::Irregular(Irregular::new(
                Aabb {
                    min,
                    max: [min[0] + e[0], min[1] + e[1], min[2] + e[2]],
                },
                [n, 1, n],
                (0..n * n).map(|i| (i % 2) as f32).collect(),
            ))
        }),
    ]
}

fn similar() -> impl Strategy<Value = SimilarParams> {
    prop_oneof![
        (1u32..5, coord(), dir()).prop_map(|(count, distance, dir)| SimilarParams::Translate1D {
            count,
            distance,
            dir
        }),
        (
            1u32..4,
            -0.3..0.3f64,
            -0.3..0.3f64,
            dir(),
            dir(),
            -0.05..0.05f64,
            -0.05..0.05f64
        )
            .prop_map(
                |(count, d1, d2, dir1, dir2, s1, s2)| SimilarParams::Translate2D {
                    count,
                    d1,
                    d2,
                    dir1,
                    dir2,
                    sag: [s1, s2],
                }
            ),
        (coord(), dir()).prop_map(|(offset, normal)| SimilarParams::Reflect { offset, normal }),
    ]
}

fn tree() -> impl Strategy<Value = Node> {
    let leaf = (shape(), prop::option::of("[a-z]{1,6}")).prop_map(|(s, f)| match f {
        Some(f) => Node::labeled(s, f),
        None => Node::shape(s),
    });
    leaf.prop_recursive(5, 24, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(l, r)| Node::split(l, r)),
            (inner, similar()).prop_map(|(c, p)| Node::similar(c, p)),
        ]
    })
}

fn frame() -> impl Strategy<Value = LocalFrame> {
    (
        -1e3..1e3f64,
        -1e3..1e3f64,
        -3.2..3.2f64,
        0.0..500.0f64,
        0.0..50.0f64,
        -50.0..50.0f64,
        0.5..200.0f64,
    )
        .prop_map(|(tx, ty, rz, dx, dy, tz, dz)| {
            LocalFrame::from_obb7([tx, ty, rz, dx, dy, tz, dz]).expect("valid")
        })
}

/// Independent reference: each leaf path with the product of the copy counts above it.
fn leaf_products(n: &Node, p: &str, mult: u64, out: &mut BTreeMap<String, u64>) {
    match n {
        Node::Split(l, r) => {
            leaf_products(l, &path::child(p, "0"), mult, out);
            leaf_products(r, &path::child(p, "1"), mult, out);
        }
        Node::Similar(c, s) => {
            let k = match s {
                SimilarParams::Translate1D { count, .. }
                | SimilarParams::Translate2D { count, .. } => u64::from(*count),
                SimilarParams::Reflect { .. } => 2,
            };
            leaf_products(c, &path::child(p, "s"), mult * k, out);
        }
        Node::Shape(_) => {
            out.insert(p.to_string(), mult);
        }
    }
}

fn shape_close(a: &Shape, b: &Shape, tol: f64) -> bool {
    let c = |x: [f64; 3], y: [f64; 3]| (0..3).all(|k| (x[k] - y[k]).abs() <= tol);
    match (a, b) {
        (Shape::Cuboid(x), Shape::Cuboid(y)) => {
            c(x.a, y.a) && c(x.b, y.b) && (x.w - y.w).abs() <= tol && (x.h - y.h).abs() <= tol
        }
        (Shape::Cylinder(x), Shape::Cylinder(y)) => {
            c(x.a, y.a) && c(x.b, y.b) && (x.r - y.r).abs() <= tol
        }
        (Shape::Irregular(x), Shape::Irregular(y)) => {
            x.bbox == y.bbox
                && x.occupancy == y.occupancy
                && (0..3).all(|r| c(x.placement.linear[r], y.placement.linear[r]))
                && c(x.placement.translation, y.placement.translation)
        }
        _ => false,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn components_are_the_product_of_copy_counts(t in tree()) {
        let comps = assemble(&t, &LocalFrame::IDENTITY, &AssembleOptions::exact()).expect("assembles");
        let mut want = BTreeMap::new();
        leaf_products(&t, path::ROOT, 1, &mut want);
        prop_assert_eq!(comps.len() as u64, want.values().sum::<u64>());
        prop_assert_eq!(comps.len() as u64, bridgerecon_tree::component_count(&t));
        prop_assert_eq!(t.stats().components, comps.len() as u64);
        let mut got: BTreeMap<String, u64> = BTreeMap::new();
        for c in &comps {
            *got.entry(c.path.clone()).or_default() += 1;
        }
        prop_assert_eq!(&got, &want);
        // Every (path, copy) pair is unique, ids are 0..n.
        let mut names: Vec<String> = comps.iter().map(|c| c.name()).collect();
        names.sort();
        names.dedup();
        prop_assert_eq!(names.len(), comps.len());
        for (i, c) in comps.iter().enumerate() {
            prop_assert_eq!(c.id, i);
        }
    }

    #[test]
    fn assembly_is_deterministic_and_merging_keeps_counts(t in tree(), f in frame()) {
        let a = assemble(&t, &f, &AssembleOptions::default()).expect("assembles");
        let b = assemble(&t, &f, &AssembleOptions::default()).expect("assembles");
        prop_assert_eq!(&a, &b);
        let e = assemble(&t, &f, &AssembleOptions::exact()).expect("assembles");
        prop_assert_eq!(a.len(), e.len());
    }

    #[test]
    fn reflecting_twice_is_the_identity(s in shape(), offset in coord(), normal in dir()) {
        let r = SimilarParams::Reflect { offset, normal };
        let twice = similar_copy(&similar_copy(&s, &r, 1), &r, 1);
        prop_assert!(shape_close(&twice, &s, 1e-9), "{:?} vs {:?}", twice, s);
        // At tree level, copy [1, 1] of a doubly reflected leaf is the leaf.
        let t = Node::similar(Node::similar(Node::shape(s.clone()), r), r);
        let comps = assemble(&t, &LocalFrame::IDENTITY, &AssembleOptions::exact()).expect("assembles");
        prop_assert_eq!(comps.len(), 4);
        prop_assert_eq!(&comps[3].copy, &vec![1, 1]);
        prop_assert!(shape_close(&comps[3].local, &s, 1e-9));
    }

    #[test]
    fn local_world_local_is_the_identity(p in p3(), s in shape(), f in frame()) {
        let w = f.to_world(p);
        let back = f.to_local(w);
        prop_assert!((0..3).all(|k| (back[k] - p[k]).abs() < 1e-9), "{:?} vs {:?}", back, p);
        let aw = f.to_world_affine().apply(p);
        prop_assert!((0..3).all(|k| (aw[k] - w[k]).abs() < 1e-6));
        let s2 = shape_to_local(&shape_to_world(&s, &f), &f);
        prop_assert!(shape_close(&s2, &s, 1e-9), "{:?} vs {:?}", s2, s);
    }

    #[test]
    fn json_round_trip_is_exact(t in tree(), f in prop::option::of(frame())) {
        let doc = TreeDoc { root: t, obb: f };
        let s = doc.to_json_string();
        let back = TreeDoc::from_json_str(&s).expect("parses");
        prop_assert_eq!(&back, &doc);
    }

    #[test]
    fn vec16_round_trip_is_exact(p in similar()) {
        let v = p.to_vec16();
        prop_assert_eq!(v.iter().take(3).sum::<f64>(), 1.0);
        prop_assert_eq!(SimilarParams::from_vec16(&v).expect("valid"), p);
    }

    #[test]
    fn translate2d_with_equal_moves_is_translate1d(s in shape(), d in coord(), dv in dir(), count in 1u32..5) {
        let t1 = SimilarParams::Translate1D { count, distance: d, dir: dv };
        let t2 = SimilarParams::Translate2D { count, d1: d, d2: d, dir1: dv, dir2: dv, sag: [0.0, 0.0] };
        for i in 0..count {
            prop_assert!(shape_close(&similar_copy(&s, &t1, i), &similar_copy(&s, &t2, i), 1e-9));
        }
    }
}

#[test]
fn vec16_layout_matches_design() {
    let t1 = SimilarParams::Translate1D {
        count: 5,
        distance: 0.25,
        dir: [1.0, 0.0, 0.0],
    };
    let mut want = [0.0; 16];
    want[0] = 1.0;
    want[3..8].copy_from_slice(&[5.0, 0.25, 1.0, 0.0, 0.0]);
    assert_eq!(t1.to_vec16(), want);
    let t2 = SimilarParams::Translate2D {
        count: 3,
        d1: 0.1,
        d2: 0.2,
        dir1: [0.0, 0.0, 1.0],
        dir2: [1.0, 0.0, 0.0],
        sag: [0.0, 0.0],
    };
    let v = t2.to_vec16();
    assert_eq!(&v[..3], &[0.0, 1.0, 0.0]);
    assert_eq!(&v[3..12], &[3.0, 0.1, 0.2, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]);
    assert!(v[12..].iter().all(|&x| x == 0.0));
    let r = SimilarParams::Reflect {
        offset: -0.5,
        normal: [0.0, 1.0, 0.0],
    };
    let v = r.to_vec16();
    assert_eq!(&v[..7], &[0.0, 0.0, 1.0, -0.5, 0.0, 1.0, 0.0]);
    assert!(v[7..].iter().all(|&x| x == 0.0));
    // Decoder output: arg-max type, rounded count.
    let mut noisy = t1.to_vec16();
    noisy[0] = 0.7;
    noisy[1] = 0.2;
    noisy[2] = 0.1;
    noisy[3] = 4.6;
    noisy[12] = 0.3;
    assert_eq!(SimilarParams::from_vec16(&noisy).expect("valid"), t1);
    assert!(SimilarParams::from_vec16(&[0.0; 15]).is_err());
    let mut bad = t1.to_vec16();
    bad[3] = 0.2;
    assert!(SimilarParams::from_vec16(&bad)
        .expect_err("count 0")
        .to_string()
        .contains("copy count"));
    bad = t1.to_vec16();
    bad[5] = 0.0;
    assert!(SimilarParams::from_vec16(&bad)
        .expect_err("zero dir")
        .to_string()
        .contains("non-zero direction"));
}

#[test]
fn typed_validation_names_tree_paths() {
    let good = Node::shape(Cuboid {
        a: [0.0; 3],
        b: [1.0, 0.0, 0.0],
        w: 0.1,
        h: 0.1,
    });
    let bad = Node::shape(Cylinder {
        a: [0.0; 3],
        b: [1.0, 0.0, 0.0],
        r: f64::NAN,
    });
    let t = Node::split(
        good.clone(),
        Node::similar(
            Node::split(good, bad),
            SimilarParams::Reflect {
                offset: 0.0,
                normal: [0.0, 0.0, 1.0],
            },
        ),
    );
    let e = t.validate().expect_err("NaN radius");
    assert_eq!(e.path(), "/1/s/1");
    assert!(
        e.to_string()
            .contains("r must be a finite size > 0, got NaN"),
        "{e}"
    );
    let e = assemble(&t, &LocalFrame::IDENTITY, &AssembleOptions::default()).expect_err("invalid");
    assert_eq!(e.path(), "/1/s/1");
}

#[test]
fn too_many_components_is_an_error_not_an_allocation() {
    let leaf = Node::shape(Cuboid {
        a: [0.0; 3],
        b: [1.0, 0.0, 0.0],
        w: 0.1,
        h: 0.1,
    });
    let t = |c| SimilarParams::Translate1D {
        count: c,
        distance: 1.0,
        dir: [1.0, 0.0, 0.0],
    };
    let huge = Node::similar(
        Node::similar(Node::similar(leaf, t(10_000)), t(10_000)),
        t(10_000),
    );
    assert_eq!(bridgerecon_tree::component_count(&huge), 1_000_000_000_000);
    let e =
        assemble(&huge, &LocalFrame::IDENTITY, &AssembleOptions::default()).expect_err("too big");
    assert!(e.to_string().contains("more than the limit"), "{e}");
}

#[test]
fn degenerate_translate2d_copy_is_reported() {
    // The second endpoint moves onto the first at copy 1.
    let t = Node::similar(
        Node::shape(Cylinder {
            a: [0.0; 3],
            b: [1.0, 0.0, 0.0],
            r: 0.1,
        }),
        SimilarParams::Translate2D {
            count: 3,
            d1: 0.0,
            d2: 1.0,
            dir1: [1.0, 0.0, 0.0],
            dir2: [-1.0, 0.0, 0.0],
            sag: [0.0, 0.0],
        },
    );
    let e = assemble(&t, &LocalFrame::IDENTITY, &AssembleOptions::exact()).expect_err("degenerate");
    assert_eq!(e.path(), "/s");
    assert!(
        e.to_string().contains("copy 1 of the similar node at /"),
        "{e}"
    );
}

#[test]
fn irregular_translate2d_moves_the_two_corners() {
    let g = Irregular::new(
        Aabb {
            min: [0.0, 0.0, 0.0],
            max: [1.0, 2.0, 3.0],
        },
        [1, 1, 1],
        vec![1.0],
    );
    let p = SimilarParams::Translate2D {
        count: 3,
        d1: 0.5,
        d2: 1.0,
        dir1: [0.0, 0.0, 1.0],
        dir2: [1.0, 0.0, 0.0],
        sag: [0.0, 0.0],
    };
    let s = similar_copy(&Shape::Irregular(g), &p, 2);
    let (a, b) = s.endpoints();
    assert!(
        (0..3).all(|k| (a[k] - [0.0, 0.0, 1.0][k]).abs() < 1e-12),
        "{a:?}"
    );
    assert!(
        (0..3).all(|k| (b[k] - [3.0, 2.0, 3.0][k]).abs() < 1e-12),
        "{b:?}"
    );
}

#[test]
fn translate2d_sag_rises_quadratically_and_round_trips() {
    // hangers on a parabola z = c·x² over stations x = i·p: the top endpoint of copy
    // i sits at c·(i·p)², i.e. a linear move (p, 0, 0)·i plus i²·(c·p²) along z
    let (p, c) = (0.1, 0.5);
    let hanger = Shape::Cylinder(Cylinder {
        a: [0.0, 0.2, 0.0],
        b: [0.0, 0.2, -0.3],
        r: 0.002,
    });
    let sim = SimilarParams::Translate2D {
        count: 6,
        d1: p,
        d2: p,
        dir1: [1.0, 0.0, 0.0],
        dir2: [1.0, 0.0, 0.0],
        sag: [c * p * p, 0.0],
    };
    for i in 0..6u32 {
        let x = f64::from(i) * p;
        let (a, b) = similar_copy(&hanger, &sim, i).endpoints();
        let want_a = [x, 0.2, c * x * x];
        let want_b = [x, 0.2, -0.3];
        assert!(
            (0..3).all(|k| (a[k] - want_a[k]).abs() < 1e-12),
            "{i}: {a:?}"
        );
        assert!(
            (0..3).all(|k| (b[k] - want_b[k]).abs() < 1e-12),
            "{i}: {b:?}"
        );
    }
    let v = sim.to_vec16();
    assert_eq!(&v[12..14], &[c * p * p, 0.0]);
    assert_eq!(v[14], 0.0);
    assert_eq!(SimilarParams::from_vec16(&v).expect("valid"), sim);
    let doc = TreeDoc::new(Node::similar(Node::shape(hanger.clone()), sim));
    let s = doc.to_json_string();
    assert!(s.contains("\"sag\""), "{s}");
    assert_eq!(TreeDoc::from_json_str(&s).expect("parses"), doc);
    // a translate-2D without sag is written without the key and reads back as [0, 0]
    let plain = SimilarParams::Translate2D {
        count: 6,
        d1: p,
        d2: p,
        dir1: [1.0, 0.0, 0.0],
        dir2: [1.0, 0.0, 0.0],
        sag: [0.0, 0.0],
    };
    let s = TreeDoc::new(Node::similar(
        Node::shape(Shape::Cylinder(Cylinder {
            a: [0.0; 3],
            b: [1.0, 0.0, 0.0],
            r: 0.1,
        })),
        plain,
    ))
    .to_json_string();
    assert!(!s.contains("sag"), "{s}");
    let bad = s.replace("\"d1\"", "\"sag\":[1],\"d1\"");
    assert_ne!(bad, s);
    let e = TreeDoc::from_json_str(&bad).expect_err("short sag");
    assert!(e.to_string().contains("sag"), "{e}");
}

#[test]
fn a_box_reads_from_an_object_or_an_array() {
    let o = r#"{"tx": 1, "ty": 2, "rz": 0.5, "dx": 40, "dy": 8, "tz": 3, "dz": 4}"#;
    let a = "[1, 2, 0.5, 40, 8, 3, 4]";
    let fo = LocalFrame::from_json_str(o).expect("object");
    assert_eq!(fo.to_obb7(), [1.0, 2.0, 0.5, 40.0, 8.0, 3.0, 4.0]);
    assert_eq!(LocalFrame::from_json_str(a).expect("array"), fo);
    let e = LocalFrame::from_json_str("[1, 2, 0.5, 40, 8, 3]").expect_err("6 numbers");
    assert!(e.to_string().contains("expected"), "{e}");
    let e = LocalFrame::from_json_str(r#"{"tx": 1}"#).expect_err("missing keys");
    assert!(e.to_string().contains("ty"), "{e}");
    assert!(LocalFrame::from_json_str("[1, 2, 0.5, 40, 8, 3, 0]").is_err()); // dz = 0
}
