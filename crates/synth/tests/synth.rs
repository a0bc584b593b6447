//! Proofs for bridgerecon-synth (issue 4): determinism, tree ↔ components,
//! dense points on the surfaces, masks, the written workspace, resuming.

use bridgerecon_geom::camera::Camera;
use bridgerecon_geom::colmap::Reconstruction;
use bridgerecon_synth::{
    build_bridge, generate_dataset, generate_sample, sample_dir, training_sample, write_workspace,
    BridgeParams, Placement, PointSource, SparseFormat, SynthOptions, TrainingOptions,
};
use bridgerecon_tree::{assemble, AssembleOptions, Shape};
use rand::SeedableRng;
use std::path::Path;

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p
                    .strip_prefix(dir)
                    .expect("prefix")
                    .to_string_lossy()
                    .into_owned();
                out.push((rel, std::fs::read(&p).expect("read")));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn same_seed_same_bytes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let opts = SynthOptions::tiny();
    for (k, seed) in [(0, 11u64), (1, 11), (2, 12)] {
        let s = generate_sample(seed, &opts).expect("sample");
        write_workspace(&s, &tmp.path().join(k.to_string())).expect("write");
    }
    let a = files(&tmp.path().join("0"));
    let b = files(&tmp.path().join("1"));
    let c = files(&tmp.path().join("2"));
    assert!(
        a.len() >= 10,
        "{:?}",
        a.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    assert_eq!(a, b, "same seed must give the same bytes");
    assert_ne!(a, c, "different seeds must differ");
    let t1 = training_sample(5, &tiny_training()).expect("training");
    let t2 = training_sample(5, &tiny_training()).expect("training");
    assert_eq!(t1.points, t2.points);
    assert_eq!(t1.tree_json, t2.tree_json);
    assert!(t1
        .views
        .iter()
        .zip(&t2.views)
        .all(|(x, y)| x.grey == y.grey && x.mask == y.mask));
}

fn tiny_training() -> TrainingOptions {
    TrainingOptions {
        size: 48,
        views: [4, 8],
        points: [4000, 8000],
        dense_samples: 8000,
        tower_resolution: 8,
        ..TrainingOptions::default()
    }
}

/// A shape as an order-insensitive key: family, kind, endpoints (unordered), sizes.
fn key(family: &str, s: &Shape) -> (String, Vec<f64>) {
    // endpoints in a fixed order, compared after rounding so that coordinates
    // equal up to the last bit (a copy's x computed as i·d·x̂ vs a loop's x) agree
    let r = |p: [f64; 3]| p.map(|x| (x * 1e6).round());
    let ends = |a: [f64; 3], b: [f64; 3]| {
        if r(a) <= r(b) {
            [a, b].concat()
        } else {
            [b, a].concat()
        }
    };
    let v = match s {
        Shape::Cuboid(c) => [ends(c.a, c.b), vec![c.w, c.h]].concat(),
        Shape::Cylinder(c) => [ends(c.a, c.b), vec![c.r]].concat(),
        Shape::Irregular(g) => {
            let mut k: Vec<[f64; 3]> = g.corners().to_vec();
            k.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
            k.concat()
        }
    };
    (family.to_string(), v)
}

fn same_multiset(
    a: &[(String, Vec<f64>)],
    b: &[(String, Vec<f64>)],
    tol: f64,
) -> Result<(), String> {
    if a.len() != b.len() {
        return Err(format!("{} components vs {} members", a.len(), b.len()));
    }
    let mut used = vec![false; b.len()];
    for (i, x) in a.iter().enumerate() {
        let hit = b.iter().enumerate().position(|(j, y)| {
            !used[j]
                && x.0 == y.0
                && x.1.len() == y.1.len()
                && x.1.iter().zip(&y.1).all(|(p, q)| (p - q).abs() <= tol)
        });
        match hit {
            Some(j) => used[j] = true,
            None => return Err(format!("component {i} {x:?} has no member")),
        }
    }
    Ok(())
}

fn check_tree_matches_members(seed: u64) -> Result<(), String> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let params = BridgeParams::sample(&mut rng);
    let place = Placement {
        tx: 10.0,
        ty: -5.0,
        rz: 0.3,
        ground_z: 50.0,
        tower_resolution: 4,
    };
    let b = build_bridge(&params, &place).map_err(|e| e.to_string())?;
    let comps =
        assemble(&b.tree, &b.frame, &AssembleOptions::exact()).map_err(|e| e.to_string())?;
    let a: Vec<_> = comps.iter().map(|c| key(&c.family, &c.local)).collect();
    let m: Vec<_> = b.members.iter().map(|c| key(&c.family, &c.shape)).collect();
    same_multiset(&a, &m, 1e-9).map_err(|e| format!("seed {seed} ({params:?}): {e}"))?;
    // the tree uses every kind of similar node where the bridge has the repetition
    let json = bridgerecon_tree::TreeDoc::new(b.tree.clone()).to_json_string();
    let kinds: &[&str] = &["translate1d", "translate2d", "reflect"];
    for t in kinds {
        if !json.contains(t) {
            return Err(format!("seed {seed}: no {t} node"));
        }
    }
    Ok(())
}

#[test]
fn tree_assembles_to_exactly_the_members() {
    // every tower shape, tower count and truss appears within these seeds
    let mut shapes = std::collections::BTreeSet::new();
    let mut decks = std::collections::BTreeSet::new();
    for seed in 0..48 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let p = BridgeParams::sample(&mut rng);
        shapes.insert(format!("{:?}", std::mem::discriminant(&p.tower_shape)));
        decks.insert(format!("{:?}", p.family));
        check_tree_matches_members(seed).expect("tree == members");
    }
    assert_eq!(shapes.len(), 5, "{shapes:?}");
    assert_eq!(decks.len(), 4, "{decks:?}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]
    #[test]
    fn tree_matches_members_for_any_seed(seed in 0u64..u64::MAX) {
        let r = check_tree_matches_members(seed);
        proptest::prop_assert!(r.is_ok(), "{:?}", r);
    }
}

/// Exact point–triangle distance: the plane when the foot is inside, else the
/// nearest of the three edges.
fn point_triangle_distance(p: [f64; 3], t: [[f64; 3]; 3]) -> f64 {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (e0, e1, v) = (sub(t[1], t[0]), sub(t[2], t[0]), sub(p, t[0]));
    let (a, b, c, d, e) = (
        dot(e0, e0),
        dot(e0, e1),
        dot(e1, e1),
        dot(e0, v),
        dot(e1, v),
    );
    let det = a * c - b * b;
    if det.abs() > 1e-18 {
        let (u, w) = ((c * d - b * e) / det, (a * e - b * d) / det);
        if u >= 0.0 && w >= 0.0 && u + w <= 1.0 {
            let q = [
                t[0][0] + u * e0[0] + w * e1[0],
                t[0][1] + u * e0[1] + w * e1[1],
                t[0][2] + u * e0[2] + w * e1[2],
            ];
            let r = sub(p, q);
            return dot(r, r).sqrt();
        }
    }
    let seg = |a: [f64; 3], b: [f64; 3]| {
        let ab = sub(b, a);
        let l = dot(ab, ab);
        let s = if l > 0.0 {
            (dot(sub(p, a), ab) / l).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let r = sub(p, [a[0] + s * ab[0], a[1] + s * ab[1], a[2] + s * ab[2]]);
        dot(r, r).sqrt()
    };
    seg(t[0], t[1]).min(seg(t[1], t[2])).min(seg(t[2], t[0]))
}

#[test]
fn dense_points_lie_on_the_surfaces_within_the_noise() {
    let s = generate_sample(3, &SynthOptions::tiny()).expect("sample");
    let m = &s.gt_mesh;
    let tris: Vec<[[f64; 3]; 3]> = m
        .faces
        .iter()
        .map(|f| {
            [
                m.vertices[f[0] as usize],
                m.vertices[f[1] as usize],
                m.vertices[f[2] as usize],
            ]
        })
        .collect();
    let bridge: Vec<usize> = (0..s.dense.len())
        .filter(|&i| s.dense_source[i] == PointSource::Bridge)
        .collect();
    assert!(bridge.len() > 500, "{}", bridge.len());
    let step = (bridge.len() / 60).max(1);
    for &i in bridge.iter().step_by(step) {
        let (truth, sigma) = s.dense_truth[i].expect("bridge points carry their truth");
        let p = s.dense.positions[i];
        // the source point is on the mesh, the noisy one within 5 sigma of it
        let d_truth = tris
            .iter()
            .map(|t| point_triangle_distance(truth, *t))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d_truth < 1e-6,
            "surface sample {i} is {d_truth} m off the mesh"
        );
        let d = tris
            .iter()
            .map(|t| point_triangle_distance(p, *t))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= 5.0 * sigma,
            "point {i}: {d} m from the mesh, sigma {sigma}"
        );
    }
    // terrain about 6x the bridge points, water sparse, some outliers
    let n_t = s
        .dense_source
        .iter()
        .filter(|x| **x == PointSource::Terrain)
        .count();
    let n_w = s
        .dense_source
        .iter()
        .filter(|x| **x == PointSource::Water)
        .count();
    assert!((n_t + n_w) as f64 >= 5.5 * bridge.len() as f64);
    assert!(n_w < n_t / 3);
    assert!(s.dense_source.contains(&PointSource::Outlier));
}

#[test]
fn every_cropped_point_lands_in_the_mask() {
    let opts = tiny_training();
    let t = training_sample(9, &opts).expect("training");
    let s = opts.size as usize;
    assert!((4..=8).contains(&t.views.len()));
    assert!((4000..=8000).contains(&t.points.len()));
    let f = bridgerecon_tree::LocalFrame::from_obb7(t.obb).expect("obb");
    for v in &t.views {
        let cam: &Camera = &v.camera;
        let mut inside = 0;
        for q in &t.points {
            let p = f.to_world([q[0] as f64, q[1] as f64, q[2] as f64]);
            let Some(px) = cam.cam_to_pixel(v.image.world_to_cam(p)) else {
                continue;
            };
            if px[0] >= 0.0 && px[1] >= 0.0 && px[0] < cam.width as f64 && px[1] < cam.height as f64
            {
                // the mask is S x S: the photograph's pixel scaled by S/W, S/H
                let u = (px[0] * s as f64 / cam.width as f64) as usize;
                let w = (px[1] * s as f64 / cam.height as f64) as usize;
                let k = w * s + u;
                assert_eq!(v.mask[k], 255, "point {q:?} at {px:?} is outside the mask");
                inside += 1;
            }
        }
        assert!(inside > 0);
        assert!(v.mask.contains(&0), "a mask must not be all foreground");
    }
}

#[test]
fn workspace_reads_back_and_reprojects() {
    let tmp = tempfile::tempdir().expect("tmp");
    for fmt in [SparseFormat::Text, SparseFormat::Binary] {
        let opts = SynthOptions {
            sparse_format: fmt,
            ..SynthOptions::tiny()
        };
        let s = generate_sample(4, &opts).expect("sample");
        let dir = tmp.path().join(format!("{fmt:?}"));
        write_workspace(&s, &dir).expect("write");
        let r = Reconstruction::read(&dir.join("sparse/0")).expect("read");
        assert_eq!(r.images.len(), opts.views);
        assert!(r.points3d.len() > 100);
        let mut worst: f64 = 0.0;
        for p in r.points3d.values() {
            assert!(p.track.len() >= 2);
            for &(img, k) in &p.track {
                let im = &r.images[&img];
                let cam = r.camera_of(im).expect("camera");
                let px = cam.cam_to_pixel(im.world_to_cam(p.xyz)).expect("in front");
                let ob = im.points2d[k as usize].xy;
                worst = worst.max((px[0] - ob[0]).hypot(px[1] - ob[1]));
                assert!(
                    px[0] >= 0.0
                        && px[1] >= 0.0
                        && px[0] < cam.width as f64
                        && px[1] < cam.height as f64
                );
            }
        }
        assert!(worst < 0.01, "{fmt:?}: worst reprojection {worst} px");
        for f in [
            "labels/tree.json",
            "labels/obb.json",
            "labels/components.json",
            "labels/gt_mesh.ply",
            "labels/gt_points.ply",
            "dense/fused.ply",
            "images/view_000.png",
        ] {
            assert!(dir.join(f).is_file(), "{f}");
        }
        let doc = bridgerecon_tree::TreeDoc::from_json_str(
            &std::fs::read_to_string(dir.join("labels/tree.json")).expect("tree"),
        )
        .expect("tree.json parses");
        assert_eq!(doc.root, s.bridge.tree);
    }
}

#[test]
fn dataset_resumes_and_never_leaves_half_samples() {
    let tmp = tempfile::tempdir().expect("tmp");
    let opts = SynthOptions {
        views: 3,
        dense_samples: 3000,
        sparse_points: 200,
        ..SynthOptions::tiny()
    };
    let n = generate_dataset(tmp.path(), 2, 7, &opts, &|_| {}).expect("dataset");
    assert_eq!(n, 2);
    let first = files(&sample_dir(tmp.path(), 0));
    std::fs::remove_dir_all(sample_dir(tmp.path(), 1)).expect("rm");
    std::fs::create_dir_all(tmp.path().join(".sample_000001.partial/images"))
        .expect("fake partial");
    let seen = std::sync::Mutex::new(Vec::new());
    let n = generate_dataset(tmp.path(), 2, 7, &opts, &|k| {
        seen.lock().expect("lock").push(k)
    })
    .expect("resume");
    assert_eq!(n, 1, "only the missing sample is written");
    assert_eq!(first, files(&sample_dir(tmp.path(), 0)));
    assert!(sample_dir(tmp.path(), 1).join("labels/tree.json").is_file());
    assert!(!tmp.path().join(".sample_000001.partial").exists());
    assert_eq!(seen.into_inner().expect("lock").len(), 2);
}

#[test]
fn shards_hold_the_training_samples_and_resume() {
    let tmp = tempfile::tempdir().expect("tmp");
    let opts = tiny_training();
    let n =
        bridgerecon_synth::generate_shards(tmp.path(), 3, 5, 2, &opts, &|_| {}).expect("shards");
    assert_eq!(n, 2);
    let bytes = std::fs::read(bridgerecon_synth::shard_path(tmp.path(), 1)).expect("shard");
    assert_eq!(&bytes[..8], bridgerecon_synth::SHARD_MAGIC);
    let h = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[16..16 + h]).expect("json");
    let samples = header["samples"].as_array().expect("samples");
    assert_eq!(samples.len(), 1, "the last shard holds the remainder");
    let t = training_sample(bridgerecon_synth::sample_seed(5, 2), &opts).expect("sample");
    let m = &samples[0]["points"];
    let off = 16 + h + m["offset"].as_u64().expect("offset") as usize;
    let first = f32::from_le_bytes(bytes[off..off + 4].try_into().expect("4 bytes"));
    assert_eq!(first, t.points[0][0]);
    assert_eq!(m["shape"][0].as_u64(), Some(t.points.len() as u64));
    assert_eq!(
        bridgerecon_synth::generate_shards(tmp.path(), 3, 5, 2, &opts, &|_| {}).expect("resume"),
        0
    );
}

#[test]
fn samples_do_not_depend_on_the_thread_count() {
    let opts = SynthOptions::tiny();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let a = one.install(|| generate_sample(8, &opts)).expect("sample");
    let b = generate_sample(8, &opts).expect("sample");
    assert_eq!(a.renders, b.renders);
    assert_eq!(a.dense, b.dense);
    assert_eq!(a.reconstruction, b.reconstruction);
}
