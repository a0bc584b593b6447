//! Bundle checks (no runtime needed) and runs of the committed tiny random bundle
//! (`tests/data/tiny`, written by `tests/make_bundle.py --code-dim 8
//! --occupancy-resolution 4 --view-size 16 --bird-size 16 --num-points 64`).
//!
//! The runtime tests need ONNX Runtime (see `bridgerecon_nn::runtime`); set
//! `BRIDGERECON_NO_ORT=1` to skip them on a machine without it.

use bridgerecon_nn::{sha256_file, verify, Bundle, NnError};
use std::path::{Path, PathBuf};

fn tiny() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tiny")
}

fn copy_tiny() -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("tempdir");
    for e in std::fs::read_dir(tiny()).expect("tiny") {
        let e = e.expect("entry");
        std::fs::copy(e.path(), d.path().join(e.file_name())).expect("copy");
    }
    d
}

fn edit_manifest(dir: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join("manifest.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).expect("read")).expect("json");
    f(&mut v);
    std::fs::write(&p, serde_json::to_string_pretty(&v).expect("ser")).expect("write");
}

fn no_ort() -> bool {
    std::env::var("BRIDGERECON_NO_ORT").is_ok_and(|v| v == "1")
}

#[test]
fn tiny_bundle_verifies() {
    let m = verify(&tiny()).expect("verify");
    assert_eq!(m.inputs.code_dim, 8);
    assert_eq!(m.inputs.occupancy_resolution, 4);
    assert!(m.has_box_networks());
    assert_eq!(m.networks.len(), 10);
}

#[test]
fn bad_sha_names_file_and_both_hashes() {
    let d = copy_tiny();
    let f = d.path().join("split.onnx");
    let mut bytes = std::fs::read(&f).expect("read");
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&f, bytes).expect("write");
    let e = verify(d.path()).expect_err("bad sha").to_string();
    assert!(e.contains("split.onnx"), "{e}");
    assert!(e.contains("networks.split.sha256"), "{e}");
    assert!(e.contains(&sha256_file(&f).expect("sha")), "{e}");
}

#[test]
fn missing_file_is_named() {
    let d = copy_tiny();
    std::fs::remove_file(d.path().join("cuboid.onnx")).expect("rm");
    let e = verify(d.path()).expect_err("missing").to_string();
    assert!(
        e.contains("cuboid.onnx") && e.contains("does not exist"),
        "{e}"
    );
}

#[test]
fn wrong_version_and_format() {
    let d = copy_tiny();
    edit_manifest(d.path(), |v| v["version"] = 2.into());
    let e = verify(d.path()).expect_err("version").to_string();
    assert!(
        e.contains("manifest.json") && e.contains("version") && e.contains("got 2"),
        "{e}"
    );
    edit_manifest(d.path(), |v| {
        v["version"] = 1.into();
        v["format"] = "something-else".into();
    });
    let e = verify(d.path()).expect_err("format").to_string();
    assert!(
        e.contains("bridgerecon-model") && e.contains("something-else"),
        "{e}"
    );
}

#[test]
fn missing_required_network_and_lone_box_network() {
    let d = copy_tiny();
    edit_manifest(d.path(), |v| {
        v["networks"]
            .as_object_mut()
            .expect("obj")
            .remove("encoder");
    });
    let e = verify(d.path()).expect_err("encoder").to_string();
    assert!(e.contains("\"encoder\" is missing"), "{e}");
    let d = copy_tiny();
    edit_manifest(d.path(), |v| {
        v["networks"]
            .as_object_mut()
            .expect("obj")
            .remove("obb_front");
    });
    let e = verify(d.path()).expect_err("pair").to_string();
    assert!(e.contains("obb_bird and obb_front"), "{e}");
}

#[test]
fn bad_inputs_and_paths() {
    let d = copy_tiny();
    edit_manifest(d.path(), |v| v["inputs"]["view_size"] = 0.into());
    let e = verify(d.path()).expect_err("size").to_string();
    assert!(e.contains("inputs.view_size"), "{e}");
    let d = copy_tiny();
    edit_manifest(d.path(), |v| {
        v["networks"]["split"]["file"] = "../split.onnx".into()
    });
    let e = verify(d.path()).expect_err("path").to_string();
    assert!(e.contains("networks.split.file"), "{e}");
    let e = verify(&d.path().join("nope")).expect_err("dir").to_string();
    assert!(e.contains("not a folder"), "{e}");
    std::fs::write(d.path().join("manifest.json"), "{ not json").expect("w");
    let e = verify(d.path()).expect_err("json").to_string();
    assert!(e.contains("not JSON") && e.contains("line 1"), "{e}");
}

#[test]
fn runtime_opens_and_runs_tiny_bundle() {
    if no_ort() {
        return;
    }
    let b = Bundle::open(&tiny()).expect("open");
    let code = b
        .encode(
            &vec![0.5; 3 * 2 * 16 * 16],
            3,
            &[0.1; 10 * 3],
            10,
            Default::default(),
        )
        .expect("encode");
    assert_eq!(code.len(), 8);
    // batched heads: N = 5 codes
    let codes: Vec<f32> = (0..40).map(|i| (i as f32 * 0.37).sin()).collect();
    let out = b
        .net("irregular")
        .expect("net")
        .run_codes(&codes, 8)
        .expect("run");
    assert_eq!(out["box"].shape, vec![5, 6]);
    assert_eq!(out["occupancy"].shape, vec![5, 4, 4, 4]);
    assert!(out["occupancy"].data.iter().all(|&p| p > 0.0 && p < 1.0));
    // one row of a batch equals the same code alone
    let one = b
        .net("split")
        .expect("net")
        .run_codes(&codes[8..16], 8)
        .expect("run");
    let all = b
        .net("split")
        .expect("net")
        .run_codes(&codes, 8)
        .expect("run");
    for (x, y) in one["left"].data.iter().zip(&all["left"].data[8..16]) {
        assert!((x - y).abs() < 1e-6);
    }
    // a wrong length is refused with the tensor named
    let e = b
        .net("node_cls")
        .expect("net")
        .run(&[("code", &[2, 8], &codes[..8])])
        .expect_err("len")
        .to_string();
    assert!(e.contains("\"code\"") && e.contains("needs 16"), "{e}");
}

#[test]
fn runtime_refuses_a_network_that_breaks_the_table() {
    if no_ort() {
        return;
    }
    // the cylinder file listed as cuboid: its output has 7 columns, not 8
    let d = copy_tiny();
    let sha = sha256_file(&d.path().join("cylinder.onnx")).expect("sha");
    edit_manifest(d.path(), |v| {
        v["networks"]["cuboid"]["file"] = "cylinder.onnx".into();
        v["networks"]["cuboid"]["sha256"] = sha.into();
    });
    let e = Bundle::open(d.path()).expect_err("table");
    let s = e.to_string();
    assert!(matches!(e, NnError::Bundle { .. }), "{s}");
    assert!(
        s.contains("cylinder.onnx") && s.contains("cuboid.output \"params\""),
        "{s}"
    );
    assert!(s.contains("[N, 8]"), "{s}");
}

#[test]
fn probe_points_are_read_and_checked_against_the_encoder() {
    assert_eq!(verify(&tiny()).expect("verify").inputs.probe_points, 0);
    let d = copy_tiny();
    edit_manifest(d.path(), |v| v["inputs"]["probe_points"] = "many".into());
    let e = verify(d.path()).expect_err("bad").to_string();
    assert!(e.contains("inputs.probe_points"), "{e}");
    if no_ort() {
        return;
    }
    // the tiny encoder has no probes: a manifest that says it has is refused
    let d = copy_tiny();
    edit_manifest(d.path(), |v| v["inputs"]["probe_points"] = 8.into());
    let e = Bundle::open(d.path()).expect_err("table").to_string();
    assert!(e.contains("encoder") && e.contains("probes"), "{e}");
}

#[test]
fn the_deck_strip_flag_is_read_and_needs_the_probes() {
    assert!(!verify(&tiny()).expect("verify").inputs.deck_strip);
    let d = copy_tiny();
    edit_manifest(d.path(), |v| v["inputs"]["deck_strip"] = "yes".into());
    let e = verify(d.path()).expect_err("bad").to_string();
    assert!(
        e.contains("inputs.deck_strip") && e.contains("true or false"),
        "{e}"
    );
    let d = copy_tiny();
    edit_manifest(d.path(), |v| v["inputs"]["deck_strip"] = true.into());
    let e = verify(d.path()).expect_err("no probes").to_string();
    assert!(e.contains("inputs.probe_points"), "{e}");
}
