//! Wavefront OBJ reading: `v` and `f` records (`f 1 2 3`, `f 1/2/3 …`, `f 1//3 …`,
//! negative indices, polygons fan-triangulated). Other records are skipped.

use crate::{GeomError, Result, TriMesh};
use std::path::Path;

/// Reads an OBJ mesh.
pub fn read_obj(path: &Path) -> Result<TriMesh> {
    let data = std::fs::read(path).map_err(|e| GeomError::io(path, e))?;
    let text = String::from_utf8_lossy(&data);
    parse_obj(path, &text)
}

/// Parses OBJ text; `path` is only used in messages.
pub fn parse_obj(path: &Path, text: &str) -> Result<TriMesh> {
    let mut m = TriMesh::default();
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let mut t = line.split_whitespace();
        match t.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for (k, slot) in p.iter_mut().enumerate() {
                    let s = t.next().ok_or_else(|| {
                        GeomError::parse(
                            path,
                            format!("line {ln}"),
                            format!("vertex needs 3 coordinates, found {k}"),
                        )
                    })?;
                    *slot = s.parse().map_err(|_| {
                        GeomError::parse(
                            path,
                            format!("line {ln}"),
                            format!("{s:?} is not a number"),
                        )
                    })?;
                }
                if !p.iter().all(|v: &f64| v.is_finite()) {
                    return Err(GeomError::parse(
                        path,
                        format!("line {ln}"),
                        "non-finite vertex coordinate",
                    ));
                }
                m.vertices.push(p);
            }
            Some("f") => {
                let n = m.vertices.len() as i64;
                let idx = t
                    .map(|tok| {
                        let first = tok.split('/').next().unwrap_or("");
                        let k: i64 = first.parse().map_err(|_| GeomError::parse(path, format!("line {ln}"), format!("face index {tok:?} is not an integer")))?;
                        let k = if k < 0 { n + k } else { k - 1 };
                        if k < 0 || k >= n {
                            return Err(GeomError::parse(path, format!("line {ln}"), format!("face index {first} refers to a vertex that is not defined yet ({n} so far)")));
                        }
                        Ok(k as u32)
                    })
                    .collect::<Result<Vec<u32>>>()?;
                if idx.len() < 3 {
                    return Err(GeomError::parse(
                        path,
                        format!("line {ln}"),
                        format!("a face needs at least 3 vertices, found {}", idx.len()),
                    ));
                }
                for k in 1..idx.len() - 1 {
                    m.faces.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_forms_and_negative_indices() {
        let m = parse_obj(
            Path::new("a.obj"),
            "# c\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1/1/1 2//1 3\nf -4 -2 -1\ng x\n",
        )
        .expect("parse");
        assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn bad_index_names_the_line() {
        let e = parse_obj(Path::new("a.obj"), "v 0 0 0\nf 1 2 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.obj: line 2"), "{e}");
    }
}
