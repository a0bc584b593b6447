//! Golden files: the truss tree's JSON and its assembled components.
//!
//! Regenerate with `BRIDGERECON_BLESS=1 cargo test -p bridgerecon-tree --test golden`.

mod common;

use std::path::PathBuf;

use bridgerecon_tree::{assemble_doc, AssembleOptions, TreeDoc};

fn golden(name: &str, actual: &str) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    if std::env::var_os("BRIDGERECON_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, actual).expect("write golden file");
        return;
    }
    let expected = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; run with BRIDGERECON_BLESS=1 to create it",
            path.display()
        )
    });
    assert!(
        expected == actual,
        "{} differs from the output; inspect and re-bless with BRIDGERECON_BLESS=1\n--- actual ---\n{actual}",
        path.display()
    );
}

fn truss_doc() -> TreeDoc {
    TreeDoc {
        root: common::truss_bridge(),
        obb: Some(common::truss_frame()),
    }
}

#[test]
fn truss_tree_json_golden() {
    let doc = truss_doc();
    golden("truss_tree.json", &doc.to_json_string());
    // The golden file reads back into the same tree.
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/truss_tree.json");
    let text = std::fs::read_to_string(path).expect("golden file");
    assert_eq!(TreeDoc::from_json_str(&text).expect("parses"), doc);
}

#[test]
fn truss_components_golden() {
    let comps = assemble_doc(&truss_doc(), &AssembleOptions::exact()).expect("assembles");
    let v = serde_json::Value::Array(comps.iter().map(|c| c.to_json_value()).collect());
    let mut s = serde_json::to_string_pretty(&v).expect("serialises");
    s.push('\n');
    golden("truss_components.json", &s);
}

#[test]
fn paper_style_bare_array_reads_as_version_1() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/bare_array.json");
    let text = std::fs::read_to_string(path).expect("golden file");
    let doc = TreeDoc::from_json_str(&text).expect("parses");
    assert!(doc.obb.is_none());
    assert_eq!(doc.root.stats().components, 6);
}
