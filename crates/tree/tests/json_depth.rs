//! Deep trees: a long truss nests ~100 levels; the reader takes them, and rejects
//! hostile nesting with a message instead of exhausting the stack.
#![allow(clippy::unwrap_used)]

use bridgerecon_tree::TreeDoc;

fn chain(levels: usize) -> String {
    let leaf = r#"["shape", {"type": "cylinder", "a": [0, 0, 0], "b": [1, 0, 0], "r": 0.1}]"#;
    let mut s = String::new();
    for _ in 0..levels {
        s.push_str(r#"["split", "#);
        s.push_str(leaf);
        s.push_str(", ");
    }
    s.push_str(leaf);
    for _ in 0..levels {
        s.push(']');
    }
    s
}

#[test]
fn a_tree_deeper_than_128_levels_reads() {
    let doc = TreeDoc::from_json_str(&chain(300)).expect("a 300-level tree is valid");
    assert_eq!(doc.root.stats().depth, 301);
}

#[test]
fn hostile_nesting_is_an_error_not_a_crash() {
    let s = "[".repeat(1_000_000);
    let e = TreeDoc::from_json_str(&s)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("nesting deeper than"), "{e}");
}
