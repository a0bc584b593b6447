//! Writes `docs/contact_sheet.png`: for several seeds, two renders and the dense
//! cloud seen from the side and from above (bridge points dark, terrain light).
//!
//! `cargo run --release -p bridgerecon-synth --example contact_sheet -- [OUT.png] [N]`

use bridgerecon_synth::{
    generate_sample, sample_params, Family, PointSource, Preset, SynthOptions,
};

const W: usize = 320;
const H: usize = 240;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args
        .first()
        .cloned()
        .unwrap_or_else(|| "docs/contact_sheet.png".into());
    let n: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(6);
    let cols = 4;
    let mut sheet = vec![255u8; (n as usize) * H * cols * W];
    let sw = cols * W;
    // one seed per family first, then the next seeds in order
    let fams = [
        Family::CableStayedTruss,
        Family::CableStayedBox,
        Family::SuspensionTruss,
        Family::SuspensionBox,
    ];
    let mut seeds: Vec<u64> = fams
        .iter()
        .filter_map(|f| (1..200u64).find(|&s| sample_params(s, Preset::Demo).family == *f))
        .collect();
    let mut next = 1;
    while (seeds.len() as u64) < n {
        if !seeds.contains(&next) {
            seeds.push(next);
        }
        next += 1;
    }
    for (row, &seed) in seeds.iter().enumerate().take(n as usize) {
        let row = row as u64;
        let opts = SynthOptions {
            image_size: (W as u32, H as u32),
            views: 12,
            dense_samples: 150_000,
            sparse_points: 0,
            ..SynthOptions::preset(Preset::Demo)
        };
        let s = generate_sample(seed, &opts)?;
        let p = &s.bridge.params;
        eprintln!(
            "row {row}: {:?}, {} towers {:?}, {:?} truss, {} planes {:?}, main span {:.0} m, {} components, {} dense points",
            p.family, p.towers, p.tower_shape, p.truss_type, p.cable_planes, p.arrangement, p.main_span, s.components.len(), s.dense.len()
        );
        let y0 = row as usize * H;
        // two renders: one flight-line view, one orbit view
        for (c, k) in [(0usize, s.renders.len() - 1), (1, 0)] {
            for j in 0..H {
                for i in 0..W {
                    sheet[(y0 + j) * sw + c * W + i] = s.renders[k][j * W + i];
                }
            }
        }
        // cloud: side (local x-z) and top (local x-y) views, same scale
        let f = &s.bridge.frame;
        let half_x = 0.5 * f.dx / f.dz * 1.15;
        let sc = (W as f64 - 8.0) / (2.0 * half_x);
        for (c, axis) in [(2usize, 2usize), (3, 1)] {
            for (pt, src) in s.dense.positions.iter().zip(&s.dense_source) {
                let q = f.to_local(*pt);
                let u = (q[0] * sc + W as f64 / 2.0) as i64;
                let v = (H as f64 / 2.0 - q[axis] * sc) as i64;
                if u < 0 || v < 0 || u >= W as i64 || v >= H as i64 {
                    continue;
                }
                let k = (y0 + v as usize) * sw + c * W + u as usize;
                let g = match src {
                    PointSource::Bridge => 0,
                    PointSource::Outlier => 90,
                    _ => 190,
                };
                sheet[k] = sheet[k].min(g);
            }
        }
        for j in 0..H {
            sheet[(y0 + j) * sw + 2 * W] = 0;
            sheet[(y0 + j) * sw + 3 * W] = 0;
        }
        for i in 0..sw {
            sheet[y0 * sw + i] = 0;
        }
    }
    let png = bridgerecon_synth::png_grey(
        &sheet,
        sw as u32,
        (n as usize * H) as u32,
        std::path::Path::new(&out),
    )?;
    std::fs::write(&out, png)?;
    eprintln!("wrote {out}");
    Ok(())
}
