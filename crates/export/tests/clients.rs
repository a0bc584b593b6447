//! Proof against real clients: the Khronos glTF validator (npm `gltf-validator`) and
//! headless Chromium rendering the viewer page with three.js.
//!
//! Needs `node`, `tests/node/node_modules` and `chromium`: `scripts/test-deps-export.sh`
//! installs them. Without them each test prints `SKIPPED: <reason>` and passes.

mod common;

use bridgerecon_export::*;
use bridgerecon_geom::Cuboid;
use bridgerecon_tree::{Component, ComponentKind, Shape};
use common::*;
use std::process::Command;

fn assert_valid(file: &std::path::Path) {
    let report = validate_glb(file);
    assert_eq!(
        report["errors"],
        0,
        "validator errors for {}: {report:#}",
        file.display()
    );
    eprintln!(
        "validator: {} — {} errors, {} warnings, {} infos",
        file.display(),
        report["errors"],
        report["warnings"],
        report["infos"]
    );
}

fn many_components(n: usize) -> Vec<Component> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 0.37;
            let q = Cuboid {
                a: [i as f64, t.sin() * 3.0, 0.0],
                b: [i as f64 + 0.8, t.cos() * 3.0, 2.0 + t.sin()],
                w: 0.2,
                h: 0.3,
            };
            Component {
                id: i,
                kind: ComponentKind::Cuboid,
                family: format!("family{}", i % 5),
                path: format!("/{i}"),
                copy: vec![],
                local: Shape::Cuboid(q),
                world: Shape::Cuboid(q),
            }
        })
        .collect()
}

#[test]
fn every_glb_passes_the_khronos_validator() {
    if let Some(why) = node_missing() {
        eprintln!("SKIPPED every_glb_passes_the_khronos_validator: {why}");
        return;
    }
    let dir = tempfile::tempdir().expect("tmp");
    let cases: Vec<(&str, Vec<Component>, GlbOptions)> = vec![
        ("sample", sample_components(), GlbOptions::default()),
        (
            "sample_not_recentred",
            sample_components(),
            GlbOptions {
                recenter: false,
                cylinder_segments: 3,
                ..GlbOptions::default()
            },
        ),
        (
            "sample_compact",
            sample_components(),
            GlbOptions {
                extras: NodeExtras::Compact,
                ..GlbOptions::default()
            },
        ),
        ("empty", vec![], GlbOptions::default()),
        ("many", many_components(500), GlbOptions::default()),
    ];
    for (name, comps, opts) in cases {
        let p = dir.path().join(format!("{name}.glb"));
        write_glb(&p, &comps, &opts).expect("write");
        assert_valid(&p);
    }
}

#[test]
fn viewer_page_renders_in_headless_chromium() {
    if let Some(why) = node_missing() {
        eprintln!("SKIPPED viewer_page_renders_in_headless_chromium: {why}");
        return;
    }
    let Some(chromium) = chromium_path() else {
        eprintln!(
            "SKIPPED viewer_page_renders_in_headless_chromium: no chromium at /usr/bin/chromium \
             (apt-get install -y chromium, or set CHROMIUM)"
        );
        return;
    };
    let dir = tempfile::tempdir().expect("tmp");
    let comps = sample_components();
    let glb = dir.path().join("model.glb");
    write_glb(&glb, &comps, &GlbOptions::default()).expect("glb");
    assert_valid(&glb);
    let bytes = std::fs::read(&glb).expect("read");
    let html = dir.path().join("model.html");
    write_viewer_html(&html, &bytes, Some(&sample_tree_json()), "sample bridge").expect("html");
    let png = dir.path().join("shot.png");
    let out = Command::new("node")
        .arg(node_dir().join("screenshot.mjs"))
        .arg(&html)
        .arg(&png)
        .arg(&chromium)
        .output()
        .expect("run node screenshot.mjs");
    let text = String::from_utf8_lossy(&out.stdout);
    let r: serde_json::Value = serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "screenshot output is not JSON ({e}): {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    eprintln!("viewer: {r}");
    assert_eq!(r["ready"], true, "{r:#}");
    assert_eq!(r["components"], comps.len(), "{r:#}");
    assert_eq!(r["families"].as_array().map(|a| a.len()), Some(4), "{r:#}");
    assert!(
        r["outline"].as_u64().unwrap_or(0) >= 5,
        "tree outline: {r:#}"
    );
    // Not blank: a flat background has std 0; the model adds visible structure.
    assert!(
        r["std"].as_f64().unwrap_or(0.0) > 2.0,
        "blank screenshot: {r:#}"
    );
    assert!(std::fs::metadata(&png).expect("png").len() > 1000);
    // To look at it: BRIDGERECON_SHOT_DIR=/some/dir cargo test ... --test clients
    if let Ok(keep) = std::env::var("BRIDGERECON_SHOT_DIR") {
        let keep = std::path::Path::new(&keep);
        std::fs::copy(&png, keep.join("viewer.png")).expect("copy png");
        std::fs::copy(&html, keep.join("viewer.html")).expect("copy html");
    }
}
