//! One synthetic sample: bridge, sensors, dense and sparse clouds, renders.
//!
//! [`generate_sample`] is pure and in memory (same seed and options → same bytes);
//! [`crate::write_workspace`] writes it as a COLMAP workspace with `labels/`.

use crate::bridge::{build_bridge, shape_mesh, Bridge, Placement};
use crate::params::BridgeParams;
use crate::render::{pinhole_for, render_pinhole, resample, undistort_map, PinholeBuffer, Scene};
use crate::rig::{random_camera, uav_poses, RigOptions};
use crate::terrain::{hash, Terrain};
use crate::vecmath::{add, cross, dist, normalize, scale, sub, V3};
use crate::{Result, SynthError};
use bridgerecon_geom::camera::Camera;
use bridgerecon_geom::colmap::{Image, ModelFormat, Point2D, Point3D, Reconstruction};
use bridgerecon_geom::{PointCloud, TriMesh};
use bridgerecon_tree::{assemble, AssembleOptions, Component};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Which split of the data a sample belongs to: the three draw from disjoint seed
/// streams (a test bridge is never a training bridge) and differ in defaults.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    Train,
    Test,
    Demo,
}

impl Preset {
    fn stream(self) -> u64 {
        match self {
            Preset::Train => 0x7472_6169_6e00_0000,
            Preset::Test => 0x7465_7374_0000_0000,
            Preset::Demo => 0x6465_6d6f_0000_0000,
        }
    }
    /// `"train"`, `"test"` or `"demo"`.
    pub fn parse(s: &str) -> Result<Preset> {
        match s {
            "train" => Ok(Preset::Train),
            "test" => Ok(Preset::Test),
            "demo" => Ok(Preset::Demo),
            o => Err(SynthError::Invalid(format!(
                "unknown preset {o:?} (train, test or demo)"
            ))),
        }
    }
}

/// Options of one sample (and of a dataset).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SynthOptions {
    pub preset: Preset,
    /// Image size `(width, height)`, pixels.
    pub image_size: (u32, u32),
    /// Number of views of the rig (= images written).
    pub views: usize,
    /// Bridge surface samples drawn before visibility, density and holes thin them.
    pub dense_samples: usize,
    /// Terrain points per kept bridge point (the paper: about 6).
    pub terrain_ratio: f64,
    /// Fraction of far outliers (of all dense points).
    pub outlier_fraction: f64,
    /// Target number of sparse `points3D`.
    pub sparse_points: usize,
    /// Tower occupancy grid cells per axis.
    pub tower_resolution: usize,
    /// Visibility depth maps `(width, height)` for the dense cloud.
    pub visibility_size: (usize, usize),
    /// Relative MVS noise: σ = `noise_rel` × distance to the nearest camera (+ 2 cm).
    pub noise_rel: f64,
    /// Terrain mesh cells per side (renders).
    pub terrain_cells: usize,
    /// Sparse model encoding written to `sparse/0/`.
    pub sparse_format: SparseFormat,
    pub rig: RigOptions,
}

/// `sparse/0/` encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SparseFormat {
    Text,
    Binary,
}

impl SynthOptions {
    /// The defaults of a preset: `train` and `test` write 24 views at 1024 × 768
    /// with ~300k dense samples; `demo` the same with a binary sparse model.
    pub fn preset(preset: Preset) -> SynthOptions {
        SynthOptions {
            preset,
            image_size: (1024, 768),
            views: 24,
            dense_samples: 300_000,
            terrain_ratio: 6.0,
            outlier_fraction: 0.002,
            sparse_points: 12_000,
            tower_resolution: 32,
            visibility_size: (400, 300),
            noise_rel: 3e-4,
            terrain_cells: 128,
            sparse_format: if preset == Preset::Demo {
                SparseFormat::Binary
            } else {
                SparseFormat::Text
            },
            rig: RigOptions::default(),
        }
    }
    /// Tiny sizes for tests: 6 views of 96 × 72, 20k dense samples, 16³ towers.
    pub fn tiny() -> SynthOptions {
        SynthOptions {
            image_size: (96, 72),
            views: 6,
            dense_samples: 20_000,
            sparse_points: 1500,
            tower_resolution: 16,
            visibility_size: (160, 120),
            terrain_cells: 48,
            ..SynthOptions::preset(Preset::Test)
        }
    }
    fn check(&self) -> Result<()> {
        if self.image_size.0 == 0
            || self.image_size.1 == 0
            || self.views < 2
            || self.tower_resolution == 0
        {
            return Err(SynthError::Invalid(format!(
                "need a non-empty image size, at least 2 views and a tower resolution >= 1, got {:?}, {} views, {}",
                self.image_size, self.views, self.tower_resolution
            )));
        }
        Ok(())
    }
}

/// Where a dense point comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PointSource {
    Bridge,
    Terrain,
    Water,
    Clutter,
    Outlier,
}

/// One generated sample, everything in memory, world frame unless said otherwise.
#[derive(Debug, Clone)]
pub struct Sample {
    pub seed: u64,
    pub bridge: Bridge,
    /// The tree assembled by `bridgerecon_tree::assemble` (exact, no merging).
    pub components: Vec<Component>,
    /// The ground-truth bridge mesh (towers with their true meshes), world frame.
    pub gt_mesh: TriMesh,
    /// Noise-free bridge surface samples, world frame.
    pub gt_points: Vec<V3>,
    /// The MVS-like dense cloud (`dense/fused.ply`), with colours.
    pub dense: PointCloud,
    /// Source of every dense point.
    pub dense_source: Vec<PointSource>,
    /// For bridge points: the noise-free surface point it came from and its noise σ.
    pub dense_truth: Vec<Option<(V3, f64)>>,
    /// Cameras, posed images with keypoints, and `points3D`.
    pub reconstruction: Reconstruction,
    /// Grey renders, one per image in id order, row-major `height × width`.
    pub renders: Vec<Vec<u8>>,
    pub options: SynthOptions,
}

fn normal01(rng: &mut ChaCha8Rng) -> f64 {
    Normal::new(0.0, 1.0).map(|n| n.sample(rng)).unwrap_or(0.0)
}

/// Area-weighted surface samples: `(point, triangle)`.
fn sample_triangles(tris: &[[V3; 3]], n: usize, rng: &mut ChaCha8Rng) -> Vec<(V3, usize)> {
    let mut cum = Vec::with_capacity(tris.len());
    let mut acc = 0.0;
    for t in tris {
        acc += 0.5 * crate::vecmath::norm(cross(sub(t[1], t[0]), sub(t[2], t[0])));
        cum.push(acc);
    }
    if acc <= 0.0 {
        return Vec::new();
    }
    (0..n)
        .map(|_| {
            let r = rng.random_range(0.0..acc);
            let k = cum.partition_point(|&c| c < r).min(tris.len() - 1);
            let (mut u, mut v) = (rng.random_range(0.0..1.0f64), rng.random_range(0.0..1.0f64));
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            let t = tris[k];
            (
                add(
                    t[0],
                    add(scale(sub(t[1], t[0]), u), scale(sub(t[2], t[0]), v)),
                ),
                k,
            )
        })
        .collect()
}

/// An image pose with its rotation matrix precomputed (row-major) and its centre.
pub(crate) struct Pose {
    r: [[f64; 3]; 3],
    t: V3,
    c: V3,
}

impl Pose {
    pub(crate) fn new(img: &Image) -> Pose {
        let m = img.rotation();
        Pose {
            r: [
                [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
                [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
                [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
            ],
            t: img.tvec,
            c: img.center(),
        }
    }
    fn to_cam(&self, p: V3) -> V3 {
        let r = &self.r;
        [
            r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + self.t[0],
            r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + self.t[1],
            r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + self.t[2],
        ]
    }
}

/// The world cameras that see `p`: visibility by depth map and inside the distorted
/// image. Returns `(image index, distance)`.
fn seen_by(p: V3, poses: &[Pose], cam: &Camera, vis: &[PinholeBuffer]) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    for (k, (pose, buf)) in poses.iter().zip(vis).enumerate() {
        let pc = pose.to_cam(p);
        if pc[2] <= 0.5 {
            continue;
        }
        let Some(q) = buf.project(pc) else { continue };
        let Some(d) = buf.depth_at(q) else { continue };
        // tolerance: 1.5 % of the depth (a pixel's footprint at grazing angles) + 0.5 m
        if pc[2] > d as f64 * 1.015 + 0.5 {
            continue;
        }
        let Some(px) = cam.cam_to_pixel(pc) else {
            continue;
        };
        if px[0] >= 0.0 && px[1] >= 0.0 && px[0] < cam.width as f64 && px[1] < cam.height as f64 {
            out.push((k, dist(p, pose.c)));
        }
    }
    out
}

fn albedo(family: &str) -> f32 {
    match family {
        "cable" | "hanger" => 0.92,
        "main_cable" => 0.85,
        "anchorage" => 0.6,
        "tower" => 0.78,
        "pier" | "pier_cap" | "abutment" => 0.7,
        "floor_beam" | "lateral_bracing" => 0.55,
        "box_girder" => 0.72,
        _ => 0.66,
    }
}

fn sky(level: f32, grad: f32, height: usize) -> impl Fn(usize, usize) -> f32 {
    move |_i, j| (level + grad * (j as f32 / height.max(1) as f32)).clamp(0.0, 1.0)
}

/// The bridge parameters sample `seed` of `preset` gets (the first draw of its
/// generator), without building anything.
pub fn sample_params(seed: u64, preset: Preset) -> BridgeParams {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ preset.stream());
    BridgeParams::sample(&mut rng)
}

/// Generates one sample. Same `seed` and `opts`, same sample (bit for bit).
pub fn generate_sample(seed: u64, opts: &SynthOptions) -> Result<Sample> {
    opts.check()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ opts.preset.stream());
    let params = BridgeParams::sample(&mut rng);
    let place = Placement {
        tx: rng.random_range(-200.0..200.0),
        ty: rng.random_range(-200.0..200.0),
        rz: rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        ground_z: rng.random_range(0.0..300.0),
        tower_resolution: opts.tower_resolution,
    };
    let bridge = build_bridge(&params, &place)?;
    let components = assemble(&bridge.tree, &bridge.frame, &AssembleOptions::exact())
        .map_err(|e| SynthError::tree("assembling the ground-truth tree", e))?;
    let m2w = bridge
        .frame
        .to_world_affine()
        .compose(&bridge.metre_to_local);
    let to_world = |q: V3| m2w.apply(q);

    // sun: azimuth anywhere, elevation 20–70°
    let (az, el) = (
        rng.random_range(0.0..std::f64::consts::TAU),
        rng.random_range(20f64..70.0).to_radians(),
    );
    let sun = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
    let ambient = rng.random_range(0.25..0.45f32);

    // ground-truth mesh and the render scene
    let mut gt_mesh = TriMesh::default();
    let mut scene = Scene {
        texture: 0.6,
        ..Scene::default()
    };
    for m in &bridge.members {
        let mut mesh = shape_mesh(&m.shape, 8)?;
        for v in &mut mesh.vertices {
            *v = bridge.frame.to_world(*v);
        }
        scene.add_flat(&mesh.vertices, &mesh.faces, albedo(&m.family), sun, ambient);
        gt_mesh.append(&mesh);
        if let bridgerecon_tree::Shape::Cylinder(c) = &m.shape {
            let k = bridge.frame.dz;
            let ends = [bridge.frame.to_world(c.a), bridge.frame.to_world(c.b)];
            scene
                .lines
                .push((ends, c.r * k, albedo(&m.family) * (0.5 + 0.5 * ambient)));
        }
    }
    let n_bridge_tris = scene.tris.len();

    let layout_half = 0.5 * params.deck_length();
    let towers = params.tower_x();
    let (river_x, river_half) = match towers.len() {
        2 => (0.0, 0.3 * params.main_span),
        _ => (
            0.5 * params.main_span * if towers.len() == 1 { 0.5 } else { 1.0 },
            0.2 * params.main_span,
        ),
    };
    let terrain = Terrain::random(
        &mut rng,
        layout_half,
        params.deck_width,
        params.clearance,
        river_x,
        river_half,
    );
    let tex_seed = rng.random::<u64>();
    {
        let (v, f, alb) = terrain.mesh(opts.terrain_cells, tex_seed);
        let vw: Vec<V3> = v.iter().map(|&q| to_world(q)).collect();
        for tri in &f {
            let t = [
                vw[tri[0] as usize],
                vw[tri[1] as usize],
                vw[tri[2] as usize],
            ];
            let n = normalize(cross(sub(t[1], t[0]), sub(t[2], t[0])));
            let l = ambient + (1.0 - ambient) * crate::vecmath::dot(n, sun).abs() as f32;
            scene.tris.push(t);
            scene.shade.push([
                alb[tri[0] as usize] * l,
                alb[tri[1] as usize] * l,
                alb[tri[2] as usize] * l,
            ]);
        }
        for c in &terrain.clutter {
            let mut mesh = c
                .to_mesh()
                .map_err(|e| SynthError::geom("clutter box", e))?;
            for v in &mut mesh.vertices {
                *v = to_world(*v);
            }
            let a = rng.random_range(0.3..0.8f32);
            scene.add_flat(&mesh.vertices, &mesh.faces, a, sun, ambient);
        }
    }

    // cameras
    let (w, h) = opts.image_size;
    let camera = random_camera(&mut rng, w, h, opts.rig.hfov_deg)?;
    let images = uav_poses(&mut rng, &bridge, opts.views, &opts.rig)?;
    let vis_cam = camera.scaled(opts.visibility_size.0 as u64, opts.visibility_size.1 as u64);
    let vis: Vec<PinholeBuffer> = images
        .par_iter()
        .map(|img| {
            render_pinhole(
                &scene,
                img,
                vis_cam.intrinsics(),
                opts.visibility_size.0,
                opts.visibility_size.1,
            )
        })
        .collect();

    // dense bridge points
    let poses: Vec<Pose> = images.iter().map(Pose::new).collect();
    let bridge_tris = &scene.tris[..n_bridge_tris];
    let raw = sample_triangles(bridge_tris, opts.dense_samples, &mut rng);
    let gt_points: Vec<V3> = raw.iter().map(|r| r.0).collect();
    let seen: Vec<Vec<(usize, f64)>> = gt_points
        .par_iter()
        .map(|&p| seen_by(p, &poses, &camera, &vis))
        .collect();
    let d_near = seen
        .iter()
        .filter(|s| s.len() >= 2)
        .filter_map(|s| s.iter().map(|x| x.1).reduce(f64::min))
        .fold(f64::INFINITY, f64::min);
    let n_holes = rng.random_range(3..15usize);
    let holes: Vec<(V3, f64)> = (0..n_holes)
        .filter_map(|_| {
            let k = rng.random_range(0..gt_points.len().max(1));
            let r = rng.random_range(0.004..0.02) * params.deck_length();
            gt_points.get(k).map(|&p| (p, r))
        })
        .collect();
    let mut dense = PointCloud::default();
    let mut colors = Vec::new();
    let mut source = Vec::new();
    let mut truth = Vec::new();
    for (p, s) in gt_points.iter().zip(&seen) {
        let keep_draw = rng.random_range(0.0..1.0f64);
        let nz = [normal01(&mut rng), normal01(&mut rng), normal01(&mut rng)];
        if s.len() < 2 || holes.iter().any(|(c, r)| dist(*c, *p) < *r) {
            continue;
        }
        let d = s.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
        let keep = (d_near / d).powf(1.5).clamp(0.15, 1.0);
        if keep_draw >= keep {
            continue;
        }
        let sigma = opts.noise_rel * d + 0.02;
        dense.positions.push(add(*p, scale(nz, sigma)));
        let g = 150 + (hash(seed, dense.positions.len() as u64, 1) * 60.0) as u8;
        colors.push([g, g, g]);
        source.push(PointSource::Bridge);
        truth.push(Some((*p, sigma)));
    }
    let n_bridge_pts = dense.positions.len();

    // terrain, water, clutter, outliers
    let n_terrain = (opts.terrain_ratio * n_bridge_pts as f64) as usize;
    let mut t_count = 0;
    let mut guard = 0;
    while t_count < n_terrain && guard < 20 * n_terrain + 100 {
        guard += 1;
        let x = rng.random_range(terrain.x[0]..terrain.x[1]);
        let y = rng.random_range(terrain.y[0]..terrain.y[1]);
        let water = terrain.is_water(x, y);
        let keep = rng.random_range(0.0..1.0f64);
        let nz = normal01(&mut rng);
        if water && keep > 0.04 {
            continue;
        }
        let z = terrain.height(x, y) + 0.1 * nz;
        dense.positions.push(to_world([x, y, z]));
        let c = if water {
            [60, 80, 110]
        } else {
            [90 + (keep * 60.0) as u8, 110, 70]
        };
        colors.push(c);
        source.push(if water {
            PointSource::Water
        } else {
            PointSource::Terrain
        });
        truth.push(None);
        t_count += 1;
    }
    if !terrain.clutter.is_empty() {
        let n_clutter = n_terrain / 10;
        for _ in 0..n_clutter {
            let c = &terrain.clutter[rng.random_range(0..terrain.clutter.len())];
            let (u, v, s) = (
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(0.0..1.0),
            );
            let side = rng.random_range(0..5u8);
            let hz = c.b[2] - c.a[2];
            let (dx, dy, dz) = match side {
                0 => (u * c.w, v * c.h, hz),
                1 => (0.5 * c.w, u * c.h, s * hz),
                2 => (-0.5 * c.w, u * c.h, s * hz),
                3 => (u * c.w, 0.5 * c.h, s * hz),
                _ => (u * c.w, -0.5 * c.h, s * hz),
            };
            let nz = normal01(&mut rng) * 0.15;
            dense
                .positions
                .push(to_world([c.a[0] + dx + nz, c.a[1] + dy, c.a[2] + dz]));
            colors.push([120, 100, 90]);
            source.push(PointSource::Clutter);
            truth.push(None);
        }
    }
    let n_out = (opts.outlier_fraction * dense.positions.len() as f64) as usize;
    let top = params.clearance + params.deck_depth() + params.tower_height();
    for _ in 0..n_out {
        let q = [
            rng.random_range(1.5 * terrain.x[0]..1.5 * terrain.x[1]),
            rng.random_range(1.5 * terrain.y[0]..1.5 * terrain.y[1]),
            rng.random_range(-0.5 * top..2.5 * top),
        ];
        dense.positions.push(to_world(q));
        colors.push([200, 200, 200]);
        source.push(PointSource::Outlier);
        truth.push(None);
    }
    dense.colors = Some(colors);

    // sparse points3D: bridge points and ground points, tracks from visibility
    let mut recon = Reconstruction::default();
    recon.cameras.insert(camera.id, camera.clone());
    let mut imgs: Vec<Image> = images.clone();
    let n_sparse_b = opts.sparse_points / 2;
    let mut candidates: Vec<(V3, [u8; 3])> = Vec::new();
    for _ in 0..n_sparse_b.min(n_bridge_pts) {
        let k = rng.random_range(0..n_bridge_pts);
        if let Some(Some((p, _))) = truth.get(k) {
            let nz = [normal01(&mut rng), normal01(&mut rng), normal01(&mut rng)];
            candidates.push((add(*p, scale(nz, 0.05)), [180, 180, 180]));
        }
    }
    let n_ground = dense.positions.len() - n_bridge_pts;
    for _ in 0..(opts.sparse_points - n_sparse_b).min(n_ground) {
        let k = n_bridge_pts + rng.random_range(0..n_ground);
        if source[k] != PointSource::Outlier {
            candidates.push((dense.positions[k], [100, 110, 80]));
        }
    }
    let tracks: Vec<Vec<(usize, f64)>> = candidates
        .par_iter()
        .map(|(p, _)| seen_by(*p, &poses, &camera, &vis))
        .collect();
    let mut pid = 1u64;
    for ((p, rgb), tr) in candidates.iter().zip(&tracks) {
        if tr.len() < 2 {
            continue;
        }
        let mut track = Vec::with_capacity(tr.len());
        for &(k, _) in tr {
            let img = &mut imgs[k];
            let Some(px) = camera.cam_to_pixel(img.world_to_cam(*p)) else {
                continue;
            };
            track.push((img.id, img.points2d.len() as u32));
            img.points2d.push(Point2D {
                xy: px,
                point3d_id: Some(pid),
            });
        }
        recon.points3d.insert(
            pid,
            Point3D {
                xyz: *p,
                rgb: *rgb,
                error: 0.5,
                track,
            },
        );
        pid += 1;
    }
    for img in imgs {
        recon.images.insert(img.id, img);
    }

    // renders
    let (pin, pw, ph) = pinhole_for(&camera, 0.08);
    let map = undistort_map(&camera, pin);
    let sky_level = rng.random_range(0.55..0.95f32);
    let sky_grad = rng.random_range(-0.25..0.1f32);
    let noise_amp = rng.random_range(0.0..0.04f32);
    let bg = sky(sky_level, sky_grad, h as usize);
    let renders: Vec<Vec<u8>> = images
        .par_iter()
        .map(|img| {
            let buf = render_pinhole(&scene, img, pin, pw, ph);
            let g = resample(&buf, &map, w as usize, &bg);
            g.iter()
                .enumerate()
                .map(|(k, v)| {
                    let n = (hash(seed ^ img.id as u64, k as u64, 7) - 0.5) * 2.0 * noise_amp;
                    ((v + n).clamp(0.0, 1.0) * 255.0).round() as u8
                })
                .collect()
        })
        .collect();
    let _ = BTreeMap::<u8, u8>::new();
    let _ = ModelFormat::Text;

    Ok(Sample {
        seed,
        bridge,
        components,
        gt_mesh,
        gt_points,
        dense,
        dense_source: source,
        dense_truth: truth,
        reconstruction: recon,
        renders,
        options: opts.clone(),
    })
}
