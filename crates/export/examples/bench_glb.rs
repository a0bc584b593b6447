//! Benchmark: N components (default 20,000: cuboids and cylinders in 8 families, plus
//! one irregular 32³ tower) to .glb, OBJ, PLY and CSV. Prints a table of time and size.
//!
//! `cargo run --release -p bridgerecon-export --example bench_glb [-- N]`
//! Goal (issue 6): 20,000 components to .glb in < 0.5 s and < 5 MB.

use bridgerecon_export::{glb_bytes, GlbOptions, NodeExtras};
use bridgerecon_geom::{Aabb, Cuboid, Cylinder};
use bridgerecon_tree::{Component, ComponentKind, Irregular, Shape};
use std::time::Instant;

fn components(n: usize, x0: f64, y0: f64) -> Vec<Component> {
    let fams = [
        "chord", "cable", "hanger", "deck", "beam", "pier", "girder", "brace",
    ];
    let mut out: Vec<Component> = (0..n)
        .map(|i| {
            let x = i as f64 * 0.05 + x0;
            let t = i as f64 * 0.013;
            let family = fams[i % fams.len()].to_string();
            let shape = if i % 2 == 0 {
                Shape::Cuboid(Cuboid {
                    a: [x, y0 + t.sin(), 30.0],
                    b: [x + 0.5, y0 + t.cos(), 31.0 + t.sin()],
                    w: 0.2,
                    h: 0.3,
                })
            } else {
                Shape::Cylinder(Cylinder {
                    a: [x, y0, 30.0],
                    b: [x + 3.0, y0 + 2.0, 80.0 + t.cos()],
                    r: 0.05,
                })
            };
            Component {
                id: i,
                kind: shape.kind(),
                family,
                path: format!("/{}/s", i % 97),
                copy: vec![(i / 97) as u32],
                local: shape.clone(),
                world: shape,
            }
        })
        .collect();
    let m = 32usize;
    let occ: Vec<f32> = (0..m * m * m)
        .map(|i| {
            let (x, y, z) = (i % m, (i / m) % m, i / (m * m));
            let d = |v: usize| (v as f64 + 0.5) / m as f64 - 0.5;
            f32::from(d(x).hypot(d(y)) < 0.3 - 0.1 * d(z))
        })
        .collect();
    let g = Irregular::new(
        Aabb {
            min: [x0, y0, 0.0],
            max: [x0 + 10.0, y0 + 10.0, 100.0],
        },
        [m, m, m],
        occ,
    );
    out.push(Component {
        id: n,
        kind: ComponentKind::Irregular,
        family: "tower".into(),
        path: "/t".into(),
        copy: vec![],
        local: Shape::Irregular(g.clone()),
        world: Shape::Irregular(g),
    });
    out
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    let dir = std::env::temp_dir().join(format!("bridgerecon-bench-{}", std::process::id()));
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("{}: {e}", dir.display());
        std::process::exit(1);
    }
    println!("{n} components (cuboids and cylinders, 8 families) + 1 irregular 32³ tower\n");
    println!("| coordinates | output | time (s) | size (MB) |");
    println!("|---|---|---:|---:|");
    for (label, x0, y0) in [
        ("local (COLMAP-sized)", 0.0, 0.0),
        ("UTM-sized (5e5, 4.1e6)", 500_000.0, 4_100_000.0),
    ] {
        let comps = components(n, x0, y0);
        let opts = GlbOptions::default();
        for (what, extras) in [("full", NodeExtras::Full), ("compact", NodeExtras::Compact)] {
            let o = GlbOptions {
                extras,
                ..GlbOptions::default()
            };
            let mut best = f64::INFINITY;
            let mut size = 0usize;
            for _ in 0..3 {
                let t = Instant::now();
                match glb_bytes(&comps, &o) {
                    Ok(b) => size = b.len(),
                    Err(e) => {
                        eprintln!("glb: {e}");
                        std::process::exit(1);
                    }
                }
                best = best.min(t.elapsed().as_secs_f64());
            }
            println!(
                "| {label} | .glb in memory, {what} extras (best of 3) | {best:.3} | {:.2} |",
                size as f64 / 1e6
            );
        }
        // BRIDGERECON_BENCH_DUMP=file.glb keeps the (last) model for inspection.
        if let Ok(dump) = std::env::var("BRIDGERECON_BENCH_DUMP") {
            if let Ok(b) = glb_bytes(&comps, &opts) {
                let _ = std::fs::write(dump, b);
            }
        }
        let time = |name: &str, f: &dyn Fn(&std::path::Path) -> bridgerecon_export::Result<()>| {
            let p = dir.join(name);
            let t = Instant::now();
            if let Err(e) = f(&p) {
                eprintln!("{name}: {e}");
                std::process::exit(1);
            }
            let s = t.elapsed().as_secs_f64();
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            println!(
                "| {label} | {name} to disk | {s:.3} | {:.2} |",
                len as f64 / 1e6
            );
        };
        time("model.glb", &|p| {
            bridgerecon_export::write_glb(p, &comps, &opts).map(|_| ())
        });
        time("model.obj", &|p| {
            bridgerecon_export::write_obj(p, &comps, 16)
        });
        time("model.ply", &|p| {
            bridgerecon_export::write_ply(p, &comps, 16)
        });
        time("components.csv", &|p| {
            bridgerecon_export::write_components_csv(p, &comps)
        });
    }
    let _ = std::fs::remove_dir_all(&dir);
}
