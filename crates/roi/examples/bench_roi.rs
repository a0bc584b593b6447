//! Benchmark of the roi kernels at paper scale; prints a table.
//!
//! `cargo run --release -p bridgerecon-roi --example bench_roi [-- --points 7000000 --mask-points 1000000 --views 8 --size 1024]`
//!
//! Cloud: a 1M-point noisy bridge box surface plus 6M terrain points (paper §3: about
//! 1M bridge and 6M terrain points). Masks: 1M points into 8 OPENCV views of a
//! 4000 × 3000 camera, splatted directly at `size × size`. Each stage is run 3
//! times; the table shows the best and the median wall time.

use bridgerecon_geom::camera::{Camera, CameraModel};
use bridgerecon_geom::colmap::Image;
use bridgerecon_roi::{
    bird_view, front_view, sphere_filter, splat_masks, CameraView, ClassicalEstimator,
    EmptyViewPolicy, Obb7, RasterOptions,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn cloud(n: usize, bridge: &Obb7, seed: u64) -> Vec<[f64; 3]> {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let nb = n / 7;
    let mut pts = Vec::with_capacity(n);
    let d = [bridge.dx, bridge.dy, bridge.dz];
    for _ in 0..nb {
        let axis = r.random_range(0..3usize);
        let mut l = [0.0; 3];
        for (k, lk) in l.iter_mut().enumerate() {
            *lk = if k == axis {
                if r.random::<bool>() {
                    0.5 * d[k]
                } else {
                    -0.5 * d[k]
                }
            } else {
                (r.random::<f64>() - 0.5) * d[k]
            } + 0.02 * (r.random::<f64>() - 0.5);
        }
        pts.push(bridge.to_world(&[l[0] / d[2], l[1] / d[2], l[2] / d[2]]));
    }
    for _ in nb..n {
        let x = (r.random::<f64>() - 0.5) * 1200.0;
        let y = (r.random::<f64>() - 0.5) * 1200.0;
        let z = -30.0 + 5.0 * (0.01 * x).sin() * (0.013 * y).cos() + r.random::<f64>();
        pts.push([bridge.tx + x, bridge.ty + y, z]);
    }
    pts
}

/// Process CPU time (user + system), seconds, from /proc/self/stat (Linux; 0 elsewhere).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are fields 14, 15.
    let rest = s.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Best wall, median wall, and CPU time per run (divide by the thread count for the
/// wall time an idle machine would give), over 3 runs.
fn time<T>(f: impl Fn() -> T) -> (f64, f64, f64, T) {
    let mut ts = Vec::new();
    let mut out = None;
    let c0 = cpu_seconds();
    for _ in 0..3 {
        let t = Instant::now();
        let v = f();
        ts.push(t.elapsed().as_secs_f64());
        out = Some(v);
    }
    let cpu = (cpu_seconds() - c0) / 3.0;
    ts.sort_by(f64::total_cmp);
    match out {
        Some(v) => (ts[0], ts[1], cpu, v),
        None => unreachable!(),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n = arg("--points", 7_000_000);
    let nm = arg("--mask-points", 1_000_000);
    let nv = arg("--views", 8);
    let size = arg("--size", 1024);
    let bridge = Obb7 {
        tx: 1000.0,
        ty: 2000.0,
        rz: 0.35,
        dx: 400.0,
        dy: 24.0,
        tz: 20.0,
        dz: 40.0,
    };
    eprintln!("generating {n} points ...");
    let pts = cloud(n, &bridge, 1);
    let opts = RasterOptions {
        width: size,
        height: size,
        height_channel: true,
        log_density: false,
    };
    let mut rows: Vec<(String, f64, f64, f64, String)> = Vec::new();

    let (b, m, c, (sphere, kept)) = time(|| sphere_filter(&pts, 1.0).expect("sphere filter"));
    rows.push((
        "sphere filter".into(),
        b,
        m,
        c,
        format!("{n} -> {} points", kept.len()),
    ));
    let (b, m, c, bird) = time(|| bird_view(&kept, Some(&sphere), &opts).expect("bird view"));
    rows.push((
        format!("bird view {size}x{size} (+height)"),
        b,
        m,
        c,
        format!("{} points", bird.points_in_image),
    ));
    let fp = bridge.footprint();
    let r = sphere.radius();
    let zr = [sphere.center[2] - r, sphere.center[2] + r];
    let (b, m, c, front) = time(|| front_view(&kept, &fp, Some(zr), &opts).expect("front view"));
    rows.push((
        format!("front view {size}x{size} (+height)"),
        b,
        m,
        c,
        format!("{} points", front.points_in_image),
    ));
    let (b, m, c, crop) = time(|| bridge.crop(&kept));
    rows.push((
        "crop by Obb7".into(),
        b,
        m,
        c,
        format!("{} points", crop.len()),
    ));
    let (b, m, c, crop_all) = time(|| bridge.crop(&pts));
    rows.push((
        "crop by Obb7 (whole cloud)".into(),
        b,
        m,
        c,
        format!("{n} -> {} points", crop_all.len()),
    ));
    let (b, m, c, est) = time(|| {
        ClassicalEstimator::default()
            .estimate(&crop_all)
            .expect("estimate")
    });
    rows.push((
        "classical box (on the crop)".into(),
        b,
        m,
        c,
        format!("iou {:.4}", est.iou(&bridge).unwrap_or(0.0)),
    ));

    // Masks: nm points of the bridge, nv views on a ring.
    let mpts: Vec<[f64; 3]> = crop_all.iter().cycle().take(nm).copied().collect();
    let cam = Camera::new(
        1,
        CameraModel::OpenCv,
        4000,
        3000,
        vec![3000.0, 3000.0, 2000.0, 1500.0, -0.05, 0.01, 0.0005, -0.0003],
    )?;
    let views: Vec<CameraView> = (0..nv)
        .map(|i| {
            let a = i as f64 / nv as f64 * std::f64::consts::TAU;
            let c = [
                bridge.tx + 500.0 * a.cos(),
                bridge.ty + 500.0 * a.sin(),
                120.0,
            ];
            let img = Image::look_at(
                i as u32,
                1,
                format!("view{i}"),
                c,
                bridge.center(),
                [0.0, 0.0, 1.0],
            )
            .ok_or("pose")?;
            Ok(CameraView::from_colmap(&img, &cam)?)
        })
        .collect::<Result<_, Box<dyn std::error::Error>>>()?;
    let (b, m, c, set) =
        time(|| splat_masks(&mpts, &views, size, size, EmptyViewPolicy::Warn).expect("masks"));
    let vis: usize = set.masks.iter().map(|m| m.visible).sum();
    rows.push((
        format!("masks {nm} pts x {nv} views {size}x{size}"),
        b,
        m,
        c,
        format!("{vis} visible point-views"),
    ));

    println!("threads: {}", rayon::current_num_threads());
    println!("| stage | best wall (s) | median wall (s) | CPU per run (s) | note |");
    println!("|---|---:|---:|---:|---|");
    for (name, b, m, c, note) in rows {
        println!("| {name} | {b:.3} | {m:.3} | {c:.3} | {note} |");
    }
    Ok(())
}
