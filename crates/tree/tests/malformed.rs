//! The malformed-JSON corpus: every file in `tests/malformed/` must be rejected with a
//! message containing the fragment listed for it in `tests/malformed/expected.tsv`.

use std::collections::BTreeMap;
use std::path::PathBuf;

use bridgerecon_tree::TreeDoc;

#[test]
fn every_malformed_file_is_rejected_with_its_message() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/malformed");
    let table = std::fs::read_to_string(dir.join("expected.tsv")).expect("expected.tsv");
    let mut expected = BTreeMap::new();
    for line in table
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let (f, frag) = line.split_once('\t').expect("file<TAB>fragment");
        expected.insert(f.to_string(), frag.to_string());
    }
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .expect("corpus dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    files.sort();
    assert!(files.len() >= 30, "corpus has only {} files", files.len());
    let mut failures = Vec::new();
    for f in &files {
        let Some(frag) = expected.get(f) else {
            failures.push(format!("{f}: no entry in expected.tsv"));
            continue;
        };
        let text = std::fs::read_to_string(dir.join(f)).expect("read");
        match TreeDoc::from_json_str(&text) {
            Ok(_) => failures.push(format!("{f}: accepted")),
            Err(e) => {
                let msg = e.to_string();
                if !msg.contains(frag.as_str()) {
                    failures.push(format!("{f}: message {msg:?} lacks {frag:?}"));
                }
            }
        }
    }
    for f in expected.keys() {
        if !files.contains(f) {
            failures.push(format!("{f}: listed but missing"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
