//! Property tests: every parser turns arbitrary or mutated bytes into a value or a
//! clear error naming the file — never a panic.

use bridgerecon_geom::camera::{Camera, CameraModel};
use bridgerecon_geom::colmap::{Image, Point2D, Point3D, Reconstruction};
use bridgerecon_geom::io::obj::parse_obj;
use bridgerecon_geom::io::ply::{
    parse_ply, write_ply_mesh, PlyEncoding, PlyScalar, PlyWriteOptions,
};
use bridgerecon_geom::TriMesh;
use proptest::prelude::*;
use std::path::Path;

fn valid_ply(enc: PlyEncoding) -> Vec<u8> {
    let d = tempfile::tempdir().expect("tmp");
    let p = d.path().join("m.ply");
    let m = TriMesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        faces: vec![[0, 1, 2], [0, 2, 3], [0, 3, 1]],
    };
    write_ply_mesh(
        &p,
        &m,
        PlyWriteOptions {
            encoding: enc,
            scalar: PlyScalar::F32,
        },
    )
    .expect("write");
    std::fs::read(&p).expect("read")
}

fn model() -> Reconstruction {
    let mut r = Reconstruction::default();
    r.cameras.insert(
        1,
        Camera::new(
            1,
            CameraModel::OpenCv,
            64,
            48,
            vec![50.0, 50.0, 32.0, 24.0, 0.01, 0.0, 0.0, 0.0],
        )
        .expect("cam"),
    );
    let mut im = Image::look_at(
        1,
        1,
        "a.png",
        [5.0, 0.0, 1.0],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
    )
    .expect("pose");
    im.points2d = vec![Point2D {
        xy: [1.0, 2.0],
        point3d_id: Some(1),
    }];
    r.images.insert(1, im);
    r.points3d.insert(
        1,
        Point3D {
            xyz: [0.0, 0.0, 0.0],
            rgb: [1, 2, 3],
            error: 0.1,
            track: vec![(1, 0)],
        },
    );
    r
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn ply_never_panics_on_random_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = parse_ply(Path::new("r.ply"), &bytes);
        let mut with_magic = b"ply\nformat binary_little_endian 1.0\n".to_vec();
        with_magic.extend_from_slice(&bytes);
        let _ = parse_ply(Path::new("r.ply"), &with_magic);
    }

    #[test]
    fn ply_mutations_parse_or_fail_cleanly(
        enc in prop_oneof![Just(PlyEncoding::Ascii), Just(PlyEncoding::BinaryLittleEndian), Just(PlyEncoding::BinaryBigEndian)],
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in any::<prop::sample::Index>(),
    ) {
        let mut b = valid_ply(enc);
        for (i, v) in &edits {
            let k = i.index(b.len());
            b[k] = *v;
        }
        let n = cut.index(b.len() + 1);
        for data in [&b[..], &b[..n]] {
            match parse_ply(Path::new("m.ply"), data) {
                Ok(d) => {
                    let nv = d.cloud.positions.len() as u32;
                    prop_assert!(d.faces.iter().all(|f| f.iter().all(|&k| k < nv)));
                    prop_assert!(d.cloud.positions.iter().all(|p| p.iter().all(|v| v.is_finite())));
                }
                Err(e) => prop_assert!(e.to_string().starts_with("m.ply"), "{e}"),
            }
        }
    }

    #[test]
    fn obj_never_panics(text in "[vf0-9 ./\\-\n#e]{0,200}") {
        if let Ok(m) = parse_obj(Path::new("r.obj"), &text) {
            prop_assert!(m.validate().is_ok());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn colmap_binary_mutations_parse_or_fail_cleanly(
        file in 0usize..3,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
    ) {
        let d = tempfile::tempdir().expect("tmp");
        model().write_binary(d.path()).expect("write");
        let name = ["cameras.bin", "images.bin", "points3D.bin"][file];
        let p = d.path().join(name);
        let mut b = std::fs::read(&p).expect("read");
        for (i, v) in &edits {
            let k = i.index(b.len());
            b[k] = *v;
        }
        let n = cut.index(b.len() + 1);
        for data in [&b[..], &b[..n]] {
            std::fs::write(&p, data).expect("write");
            if let Err(e) = Reconstruction::read(d.path()) {
                let m = e.to_string();
                prop_assert!(m.contains(".bin") || m.contains("camera"), "{m}");
            }
        }
    }

    #[test]
    fn colmap_text_mutations_parse_or_fail_cleanly(
        file in 0usize..3,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), "[ 0-9a-zA-Z.\\-\n#]"), 1..6),
    ) {
        let d = tempfile::tempdir().expect("tmp");
        model().write_text(d.path()).expect("write");
        let name = ["cameras.txt", "images.txt", "points3D.txt"][file];
        let p = d.path().join(name);
        let mut s = std::fs::read(&p).expect("read");
        for (i, v) in &edits {
            let k = i.index(s.len());
            s[k] = v.as_bytes()[0];
        }
        std::fs::write(&p, &s).expect("write");
        if let Err(e) = Reconstruction::read(d.path()) {
            let m = e.to_string();
            prop_assert!(m.contains(".txt") || m.contains("camera"), "{m}");
        }
    }
}
