//! Benchmark: assembling a 5,000-component tree (goal: < 5 ms).
//!
//! `cargo run --release -p bridgerecon-tree --example bench_assemble`
//!
//! The tree: two truss planes (reflect) × 250 panels (translate-1D) × 4 members
//! = 2,000, plus two towers' fans (reflect) × 1,500 cables (translate-2D) = 3,000;
//! 5,000 components in all, mapped to a yawed world OBB with distance merging on.

use std::time::Instant;

use bridgerecon_geom::{Cuboid, Cylinder};
use bridgerecon_tree::{assemble, AssembleOptions, LocalFrame, Node, SimilarParams, TreeDoc};

fn tree() -> Node {
    let cub = |a: [f64; 3], b: [f64; 3]| {
        Node::labeled(
            Cuboid {
                a,
                b,
                w: 0.01,
                h: 0.01,
            },
            "chord",
        )
    };
    let panel = Node::split(
        Node::split(
            cub([-5.0, -0.2, -0.4], [-4.96, -0.2, -0.4]),
            cub([-5.0, -0.2, 0.0], [-4.96, -0.2, 0.0]),
        ),
        Node::split(
            cub([-5.0, -0.2, -0.4], [-5.0, -0.2, 0.0]),
            Node::labeled(
                Cylinder {
                    a: [-5.0, -0.2, -0.4],
                    b: [-4.96, -0.2, 0.0],
                    r: 0.005,
                },
                "diagonal",
            ),
        ),
    );
    let truss = Node::similar(
        Node::similar(
            panel,
            SimilarParams::Translate1D {
                count: 250,
                distance: 0.04,
                dir: [1.0, 0.0, 0.0],
            },
        ),
        SimilarParams::Reflect {
            offset: 0.0,
            normal: [0.0, 1.0, 0.0],
        },
    );
    let fan = Node::similar(
        Node::similar(
            Node::labeled(
                Cylinder {
                    a: [-2.0, 0.0, 0.5],
                    b: [-2.1, 0.0, -0.4],
                    r: 0.002,
                },
                "cable",
            ),
            SimilarParams::Translate2D {
                count: 1500,
                d1: 0.0003,
                d2: 0.002,
                dir1: [0.0, 0.0, 1.0],
                dir2: [-1.0, 0.0, 0.0],
                sag: [0.0, 0.0],
            },
        ),
        SimilarParams::Reflect {
            offset: 0.0,
            normal: [1.0, 0.0, 0.0],
        },
    );
    Node::split(truss, fan)
}

fn main() {
    let t = tree();
    let frame = LocalFrame::from_obb7([1000.0, 2000.0, 0.3, 600.0, 30.0, 40.0, 80.0]).expect("obb");
    let opts = AssembleOptions::default();
    let n = assemble(&t, &frame, &opts).expect("assembles").len();
    assert_eq!(n, 5000);
    let reps = 200;
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        let c = assemble(&t, &frame, &opts).expect("assembles");
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(c);
    }
    times.sort_by(f64::total_cmp);
    let doc = TreeDoc {
        root: t.clone(),
        obb: Some(frame),
    };
    let json = doc.to_json_string();
    let t0 = Instant::now();
    let parsed = TreeDoc::from_json_str(&json).expect("parses");
    let parse_ms = t0.elapsed().as_secs_f64() * 1e3;
    std::hint::black_box(parsed);
    println!("| what | components | min ms | median ms | p95 ms |");
    println!("|---|---|---|---|---|");
    println!(
        "| assemble (merge on, world map) | {n} | {:.3} | {:.3} | {:.3} |",
        times[0],
        times[reps / 2],
        times[reps * 95 / 100]
    );
    println!(
        "| parse + validate tree JSON ({} bytes) | - | {parse_ms:.3} | - | - |",
        json.len()
    );
    println!("goal: median < 5 ms");
}
