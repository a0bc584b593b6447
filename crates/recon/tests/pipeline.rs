//! End to end: a tiny synthetic workspace (synth's `SynthOptions::tiny`) through
//! [`reconstruct`] with the committed random bundle of the nn crate
//! (`crates/nn/tests/data/tiny`). Needs ONNX Runtime (see `bridgerecon_nn::runtime`);
//! `BRIDGERECON_NO_ORT=1` skips the runs.

use bridgerecon_geom::Reconstruction;
use bridgerecon_recon::{reconstruct, ObbMode, ReconError, ReconOptions, OUTPUT_FILES};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn bundle() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../nn/tests/data/tiny")
}

fn no_ort() -> bool {
    std::env::var("BRIDGERECON_NO_ORT").is_ok_and(|v| v == "1")
}

/// One synthetic workspace per test process, copied by the tests that change it.
fn sample_ws() -> &'static Path {
    static WS: OnceLock<tempfile::TempDir> = OnceLock::new();
    WS.get_or_init(|| {
        let d = tempfile::tempdir().expect("tempdir");
        let s = bridgerecon_synth::generate_sample(3, &bridgerecon_synth::SynthOptions::tiny())
            .expect("sample");
        bridgerecon_synth::write_workspace(&s, d.path()).expect("write");
        d
    })
    .path()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).expect("read_dir") {
        let e = e.expect("entry");
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).expect("copy");
        }
    }
}

fn opts() -> ReconOptions {
    ReconOptions {
        model: Some(bundle()),
        ..ReconOptions::default()
    }
}

/// The run failed and left nothing: neither `out` nor a partial folder beside it.
fn assert_nothing_written(parent: &Path, out: &Path) {
    assert!(!out.exists(), "{} exists after a failed run", out.display());
    let left: Vec<_> = std::fs::read_dir(parent)
        .expect("read_dir")
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(".bridgerecon-partial-")
        })
        .collect();
    assert!(left.is_empty(), "partial folders left: {left:?}");
}

#[test]
fn reconstructs_a_tiny_synthetic_workspace() {
    if no_ort() {
        return;
    }
    let parent = tempfile::tempdir().expect("tempdir");
    let out = parent.path().join("out");
    for obb in [ObbMode::Classical, ObbMode::Learned] {
        let r = reconstruct(sample_ws(), &out, &ReconOptions { obb, ..opts() })
            .unwrap_or_else(|e| panic!("{obb:?}: {e}"));
        for f in OUTPUT_FILES {
            let p = out.join(f);
            assert!(p.is_file() && p.metadata().expect("meta").len() > 0, "{f}");
        }
        assert!(r.counts.components >= 1);
        assert_eq!(r.counts.views, 4); // the bundle's num_views
        assert_eq!(r.counts.sampled_points, 64);
        assert_eq!(r.point_source, "dense/fused.ply");
        assert_eq!(
            r.obb_source,
            if obb == ObbMode::Learned {
                "learned"
            } else {
                "classical"
            }
        );
        let stages: Vec<&str> = r.stages.iter().map(|s| s.stage.as_str()).collect();
        assert_eq!(stages, bridgerecon_recon::STAGES.to_vec());
        // files agree with each other
        let doc = bridgerecon_tree::TreeDoc::from_json_str(
            &std::fs::read_to_string(out.join("tree.json")).expect("tree"),
        )
        .expect("tree.json reads back");
        assert!(doc.obb.is_some());
        let comps =
            bridgerecon_tree::assemble_doc(&doc, &bridgerecon_tree::AssembleOptions::default())
                .expect("assemble");
        assert_eq!(comps.len(), r.counts.components);
        let csv = std::fs::read_to_string(out.join("components.csv")).expect("csv");
        assert_eq!(csv.lines().count(), comps.len() + 1);
        let glb = std::fs::read(out.join("model.glb")).expect("glb");
        assert_eq!(&glb[..4], b"glTF");
        let rep: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("r"))
                .expect("report json");
        assert_eq!(rep["counts"]["components"], r.counts.components);
        assert_eq!(rep["obb"].as_array().expect("obb").len(), 7);
        // the fit to the cloud ran, never raised its cost, and the report says so
        let f = r.fit.as_ref().expect("the fit is on by default");
        assert!(f.cost_after <= f.cost_before, "{f:?}");
        assert_eq!(rep["fit"]["evaluations"], f.evaluations);
        // the structure search starts from the fitted tree and never raises its
        // plain distance D (every change it keeps lowers D)
        let s = r.search.as_ref().expect("the search is on by default");
        assert_eq!(s.cost_before, f.cost_after);
        assert!(s.plain_after <= s.plain_before, "{s:?}");
        assert_eq!(s.components_before, f.components_after);
        // then the unexplained points' cuboids: from the searched tree, at its D,
        // each kept part one component more and D lower
        let fl = r.fill.as_ref().expect("the fill is on by default");
        assert_eq!(fl.components_before, s.components_after);
        assert_eq!(fl.plain_before, s.plain_after);
        let kept = fl.parts.iter().filter(|p| p.accepted).count();
        assert_eq!(fl.components_after, fl.components_before + kept);
        assert!(fl.plain_after <= fl.plain_before, "{fl:?}");
        assert_eq!(fl.components_after, r.counts.components);
        assert_eq!(
            rep["fill"]["parts"].as_array().expect("parts").len(),
            fl.parts.len()
        );
        assert_eq!(
            rep["search"]["tries"].as_array().expect("tries").len(),
            s.tries.len()
        );
        assert!(r.second_fit.is_none(), "one fit by default");
    }
    // asked for, the second fit (sections grown at most 4 times) runs from the same
    // decoded tree and is searched too; the closer of the two is the model
    let two = ReconOptions {
        second_fit: opts().bounded_second_fit(),
        ..opts()
    };
    let r = reconstruct(sample_ws(), &parent.path().join("two"), &two).expect("two fits");
    let (f, s) = (
        r.fit.as_ref().expect("fit"),
        r.search.as_ref().expect("search"),
    );
    let sf = r.second_fit.as_ref().expect("the second fit was asked for");
    let second = sf.plain_second < sf.plain_first;
    assert_eq!(sf.kept, if second { "second" } else { "first" });
    assert_eq!(s.plain_after, sf.plain_first.min(sf.plain_second), "{sf:?}");
    assert_eq!(s.cost_before, f.cost_after);
    if second {
        assert_eq!(f.cost_after, sf.fit.cost_after);
    }
    // same inputs, same tree
    let out2 = parent.path().join("out2");
    reconstruct(sample_ws(), &out2, &opts()).expect("again");
    assert_eq!(
        std::fs::read(out.join("tree.json")).expect("a"),
        std::fs::read(out2.join("tree.json")).expect("b")
    );
    // without the fit: no fit report, the stage still timed (it did nothing)
    let r = reconstruct(
        sample_ws(),
        &parent.path().join("out3"),
        &ReconOptions {
            fit: None,
            ..opts()
        },
    )
    .expect("no fit");
    assert!(r.fit.is_none());
    assert!(r.search.is_none(), "no fit, no search");
    assert!(r.second_fit.is_none(), "no fit, no second fit");
    assert_eq!(
        r.counts.ground_points, 0,
        "no fit, no ground taken out of it"
    );
    assert!(r.stages.iter().any(|s| s.stage == "fit"));
}

#[test]
fn no_model_is_a_clear_error_and_writes_nothing() {
    let parent = tempfile::tempdir().expect("tempdir");
    let out = parent.path().join("out");
    let e = reconstruct(sample_ws(), &out, &ReconOptions::default()).expect_err("no model");
    assert!(matches!(e, ReconError::NoModel));
    assert!(e.to_string().contains("pass --model DIR"), "{e}");
    assert_nothing_written(parent.path(), &out);
}

#[test]
fn a_bundle_that_does_not_match_is_named() {
    let parent = tempfile::tempdir().expect("tempdir");
    let b = parent.path().join("bundle");
    copy_dir(&bundle(), &b);
    std::fs::write(b.join("similar.onnx"), b"not the exported file").expect("w");
    let out = parent.path().join("out");
    let e = reconstruct(
        sample_ws(),
        &out,
        &ReconOptions {
            model: Some(b),
            ..ReconOptions::default()
        },
    )
    .expect_err("sha");
    let m = e.to_string();
    assert!(m.contains("similar.onnx") && m.contains("SHA-256"), "{m}");
    assert_nothing_written(parent.path(), &out);
}

#[test]
fn bad_workspaces_fail_with_the_file_named() {
    if no_ort() {
        return;
    }
    // no images/
    let parent = tempfile::tempdir().expect("tempdir");
    let ws = parent.path().join("ws");
    copy_dir(sample_ws(), &ws);
    std::fs::remove_dir_all(ws.join("images")).expect("rm");
    let out = parent.path().join("out");
    let e = reconstruct(&ws, &out, &opts()).expect_err("no images");
    assert!(matches!(e, ReconError::NoImages { .. }), "{e}");
    assert!(e.to_string().contains("images"), "{e}");
    assert_nothing_written(parent.path(), &out);

    // an image that does not decode
    let ws = parent.path().join("ws2");
    copy_dir(sample_ws(), &ws);
    let first = std::fs::read_dir(ws.join("images"))
        .expect("images")
        .flatten()
        .map(|e| e.path())
        .min()
        .expect("an image");
    std::fs::write(&first, b"\x89PNG\r\n\x1a\nbroken").expect("w");
    let e = reconstruct(
        &ws,
        &out,
        &ReconOptions {
            views: Some(6),
            ..opts()
        },
    )
    .expect_err("bad image");
    assert!(matches!(e, ReconError::Image { .. }), "{e}");
    assert!(e.to_string().contains(&first.display().to_string()), "{e}");
    assert_nothing_written(parent.path(), &out);

    // no points at all: no dense cloud, no --points, no sparse points
    let ws = parent.path().join("ws3");
    copy_dir(sample_ws(), &ws);
    std::fs::remove_file(ws.join("dense/fused.ply")).expect("rm");
    let sparse = ws.join("sparse/0");
    let mut rec = Reconstruction::read(&sparse).expect("read");
    rec.points3d.clear();
    for im in rec.images.values_mut() {
        im.points2d.clear();
    }
    rec.write_binary(&sparse).expect("write");
    let e = reconstruct(&ws, &out, &opts()).expect_err("no points");
    assert!(matches!(e, ReconError::NoPoints { .. }), "{e}");
    assert!(e.to_string().contains("sparse"), "{e}");
    assert_nothing_written(parent.path(), &out);

    // cameras that see nothing: every camera moved far behind its points
    let ws = parent.path().join("ws4");
    copy_dir(sample_ws(), &ws);
    let mut rec = Reconstruction::read(&sparse.clone()).expect("read");
    for im in rec.images.values_mut() {
        im.tvec[2] -= 1e7;
    }
    rec.write_binary(&ws.join("sparse/0")).expect("write");
    let e = reconstruct(&ws, &out, &opts()).expect_err("blind");
    assert!(matches!(e, ReconError::CamerasSeeNothing { .. }), "{e}");
    assert!(e.to_string().contains("sparse"), "{e}");
    assert_nothing_written(parent.path(), &out);
}

#[test]
fn sparse_points_and_an_existing_out_dir() {
    if no_ort() {
        return;
    }
    let parent = tempfile::tempdir().expect("tempdir");
    let ws = parent.path().join("ws");
    copy_dir(sample_ws(), &ws);
    std::fs::remove_file(ws.join("dense/fused.ply")).expect("rm");
    let out = parent.path().join("out");
    std::fs::create_dir_all(&out).expect("mkdir");
    std::fs::write(out.join("keep.txt"), b"mine").expect("w");
    let r = reconstruct(&ws, &out, &opts()).expect("sparse run");
    assert_eq!(r.point_source, "sparse");
    assert!(
        r.warnings.iter().any(|w| w.contains("sparse points")),
        "{:?}",
        r.warnings
    );
    assert!(out.join("keep.txt").is_file() && out.join("model.glb").is_file());
    assert_nothing_written(parent.path(), &parent.path().join("never"));
}
