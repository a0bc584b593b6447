//! The viewer page: one self-contained HTML file (three.js bundled in, the .glb
//! embedded as base64), so it opens from disk with no network and no server.
//!
//! The page is `viewer/template.html` with `viewer/viewer.bundle.js` (built from
//! `viewer/viewer.js` and npm `three` by esbuild; rebuild with
//! `npm ci --prefix tests/node && npm run --prefix tests/node build-viewer`).

use crate::model::check_name;
use crate::{ExportError, Result};
use std::path::Path;

const TEMPLATE: &str = include_str!("../viewer/template.html");
const BUNDLE: &str = include_str!("../viewer/viewer.bundle.js");

fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(T[(n >> 18) as usize & 63] as char);
        out.push(T[(n >> 12) as usize & 63] as char);
        out.push(if chunk.len() > 1 {
            T[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if chunk.len() > 2 {
            T[n as usize & 63] as char
        } else {
            '='
        });
    }
    out
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The viewer page for `glb` (the bytes of a .glb, e.g. from [`crate::glb_bytes`]),
/// with the tree JSON `tree_json` (any JSON; `None` for no outline) and a `title`.
/// Errors when the tree JSON does not parse or the title is not a usable name.
pub fn viewer_html(glb: &[u8], tree_json: Option<&str>, title: &str) -> Result<String> {
    check_name("viewer title", title)?;
    let tree = match tree_json {
        Some(t) => {
            // The tree crate's reader: deep trees (a long truss nests ~100 levels) are
            // fine, hostile nesting is refused.
            bridgerecon_tree::TreeDoc::from_json_str(t)
                .map_err(|e| ExportError::TreeJson(e.to_string()))?;
            t.trim().to_string()
        }
        None => "null".to_string(),
    };
    // Inside <script>, "<" must not start "</script" or "<!--": escape it in JSON.
    let tree = tree.replace('<', "\\u003c");
    let mut out =
        String::with_capacity(TEMPLATE.len() + BUNDLE.len() + tree.len() + glb.len() * 4 / 3 + 16);
    let title = html_escape(title);
    let mut rest = TEMPLATE;
    while let Some(i) = rest.find("__BR_") {
        out.push_str(&rest[..i]);
        let tail = &rest[i..];
        if let Some(r) = tail.strip_prefix("__BR_TITLE__") {
            out.push_str(&title);
            rest = r;
        } else if let Some(r) = tail.strip_prefix("__BR_TREE_JSON__") {
            out.push_str(&tree);
            rest = r;
        } else if let Some(r) = tail.strip_prefix("__BR_BUNDLE__") {
            out.push_str(BUNDLE);
            rest = r;
        } else if let Some(r) = tail.strip_prefix("__BR_GLB_BASE64__") {
            out.push_str(&base64(glb));
            rest = r;
        } else {
            out.push_str("__BR_");
            rest = &tail[5..];
        }
    }
    out.push_str(rest);
    Ok(out)
}

/// Writes [`viewer_html`] to `path` (atomic). Put it beside the .glb
/// (`model.glb` → `model.html`); the page needs nothing else.
pub fn write_viewer_html(
    path: &Path,
    glb: &[u8],
    tree_json: Option<&str>,
    title: &str,
) -> Result<()> {
    if path.to_str().is_none() {
        return Err(ExportError::NonUtf8Path {
            path: path.to_path_buf(),
        });
    }
    let html = viewer_html(glb, tree_json, title)?;
    crate::atomic::write_atomic(path, |w| w.write_all(html.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn page_embeds_everything_and_escapes_script_ends() {
        let html = viewer_html(
            b"glTF",
            Some(r#"["shape", {"type": "cylinder", "a": [0, 0, 0], "b": [1, 0, 0], "r": 0.1, "family": "</script><b>"}]"#),
            "A & B",
        )
        .expect("page");
        assert!(html.contains("Z2xURg=="));
        assert!(html.contains("A &amp; B"));
        assert!(!html.contains("__BR_"));
        assert_eq!(html.matches("</script>").count(), 3);
        assert!(viewer_html(b"", Some("{not json"), "t").is_err());
        assert!(
            viewer_html(b"", Some(r#"["shape", {}]"#), "t").is_err(),
            "not a tree"
        );
        assert!(viewer_html(b"", None, "").is_err());
    }
}
