//! The UAV camera rig: flight lines along both sides of the bridge and orbits around
//! it, with altitude and offset ranges, look-at targets on the bridge and jitter.
//! One physical camera (SIMPLE_RADIAL or OPENCV with small random distortion) takes
//! every image, as on a survey drone.

use crate::bridge::Bridge;
use crate::vecmath::V3;
use crate::{Result, SynthError};
use bridgerecon_geom::camera::{Camera, CameraModel};
use bridgerecon_geom::colmap::Image;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// Ranges of the rig, relative to the bridge (documented defaults in
/// [`RigOptions::default`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RigOptions {
    /// Horizontal distance of flight lines from the bridge axis, × deck length.
    pub offset: [f64; 2],
    /// Flight altitude above the ground, × (tower top height).
    pub altitude: [f64; 2],
    /// Horizontal field of view, degrees.
    pub hfov_deg: [f64; 2],
    /// Fraction of views on orbits (the rest on the two flight lines).
    pub orbit_fraction: f64,
    /// Position jitter, × the distance to the target.
    pub jitter: f64,
}

impl Default for RigOptions {
    /// Offsets 0.35–0.8 × the deck length, altitude 0.3–1.6 × the tower top, a
    /// 50–75° horizontal field of view, a quarter of the views on orbits, 2 % jitter.
    fn default() -> Self {
        RigOptions {
            offset: [0.35, 0.8],
            altitude: [0.3, 1.6],
            hfov_deg: [50.0, 75.0],
            orbit_fraction: 0.25,
            jitter: 0.02,
        }
    }
}

/// A random camera of size `width × height`: SIMPLE_RADIAL (`f, cx, cy, k`, |k| ≤ 0.04)
/// or OPENCV (`fx, fy, cx, cy, k1, k2, p1, p2`, |k1| ≤ 0.04, |k2| ≤ 0.01,
/// |p| ≤ 5e-4), principal point within 1 % of the centre.
pub fn random_camera<R: Rng>(
    rng: &mut R,
    width: u32,
    height: u32,
    hfov_deg: [f64; 2],
) -> Result<Camera> {
    let (w, h) = (width as f64, height as f64);
    let hfov = rng.random_range(hfov_deg[0]..=hfov_deg[1]).to_radians();
    let f = 0.5 * w / (0.5 * hfov).tan();
    let cx = 0.5 * w * (1.0 + rng.random_range(-0.01..0.01));
    let cy = 0.5 * h * (1.0 + rng.random_range(-0.01..0.01));
    let (model, params) = if rng.random_bool(0.5) {
        (
            CameraModel::SimpleRadial,
            vec![f, cx, cy, rng.random_range(-0.04..0.04)],
        )
    } else {
        (
            CameraModel::OpenCv,
            vec![
                f,
                f * (1.0 + rng.random_range(-0.002..0.002)),
                cx,
                cy,
                rng.random_range(-0.04..0.04),
                rng.random_range(-0.01..0.01),
                rng.random_range(-5e-4..5e-4),
                rng.random_range(-5e-4..5e-4),
            ],
        )
    };
    Camera::new(1, model, width as u64, height as u64, params)
        .map_err(|e| SynthError::geom("random camera", e))
}

/// `n` image poses around the bridge (world frame), ids `1..=n`, named
/// `view_000.png`, ....
pub fn uav_poses<R: Rng>(
    rng: &mut R,
    bridge: &Bridge,
    n: usize,
    opts: &RigOptions,
) -> Result<Vec<Image>> {
    let p = &bridge.params;
    let len = p.deck_length();
    let top = p.clearance + p.deck_depth() + p.tower_height();
    let to_world = |q: V3| bridge.frame.to_world(bridge.metre_to_local.apply(q));
    let n_orbit = ((n as f64) * opts.orbit_fraction).round() as usize;
    let jit = Normal::new(0.0, 1.0).map_err(|e| SynthError::Invalid(e.to_string()))?;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let alt = rng.random_range(opts.altitude[0]..=opts.altitude[1]) * top;
        let off = rng.random_range(opts.offset[0]..=opts.offset[1]) * len;
        let (centre, target) = if k < n_orbit {
            // orbit around the bridge centre, angles spread evenly with jitter
            let th =
                std::f64::consts::TAU * (k as f64 + rng.random_range(0.0..1.0)) / n_orbit as f64;
            let c = [0.55 * len * th.cos(), off * th.sin(), alt];
            (c, [0.0, 0.0, rng.random_range(0.3..0.7) * top])
        } else {
            // flight lines on alternating sides
            let side = if k % 2 == 0 { 1.0 } else { -1.0 };
            let m = n - n_orbit;
            let s = ((k - n_orbit) / 2) as f64 / ((m / 2).max(1) as f64);
            let x = (s - 0.5) * 0.9 * len + rng.random_range(-0.05..0.05) * len;
            let c = [x, side * off, alt];
            (c, [0.5 * x, 0.0, rng.random_range(0.3..0.7) * top])
        };
        let d = crate::vecmath::dist(centre, target);
        let centre = [
            centre[0] + opts.jitter * d * jit.sample(rng),
            centre[1] + opts.jitter * d * jit.sample(rng),
            centre[2] + opts.jitter * d * jit.sample(rng),
        ];
        let up = [0.03 * jit.sample(rng), 0.03 * jit.sample(rng), 1.0];
        let (wc, wt) = (to_world(centre), to_world(target));
        let img = Image::look_at((k + 1) as u32, 1, format!("view_{k:03}.png"), wc, wt, up)
            .ok_or_else(|| SynthError::Invalid(format!("degenerate camera pose {k}")))?;
        out.push(img);
    }
    Ok(out)
}
