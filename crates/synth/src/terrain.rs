//! Random terrain around and under a bridge, in the bridge's metre frame (x along the
//! bridge, ground under the piers at `z = 0`).
//!
//! The height field is a flat corridor under the deck, hills away from it, a river
//! crossing under a main span (its water surface gives few MVS points), embankments
//! that rise to the deck at both ends, and clutter (buildings as boxes) away from the
//! river and the corridor.

use crate::vecmath::V3;
use bridgerecon_geom::Cuboid;
use rand::Rng;

/// The terrain of one sample (metre frame).
#[derive(Debug, Clone)]
pub struct Terrain {
    /// Covered area `[x0, x1] × [y0, y1]`.
    pub x: [f64; 2],
    pub y: [f64; 2],
    hills: Vec<(f64, f64, f64, f64)>, // cx, cy, amplitude, sigma
    /// River centre x, half width, water level.
    pub river: (f64, f64, f64),
    corridor: f64,
    deck_half_length: f64,
    embankment: f64,
    /// Buildings and other clutter.
    pub clutter: Vec<Cuboid>,
}

fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Terrain {
    /// A random terrain for a bridge of deck length `2·half_len`, deck width `width`,
    /// bottom chord at `clearance`, with the river under `river_x`.
    pub fn random<R: Rng>(
        rng: &mut R,
        half_len: f64,
        width: f64,
        clearance: f64,
        river_x: f64,
        river_half: f64,
    ) -> Terrain {
        let ext_x = 1.35 * half_len + 60.0;
        let ext_y = (0.6 * half_len).max(250.0);
        let mut hills = Vec::new();
        for _ in 0..rng.random_range(4..10) {
            hills.push((
                rng.random_range(-ext_x..ext_x),
                rng.random_range(-ext_y..ext_y),
                rng.random_range(0.2..1.2) * clearance,
                rng.random_range(0.08..0.25) * ext_x,
            ));
        }
        let mut t = Terrain {
            x: [-ext_x, ext_x],
            y: [-ext_y, ext_y],
            hills,
            river: (river_x, river_half, -2.0),
            corridor: 0.5 * width + 30.0,
            deck_half_length: half_len,
            embankment: (clearance - 1.0).max(0.0),
            clutter: Vec::new(),
        };
        let n = rng.random_range(10..40);
        let mut tries = 0;
        while t.clutter.len() < n && tries < 400 {
            tries += 1;
            let x = rng.random_range(-ext_x..ext_x);
            let y = rng.random_range(-ext_y..ext_y);
            if y.abs() < t.corridor + 20.0 || (x - river_x).abs() < river_half + 15.0 {
                continue;
            }
            let z = t.height(x, y);
            let (w, d, h) = (
                rng.random_range(6.0..30.0),
                rng.random_range(6.0..30.0),
                rng.random_range(4.0..30.0),
            );
            t.clutter.push(Cuboid {
                a: [x, y, z - 1.0],
                b: [x, y, z + h],
                w,
                h: d,
            });
        }
        t
    }

    /// River bed depth factor in `[0, 1]` (1 = in the water).
    fn river_weight(&self, x: f64) -> f64 {
        let d = (x - self.river.0).abs();
        1.0 - smoothstep((d - self.river.1) / 25.0)
    }

    /// True when `(x, y)` is on the water surface.
    pub fn is_water(&self, x: f64, _y: f64) -> bool {
        (x - self.river.0).abs() < self.river.1
    }

    /// Ground height at `(x, y)`, metres (the water surface in the river).
    pub fn height(&self, x: f64, y: f64) -> f64 {
        let mut h = 0.0;
        let away = smoothstep((y.abs() - self.corridor) / 80.0);
        for &(cx, cy, a, s) in &self.hills {
            let r2 = (x - cx).powi(2) + (y - cy).powi(2);
            h += a * (-r2 / (2.0 * s * s)).exp() * away;
        }
        // embankments beyond the deck ends
        h += self.embankment * smoothstep((x.abs() - self.deck_half_length + 15.0) / 40.0);
        let w = self.river_weight(x);
        let bed = self.river.2 - 3.0;
        let h = h * (1.0 - w) + bed * w;
        if self.is_water(x, y) {
            self.river.2
        } else {
            h
        }
    }

    /// A grid mesh of the height field with `n × n` cells: vertices, faces and a grey
    /// albedo per vertex (ground texture from the heights, water darker).
    pub fn mesh(&self, n: usize, tex_seed: u64) -> (Vec<V3>, Vec<[u32; 3]>, Vec<f32>) {
        let mut v = Vec::with_capacity((n + 1) * (n + 1));
        let mut alb = Vec::with_capacity((n + 1) * (n + 1));
        for j in 0..=n {
            for i in 0..=n {
                let x = self.x[0] + (self.x[1] - self.x[0]) * i as f64 / n as f64;
                let y = self.y[0] + (self.y[1] - self.y[0]) * j as f64 / n as f64;
                v.push([x, y, self.height(x, y)]);
                let h = hash(tex_seed, i as u64, j as u64);
                alb.push(if self.is_water(x, y) {
                    0.25 + 0.05 * h
                } else {
                    0.35 + 0.3 * h
                });
            }
        }
        let mut f = Vec::with_capacity(2 * n * n);
        let w = (n + 1) as u32;
        for j in 0..n as u32 {
            for i in 0..n as u32 {
                let a = j * w + i;
                f.push([a, a + 1, a + w + 1]);
                f.push([a, a + w + 1, a + w]);
            }
        }
        (v, f, alb)
    }
}

/// A deterministic hash of three integers into `[0, 1)`.
pub(crate) fn hash(seed: u64, a: u64, b: u64) -> f32 {
    let mut x =
        seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    x ^= x >> 33;
    x = x.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    x ^= x >> 33;
    (x >> 40) as f32 / (1u64 << 24) as f32
}
