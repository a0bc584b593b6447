//! The hand-built truss bridge: component positions against hand-computed values.

mod common;

use bridgerecon_tree::{assemble, AssembleOptions, ComponentKind, Node, Shape, TreeDoc, TreeStats};
use common::{close, truss_bridge, truss_frame};

#[test]
fn truss_components_match_hand_computed_positions() {
    let tree = truss_bridge();
    let comps = assemble(&tree, &truss_frame(), &AssembleOptions::exact()).expect("assembles");
    // 2 planes x 4 panels x 2 members + 3 cables + 1 tower.
    assert_eq!(comps.len(), 20);
    for (i, c) in comps.iter().enumerate() {
        assert_eq!(c.id, i);
    }
    // Order: reflect copy 0 (4 panels), reflect copy 1, then cables, then the tower.
    assert_eq!(comps[0].path, "/0/s/s/0");
    assert_eq!(comps[0].copy, vec![0, 0]);
    assert_eq!(comps[1].path, "/0/s/s/1");
    assert_eq!(comps[13].copy, vec![1, 2]);
    assert_eq!(comps[13].family, "diagonal");
    assert_eq!(comps[13].kind, ComponentKind::Cylinder);
    assert_eq!(comps[13].name(), "/0/s/s/1#1.2");
    // id 13 = mirrored plane, panel 2, diagonal: a = (-1 + 2*0.5, +0.2, -0.4).
    let Shape::Cylinder(d) = &comps[13].local else {
        panic!("cylinder expected")
    };
    assert!(close(d.a, [0.0, 0.2, -0.4], 1e-12), "{:?}", d.a);
    assert!(close(d.b, [0.5, 0.2, -0.1], 1e-12), "{:?}", d.b);
    // World: R(90°)·(20 p) + (100, 50, 10); R(90°)(x, y, z) = (-y, x, z).
    let Shape::Cylinder(dw) = &comps[13].world else {
        panic!("cylinder expected")
    };
    assert!(close(dw.a, [96.0, 50.0, 2.0], 1e-9), "{:?}", dw.a);
    assert!(close(dw.b, [96.0, 60.0, 8.0], 1e-9), "{:?}", dw.b);
    assert!((dw.r - 0.2).abs() < 1e-12);
    // id 6 = original plane, panel 3, chord: a = (0.5, -0.2, -0.4), b = (1.0, -0.2, -0.4).
    let Shape::Cuboid(ch) = &comps[6].local else {
        panic!("cuboid expected")
    };
    assert!(close(ch.a, [0.5, -0.2, -0.4], 1e-12));
    assert!(close(ch.b, [1.0, -0.2, -0.4], 1e-12));
    assert_eq!((ch.w, ch.h), (0.02, 0.03));
    let Shape::Cuboid(chw) = &comps[6].world else {
        panic!("cuboid expected")
    };
    assert!(close(chw.a, [104.0, 60.0, 2.0], 1e-9), "{:?}", chw.a);
    assert!((chw.w - 0.4).abs() < 1e-12 && (chw.h - 0.6).abs() < 1e-12);
    // Cables: copy i moves a by 0.05 i z and b by 0.3 i x.
    for i in 0..3u32 {
        let c = &comps[16 + i as usize];
        assert_eq!(c.path, "/1/0/s");
        assert_eq!(c.copy, vec![i]);
        assert_eq!(c.family, "cable");
        let Shape::Cylinder(y) = &c.local else {
            panic!("cylinder expected")
        };
        let f = f64::from(i);
        assert!(close(y.a, [0.1, 0.0, 0.3 + 0.05 * f], 1e-12), "{:?}", y.a);
        assert!(close(y.b, [0.2 + 0.3 * f, 0.0, -0.3], 1e-12), "{:?}", y.b);
    }
    let Shape::Cylinder(c18) = &comps[18].world else {
        panic!("cylinder expected")
    };
    // b = (0.8, 0, -0.3) -> 20 p = (16, 0, -6) -> R -> (0, 16, -6) -> + t.
    assert!(close(c18.b, [100.0, 66.0, 4.0], 1e-9), "{:?}", c18.b);
    // The tower: placement = the world map; min corner (-0.05, -0.1, -0.5) -> (102, 49, 0).
    let t = &comps[19];
    assert_eq!((t.path.as_str(), t.copy.len()), ("/1/1", 0));
    assert_eq!(t.family, "tower");
    let Shape::Irregular(g) = &t.world else {
        panic!("irregular expected")
    };
    assert!(close(
        g.placement.apply(g.bbox.min),
        [102.0, 49.0, 0.0],
        1e-9
    ));
    assert!(close(
        g.placement.apply(g.bbox.max),
        [98.0, 51.0, 20.0],
        1e-9
    ));
}

#[test]
fn truss_statistics() {
    let s = truss_bridge().stats();
    assert_eq!(
        s,
        TreeStats {
            depth: 5,
            nodes: 10,
            splits: 3,
            similars: 3,
            translate1d: 1,
            translate2d: 1,
            reflect: 1,
            shapes: 4,
            cuboids: 1,
            cylinders: 2,
            irregulars: 1,
            components: 20,
            component_cuboids: 8,
            component_cylinders: 11,
            component_irregulars: 1,
            // 8 cuboids * 8 + 11 cylinders * 7 + tower (6 + 8 cells).
            data_size: 64 + 77 + 14,
        }
    );
}

#[test]
fn truss_json_round_trip_is_lossless() {
    let doc = TreeDoc {
        root: truss_bridge(),
        obb: Some(truss_frame()),
    };
    let s = doc.to_json_string();
    let back = TreeDoc::from_json_str(&s).expect("parses");
    assert_eq!(back, doc);
    assert_eq!(back.to_json_string(), s);
}

#[test]
fn truss_compares_equal_to_itself_and_not_to_a_pruned_tree() {
    let gt = truss_bridge();
    let c = bridgerecon_tree::compare(&gt, &gt);
    assert!(c.structure_match);
    assert_eq!(c.edit_distance, 0);
    assert_eq!(c.node_type_accuracy, 1.0);
    assert_eq!(c.mean_shape_error, Some(0.0));
    assert_eq!(c.component_count_error, 0);
    // Prediction without the reflection: the truss is one plane only.
    let Node::Split(truss, rest) = &gt else {
        panic!()
    };
    let Node::Similar(panels, _) = truss.as_ref() else {
        panic!()
    };
    let pred = Node::split(panels.as_ref().clone(), rest.as_ref().clone());
    let c = bridgerecon_tree::compare(&pred, &gt);
    assert!(!c.structure_match);
    assert_eq!(c.edit_distance, 1);
    assert_eq!(c.pred_components, 12);
    assert_eq!(c.component_count_error, -8);
    assert!((c.component_count_rel_error - 0.4).abs() < 1e-12);
    // /0 is a similar node in both trees (translate-1D vs reflect): type correct.
    // /0/s is split vs similar: wrong. Below it nothing matches; /1 ... all match.
    assert_eq!(c.matched_nodes, 2 + 5);
    assert_eq!(c.type_correct, 1 + 5);
}

#[test]
fn merging_paper_example() {
    use bridgerecon_tree::{merge_distances, SimilarParams};
    let leaf = || {
        Node::shape(bridgerecon_geom::Cuboid {
            a: [0.0; 3],
            b: [0.1, 0.0, 0.0],
            w: 0.01,
            h: 0.01,
        })
    };
    let t1 = |d: f64| SimilarParams::Translate1D {
        count: 3,
        distance: d,
        dir: [1.0, 0.0, 0.0],
    };
    let mut tree = Node::split(
        Node::similar(leaf(), t1(0.121)),
        Node::split(
            Node::similar(leaf(), t1(0.117)),
            Node::similar(leaf(), t1(0.3)),
        ),
    );
    assert_eq!(merge_distances(&mut tree, 0.005), 2);
    let d: Vec<f64> = bridgerecon_tree::nodes_by_path(&tree)
        .values()
        .filter_map(|n| match n {
            Node::Similar(_, SimilarParams::Translate1D { distance, .. }) => Some(*distance),
            _ => None,
        })
        .collect();
    assert_eq!(d.len(), 3);
    assert!(
        d.iter().filter(|x| (**x - 0.119).abs() < 1e-12).count() == 2,
        "{d:?}"
    );
    assert!(d.contains(&0.3));
    // Tolerance 0 changes nothing; assembly with the default merges.
    let mut t2 = tree.clone();
    assert_eq!(merge_distances(&mut t2, 0.0), 0);
}
