//! Shared test fixtures: the hand-built small truss bridge.
#![allow(dead_code)]

use bridgerecon_geom::{Aabb, Cuboid, Cylinder};
use bridgerecon_tree::{Irregular, LocalFrame, Node, SimilarParams};

/// A small truss bridge in the bridge-local frame (units of the OBB height):
///
/// * `/0` reflect across `y = 0` of
///   `/0/s` translate-1D (4 panels, 0.5 apart along x) of
///   `/0/s/s` one panel = split(`/0/s/s/0` bottom chord cuboid, `/0/s/s/1` diagonal
///   cylinder), the panel starting at x = -1 in the plane y = -0.2;
/// * `/1/0` translate-2D cable fan (3 cables; tower ends climb 0.05 per cable along z,
///   deck ends advance 0.3 per cable along x) of the cable `/1/0/s`;
/// * `/1/1` the tower, an irregular 2×2×2 grid.
pub fn truss_bridge() -> Node {
    let chord = Node::labeled(
        Cuboid {
            a: [-1.0, -0.2, -0.4],
            b: [-0.5, -0.2, -0.4],
            w: 0.02,
            h: 0.03,
        },
        "chord",
    );
    let diag = Node::labeled(
        Cylinder {
            a: [-1.0, -0.2, -0.4],
            b: [-0.5, -0.2, -0.1],
            r: 0.01,
        },
        "diagonal",
    );
    let panels = Node::similar(
        Node::split(chord, diag),
        SimilarParams::Translate1D {
            count: 4,
            distance: 0.5,
            dir: [1.0, 0.0, 0.0],
        },
    );
    let truss = Node::similar(
        panels,
        SimilarParams::Reflect {
            offset: 0.0,
            normal: [0.0, 1.0, 0.0],
        },
    );
    let cable = Node::labeled(
        Cylinder {
            a: [0.1, 0.0, 0.3],
            b: [0.2, 0.0, -0.3],
            r: 0.005,
        },
        "cable",
    );
    let fan = Node::similar(
        cable,
        SimilarParams::Translate2D {
            count: 3,
            d1: 0.05,
            d2: 0.3,
            dir1: [0.0, 0.0, 1.0],
            dir2: [1.0, 0.0, 0.0],
            sag: [0.0, 0.0],
        },
    );
    let tower = Node::labeled(
        Irregular::new(
            Aabb {
                min: [-0.05, -0.1, -0.5],
                max: [0.05, 0.1, 0.5],
            },
            [2, 2, 2],
            vec![1.0, 1.0, 0.0, 1.0, 1.0, 0.5, 1.0, 1.0],
        ),
        "tower",
    );
    Node::split(truss, Node::split(fan, tower))
}

/// The OBB used with it: centre (100, 50, 10), yaw 90°, height 20 m.
pub fn truss_frame() -> LocalFrame {
    LocalFrame::from_obb7([
        100.0,
        50.0,
        std::f64::consts::FRAC_PI_2,
        40.0,
        8.0,
        10.0,
        20.0,
    ])
    .expect("valid OBB")
}

pub fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() <= tol)
}
