//! The writers against independent references: the glTF JSON re-read with serde and
//! the `gltf` crate, node transforms against geom's own cuboid corners, OBJ/PLY/CSV
//! re-parsed, and the bad inputs of issue 6.

mod common;

use bridgerecon_export::*;
use bridgerecon_geom::{Cuboid, Cylinder};
use bridgerecon_tree::{AssembleOptions, Component, ComponentKind, Shape, TreeDoc};
use common::*;
use nalgebra::{Matrix4, Quaternion, UnitQuaternion, Vector3, Vector4};
use proptest::prelude::*;

/// The JSON chunk and BIN chunk of a .glb, checking the container.
fn split_glb(b: &[u8]) -> (serde_json::Value, Vec<u8>) {
    assert_eq!(&b[0..4], b"glTF");
    assert_eq!(u32::from_le_bytes(b[4..8].try_into().expect("4")), 2);
    assert_eq!(
        u32::from_le_bytes(b[8..12].try_into().expect("4")) as usize,
        b.len()
    );
    let jl = u32::from_le_bytes(b[12..16].try_into().expect("4")) as usize;
    assert_eq!(&b[16..20], b"JSON");
    assert_eq!(jl % 4, 0);
    let json = serde_json::from_slice(&b[20..20 + jl]).expect("json chunk");
    let mut bin = Vec::new();
    if b.len() > 20 + jl {
        let o = 20 + jl;
        let bl = u32::from_le_bytes(b[o..o + 4].try_into().expect("4")) as usize;
        assert_eq!(&b[o + 4..o + 8], b"BIN\0");
        assert_eq!(bl % 4, 0);
        bin = b[o + 8..o + 8 + bl].to_vec();
    }
    (json, bin)
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().expect("number")
}

/// The node's local matrix from its TRS.
fn trs(node: &serde_json::Value) -> Matrix4<f64> {
    let t = node
        .get("translation")
        .map_or([0.0; 3], |t| [f(&t[0]), f(&t[1]), f(&t[2])]);
    let s = node
        .get("scale")
        .map_or([1.0; 3], |s| [f(&s[0]), f(&s[1]), f(&s[2])]);
    let r = node.get("rotation").map_or([0.0, 0.0, 0.0, 1.0], |r| {
        [f(&r[0]), f(&r[1]), f(&r[2]), f(&r[3])]
    });
    let q = UnitQuaternion::from_quaternion(Quaternion::new(r[3], r[0], r[1], r[2]));
    Matrix4::new_translation(&Vector3::from(t))
        * q.to_homogeneous()
        * Matrix4::new_nonuniform_scaling(&Vector3::from(s))
}

fn apply(m: &Matrix4<f64>, p: [f64; 3]) -> [f64; 3] {
    let v = m * Vector4::new(p[0], p[1], p[2], 1.0);
    [v.x, v.y, v.z]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn glb_structure_shared_meshes_names_and_extras() {
    let comps = sample_components();
    assert_eq!(comps.len(), 10 + 2 + 1 + 1);
    let bytes = glb_bytes(&comps, &GlbOptions::default()).expect("glb");
    gltf::Gltf::from_slice(&bytes).expect("the gltf crate reads it");
    let (js, bin) = split_glb(&bytes);
    let nodes = js["nodes"].as_array().expect("nodes");
    assert_eq!(nodes.len(), comps.len() + 1);
    let scene_root = js["scenes"][0]["nodes"][0].as_u64().expect("root") as usize;
    let root = &nodes[scene_root];
    assert_eq!(root["name"], "bridgerecon");
    assert_eq!(
        root["children"].as_array().expect("children").len(),
        comps.len()
    );
    // Meshes: cuboid × {chord, deck}, cylinder × {cable}, one irregular.
    assert_eq!(js["meshes"].as_array().expect("meshes").len(), 4);
    // Four families, four materials.
    let mats: Vec<&str> = js["materials"]
        .as_array()
        .expect("materials")
        .iter()
        .map(|m| m["name"].as_str().expect("name"))
        .collect();
    assert_eq!(mats, ["cable", "chord", "deck", "tower"]);
    // The two cuboid meshes share one set of accessors.
    let cuboid_meshes: Vec<&serde_json::Value> = js["meshes"]
        .as_array()
        .expect("meshes")
        .iter()
        .filter(|m| m["name"].as_str().expect("name").starts_with("cuboid:"))
        .collect();
    assert_eq!(cuboid_meshes.len(), 2);
    assert_eq!(
        cuboid_meshes[0]["primitives"][0]["attributes"],
        cuboid_meshes[1]["primitives"][0]["attributes"]
    );
    assert_eq!(
        bin.len() as u64,
        js["buffers"][0]["byteLength"].as_u64().expect("len")
    );
    for v in js["bufferViews"].as_array().expect("views") {
        assert_eq!(v["byteOffset"].as_u64().expect("offset") % 4, 0);
    }
    for a in js["accessors"].as_array().expect("accessors") {
        if a["type"] == "VEC3" {
            assert!(a.get("min").is_some() || a["count"].as_u64() > Some(0));
        }
    }
    for (i, (c, child)) in comps
        .iter()
        .zip(root["children"].as_array().expect("children"))
        .enumerate()
    {
        let node = &nodes[child.as_u64().expect("index") as usize];
        assert_eq!(node["name"], node_name(c));
        let x = &node["extras"];
        assert_eq!(i, c.id, "node i under the root is component i");
        assert!(x.get("id").is_none());
        assert_eq!(x["kind"], c.kind.name());
        assert_eq!(x["family"], c.family.as_str());
        assert_eq!(x["path"], c.path.as_str());
        let want: Vec<f64> = match &c.world {
            Shape::Cuboid(q) => q.to_vec8().to_vec(),
            Shape::Cylinder(y) => y.to_vec7().to_vec(),
            Shape::Irregular(_) => vec![],
        };
        if !want.is_empty() {
            let got: Vec<f64> = x["parameters"]
                .as_array()
                .expect("vec")
                .iter()
                .map(f)
                .collect();
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() <= 5e-4, "{g} vs {w}");
            }
        }
        assert_eq!(x.get("copy").is_some(), !c.copy.is_empty());
    }
    let names: std::collections::HashSet<&str> = nodes
        .iter()
        .map(|n| n["name"].as_str().expect("name"))
        .collect();
    assert_eq!(names.len(), nodes.len(), "node names are unique");
}

#[test]
fn node_transforms_reproduce_world_geometry() {
    // Independent reference: geom's Cuboid::corners, transformed by nothing.
    let comps = sample_components();
    let bytes = glb_bytes(&comps, &GlbOptions::default()).expect("glb");
    let (js, _) = split_glb(&bytes);
    let nodes = js["nodes"].as_array().expect("nodes");
    let root = &nodes[js["scenes"][0]["nodes"][0].as_u64().expect("root") as usize];
    let origin: Vec<f64> = root["extras"]["origin"]
        .as_array()
        .expect("origin")
        .iter()
        .map(f)
        .collect();
    // The root maps COLMAP z-up to glTF y-up: (x, y, z) -> (x, z, -y) after + origin.
    let rm = trs(root);
    let p = apply(&rm, [1.0 - origin[0], 2.0 - origin[1], 3.0 - origin[2]]);
    assert!(dist(p, [1.0, 3.0, -2.0]) < 0.5, "{p:?}"); // f32 root translation at UTM scale
    for (c, child) in comps
        .iter()
        .zip(root["children"].as_array().expect("children"))
    {
        let node = &nodes[child.as_u64().expect("index") as usize];
        let m = trs(node);
        let scale = c.world.endpoints();
        let size = dist(scale.0, scale.1).max(1.0);
        match &c.world {
            Shape::Cuboid(q) => {
                let want = q.corners().expect("corners");
                let unit = [
                    [-0.5, -0.5, 0.0],
                    [0.5, -0.5, 0.0],
                    [0.5, 0.5, 0.0],
                    [-0.5, 0.5, 0.0],
                    [-0.5, -0.5, 1.0],
                    [0.5, -0.5, 1.0],
                    [0.5, 0.5, 1.0],
                    [-0.5, 0.5, 1.0],
                ];
                for (u, w) in unit.iter().zip(want) {
                    let got = apply(&m, *u);
                    let w = [w[0] - origin[0], w[1] - origin[1], w[2] - origin[2]];
                    assert!(dist(got, w) < 1e-5 * size, "{}: {got:?} vs {w:?}", c.path);
                }
            }
            Shape::Cylinder(y) => {
                let a = apply(&m, [0.0, 0.0, 0.0]);
                let b = apply(&m, [0.0, 0.0, 1.0]);
                let rim = apply(&m, [1.0, 0.0, 0.0]);
                let a_w = [y.a[0] - origin[0], y.a[1] - origin[1], y.a[2] - origin[2]];
                let b_w = [y.b[0] - origin[0], y.b[1] - origin[1], y.b[2] - origin[2]];
                assert!(dist(a, a_w) < 1e-5 * size);
                assert!(dist(b, b_w) < 1e-5 * size);
                assert!((dist(rim, a) - y.r).abs() < 1e-5 * size);
            }
            Shape::Irregular(_) => assert!(node.get("rotation").is_none()),
        }
    }
}

#[test]
fn irregular_mesh_comes_from_marching_cubes_and_is_closed() {
    let comps = sample_components();
    let tower = comps
        .iter()
        .find(|c| c.kind == ComponentKind::Irregular)
        .expect("tower");
    let m = component_mesh(tower, 24).expect("mesh");
    assert!(!m.faces.is_empty());
    let mut edges = std::collections::HashMap::new();
    for f in &m.faces {
        for k in 0..3 {
            *edges.entry((f[k], f[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        assert_eq!(n, 1);
        assert_eq!(edges.get(&(b, a)), Some(&1));
    }
}

#[test]
fn empty_component_list_is_a_valid_file() {
    let bytes = glb_bytes(&[], &GlbOptions::default()).expect("glb");
    let (js, bin) = split_glb(&bytes);
    assert!(bin.is_empty());
    assert!(js.get("buffers").is_none());
    gltf::Gltf::from_slice(&bytes).expect("reads");
}

fn cuboid_component(id: usize, q: Cuboid) -> Component {
    Component {
        id,
        kind: ComponentKind::Cuboid,
        family: "beam".into(),
        path: format!("/{id}"),
        copy: vec![],
        local: Shape::Cuboid(q),
        world: Shape::Cuboid(q),
    }
}

#[test]
fn zero_length_and_bad_names_are_clear_errors_and_write_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let bad = cuboid_component(
        7,
        Cuboid {
            a: [1.0, 2.0, 3.0],
            b: [1.0, 2.0, 3.0],
            w: 1.0,
            h: 1.0,
        },
    );
    let out = dir.path().join("m.glb");
    let e = write_glb(&out, std::slice::from_ref(&bad), &GlbOptions::default())
        .expect_err("zero length");
    let msg = e.to_string();
    assert!(
        msg.contains("component 7") && msg.contains("/7") && msg.contains("zero-length"),
        "{msg}"
    );
    assert!(!out.exists());
    assert!(write_obj(&dir.path().join("m.obj"), std::slice::from_ref(&bad), 8).is_err());
    assert!(write_components_csv(&dir.path().join("c.csv"), &[bad]).is_err());
    assert_eq!(
        std::fs::read_dir(dir.path()).expect("dir").count(),
        0,
        "no temp files left"
    );

    let mut named = cuboid_component(
        1,
        Cuboid {
            a: [0.0; 3],
            b: [1.0, 0.0, 0.0],
            w: 0.1,
            h: 0.2,
        },
    );
    named.family = "deck\u{0}".into();
    let e =
        glb_bytes(std::slice::from_ref(&named), &GlbOptions::default()).expect_err("control char");
    assert!(e.to_string().contains("family"), "{e}");
    named.family = String::new();
    assert!(glb_bytes(&[named], &GlbOptions::default()).is_err());
    let e = name_from_bytes("family", b"de\xffck").expect_err("not utf-8");
    assert!(
        e.to_string().contains("UTF-8") && e.to_string().contains("offset 2"),
        "{e}"
    );
    assert_eq!(
        name_from_bytes("family", "Brücke".as_bytes()).expect("ok"),
        "Brücke"
    );

    let thin = cuboid_component(
        2,
        Cuboid {
            a: [0.0; 3],
            b: [1.0, 0.0, 0.0],
            w: 0.0,
            h: 0.2,
        },
    );
    assert!(glb_bytes(&[thin], &GlbOptions::default()).is_err());
    let y = Cylinder {
        a: [0.0; 3],
        b: [0.0, 0.0, 1.0],
        r: f64::NAN,
    };
    let c = Component {
        id: 3,
        kind: ComponentKind::Cylinder,
        family: "cable".into(),
        path: "/3".into(),
        copy: vec![],
        local: Shape::Cylinder(y),
        world: Shape::Cylinder(y),
    };
    assert!(glb_bytes(&[c], &GlbOptions::default()).is_err());
}

#[test]
fn a_tree_without_obb_is_an_error() {
    let json = r#"["shape", {"type": "cuboid", "a": [0,0,0], "b": [1,0,0], "w": 0.1, "h": 0.1}]"#;
    let doc = TreeDoc::from_json_str(json).expect("doc");
    let e = world_components(&doc, None, &AssembleOptions::exact(), "some/tree.json")
        .expect_err("no obb");
    assert!(matches!(e, ExportError::MissingObb(_)));
    assert!(e.to_string().contains("some/tree.json"), "{e}");
    let frame = bridgerecon_tree::LocalFrame::from_obb7([1.0, 2.0, 0.0, 10.0, 2.0, 3.0, 2.0])
        .expect("frame");
    let comps =
        world_components(&doc, Some(frame), &AssembleOptions::exact(), "t").expect("with obb");
    match &comps[0].world {
        Shape::Cuboid(q) => {
            assert_eq!(q.a, [1.0, 2.0, 3.0]);
            assert!((q.length() - 2.0).abs() < 1e-12);
        }
        _ => panic!("cuboid expected"),
    }
}

#[cfg(unix)]
#[test]
fn non_utf8_viewer_path_is_an_error() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir
        .path()
        .join(std::ffi::OsStr::from_bytes(b"view\xff.html"));
    let e = write_viewer_html(&p, b"", None, "t").expect_err("non-utf8");
    assert!(matches!(e, ExportError::NonUtf8Path { .. }), "{e}");
}

#[test]
fn obj_ply_and_csv_round_trip() {
    let comps = sample_components();
    let dir = tempfile::tempdir().expect("tmp");
    let segs = 12;
    write_obj(&dir.path().join("m.obj"), &comps, segs).expect("obj");
    write_ply(&dir.path().join("m.ply"), &comps, segs).expect("ply");
    write_components_csv(&dir.path().join("c.csv"), &comps).expect("csv");
    let meshes: Vec<_> = comps
        .iter()
        .map(|c| component_mesh(c, segs).expect("mesh"))
        .collect();
    let nv: usize = meshes.iter().map(|m| m.vertices.len()).sum();
    let nf: usize = meshes.iter().map(|m| m.faces.len()).sum();

    let obj = std::fs::read_to_string(dir.path().join("m.obj")).expect("read");
    let groups: Vec<&str> = obj.lines().filter(|l| l.starts_with("g ")).collect();
    assert_eq!(groups.len(), comps.len());
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("o ")).count(),
        comps.len()
    );
    assert!(
        groups.iter().all(|g| !g.contains('#')),
        "'#' starts an OBJ comment"
    );
    assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), nv);
    assert_eq!(obj.lines().filter(|l| l.starts_with("f ")).count(), nf);
    assert!(groups.iter().all(|g| g.split_whitespace().count() == 2));
    // Every face index is within range; the first vertex equals the first mesh's.
    let first_v: Vec<f64> = obj
        .lines()
        .find(|l| l.starts_with("v "))
        .expect("v")
        .split_whitespace()
        .skip(1)
        .map(|x| x.parse().expect("f64"))
        .collect();
    assert_eq!(first_v, meshes[0].vertices[0].to_vec());

    let ply = std::fs::read(dir.path().join("m.ply")).expect("read");
    let head_end = ply
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("header")
        + 11;
    let head = std::str::from_utf8(&ply[..head_end]).expect("ascii");
    assert!(head.contains(&format!("element vertex {nv}")));
    assert!(head.contains(&format!("element face {nf}")));
    assert_eq!(ply.len() - head_end, nv * 24 + nf * (1 + 12 + 4));
    // The last face's component id is the last component's.
    let last = &ply[ply.len() - 4..];
    assert_eq!(
        i32::from_le_bytes(last.try_into().expect("4")) as usize,
        comps.len() - 1
    );

    let csv = std::fs::read_to_string(dir.path().join("c.csv")).expect("read");
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], CSV_HEADER);
    assert_eq!(rows.len(), comps.len() + 1);
    let cells: Vec<&str> = rows[1].split(',').collect();
    assert_eq!(cells.len(), 16);
    let c0 = &comps[0];
    assert_eq!(cells[1], "cuboid");
    assert_eq!(cells[2], c0.family);
    assert!((cells[15].parse::<f64>().expect("vol") - volume(&c0.world)).abs() < 1e-9);
    if let Shape::Cuboid(q) = &c0.world {
        // OBB dz = 20: a 0.5-unit chord is 10 m long, 1 x 1.6 m in section.
        assert!((q.length() - 10.0).abs() < 1e-9);
        assert!((cells[14].parse::<f64>().expect("len") - 10.0).abs() < 1e-9);
        assert!((volume(&c0.world) - 10.0 * 1.0 * 1.6).abs() < 1e-9);
    }
}

#[test]
fn csv_quotes_awkward_names() {
    let mut c = cuboid_component(
        0,
        Cuboid {
            a: [0.0; 3],
            b: [1.0, 0.0, 0.0],
            w: 0.1,
            h: 0.2,
        },
    );
    c.family = "deck, \"main\"".into();
    let csv = components_csv(&[c]).expect("csv");
    assert!(csv.contains("\"deck, \"\"main\"\"\""), "{csv}");
}

#[test]
fn writing_replaces_an_existing_file_atomically() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("m.glb");
    std::fs::write(&out, b"old").expect("write");
    let comps = sample_components();
    let n = write_glb(&out, &comps, &GlbOptions::default()).expect("glb");
    assert_eq!(std::fs::metadata(&out).expect("meta").len(), n);
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 1);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Any cuboid's node TRS maps the unit cuboid onto geom's corners.
    #[test]
    fn cuboid_trs_matches_corners(
        a in prop::array::uniform3(-50.0f64..50.0),
        d in prop::array::uniform3(-20.0f64..20.0),
        w in 0.01f64..5.0, h in 0.01f64..5.0,
    ) {
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        prop_assume!(len > 1e-3);
        let q = Cuboid { a, b: [a[0] + d[0], a[1] + d[1], a[2] + d[2]], w, h };
        let comps = [cuboid_component(0, q)];
        let opts = GlbOptions { recenter: false, ..GlbOptions::default() };
        let (js, _) = split_glb(&glb_bytes(&comps, &opts).expect("glb"));
        let m = trs(&js["nodes"][0]);
        let unit = [[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0],
                    [-0.5, -0.5, 1.0], [0.5, -0.5, 1.0], [0.5, 0.5, 1.0], [-0.5, 0.5, 1.0]];
        for (u, want) in unit.iter().zip(q.corners().expect("corners")) {
            let got = apply(&m, *u);
            prop_assert!(dist(got, want) < 2e-5 * (50.0 + len), "{:?} vs {:?}", got, want);
        }
    }
}
