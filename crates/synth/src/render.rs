//! A z-buffered triangle rasteriser for grey renders and depth maps.
//!
//! Scenes are triangles in the world frame with a grey level per vertex (shading is
//! precomputed: two-sided Lambert from one sun, so it does not depend on the view).
//! [`render_pinhole`] rasterises through an undistorted pinhole `(fx, fy, cx, cy)`
//! with near-plane clipping and perspective-correct depth; [`render_view`] renders a
//! COLMAP camera *with* its distortion by rendering a pinhole image with a margin and
//! resampling it through `Camera::pixel_to_cam` (exact up to bilinear resampling).
//!
//! Pixel convention (COLMAP): pixel `(i, j)` covers `[i, i+1) × [j, j+1)`, its centre
//! is `(i + 0.5, j + 0.5)`.

use crate::vecmath::{cross, dot, normalize, sub, V3};
use bridgerecon_geom::camera::Camera;
use bridgerecon_geom::colmap::Image;

/// Triangles (world frame, metres) with a grey level in `[0, 1]` per vertex.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    pub tris: Vec<[V3; 3]>,
    pub shade: Vec<[f32; 3]>,
    /// Thin members drawn as anti-aliased lines where they project narrower than
    /// 1.5 px (cables seen from afar): endpoints, radius (m) and grey level. They
    /// are depth-tested but do not write depth.
    pub lines: Vec<([V3; 2], f64, f32)>,
    /// Amplitude of a surface texture fixed to the world (weathering, rivets, stains:
    /// value noise at 0.4, 1.5, 5 and 15 m): each surface pixel's grey is multiplied
    /// by `1 + texture · (noise − 0.5)`. 0 (the default) renders flat Lambert shading;
    /// a textured scene gives photographs on which structure from motion finds
    /// features that agree across views.
    pub texture: f32,
}

/// Smooth value noise in `[0, 1]` at world point `p` (metres), three octaves.
pub fn texture_noise(p: V3) -> f32 {
    fn hash(x: i64, y: i64, z: i64) -> f32 {
        let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            ^ (z as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
        h ^= h >> 29;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 32;
        (h >> 40) as f32 / (1u64 << 24) as f32
    }
    fn octave(p: V3, cell: f64) -> f32 {
        let q = [p[0] / cell, p[1] / cell, p[2] / cell];
        let f = q.map(f64::floor);
        let t = [0, 1, 2].map(|k| {
            let u = q[k] - f[k];
            (u * u * (3.0 - 2.0 * u)) as f32
        });
        let (x, y, z) = (f[0] as i64, f[1] as i64, f[2] as i64);
        let mut acc = 0.0;
        for (dx, wx) in [(0, 1.0 - t[0]), (1, t[0])] {
            for (dy, wy) in [(0, 1.0 - t[1]), (1, t[1])] {
                for (dz, wz) in [(0, 1.0 - t[2]), (1, t[2])] {
                    acc += wx * wy * wz * hash(x + dx, y + dy, z + dz);
                }
            }
        }
        acc
    }
    0.15 * octave(p, 0.4) + 0.3 * octave(p, 1.5) + 0.35 * octave(p, 5.0) + 0.2 * octave(p, 15.0)
}

impl Scene {
    /// Appends a mesh shaded flat, two-sided Lambert: `albedo · (ambient + (1 −
    /// ambient) · |n · sun|)`.
    pub fn add_flat(
        &mut self,
        verts: &[V3],
        faces: &[[u32; 3]],
        albedo: f32,
        sun: V3,
        ambient: f32,
    ) {
        for f in faces {
            let t = [
                verts[f[0] as usize],
                verts[f[1] as usize],
                verts[f[2] as usize],
            ];
            let n = normalize(cross(sub(t[1], t[0]), sub(t[2], t[0])));
            let s = albedo * (ambient + (1.0 - ambient) * dot(n, sun).abs() as f32);
            self.tris.push(t);
            self.shade.push([s; 3]);
        }
    }
}

/// A pinhole render: grey levels (NaN where nothing was hit) and camera-frame depth
/// `z` (metres, `+∞` where nothing was hit), row-major `height × width`.
#[derive(Debug, Clone)]
pub struct PinholeBuffer {
    pub width: usize,
    pub height: usize,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub grey: Vec<f32>,
    pub depth: Vec<f32>,
    /// Coverage in `[0, 1]` where only thin lines were drawn over the background
    /// (`grey` is then the line's level); 1 under triangles.
    pub alpha: Vec<f32>,
}

impl PinholeBuffer {
    /// Pinhole pixel of a camera-frame point (no distortion).
    pub fn project(&self, pc: V3) -> Option<[f64; 2]> {
        (pc[2] > 0.0).then(|| {
            [
                self.fx * pc[0] / pc[2] + self.cx,
                self.fy * pc[1] / pc[2] + self.cy,
            ]
        })
    }
    /// Depth at the pixel containing `px`; `None` outside.
    pub fn depth_at(&self, px: [f64; 2]) -> Option<f32> {
        if !(px[0] >= 0.0 && px[1] >= 0.0) {
            return None;
        }
        let (i, j) = (px[0] as usize, px[1] as usize);
        (i < self.width && j < self.height).then(|| self.depth[j * self.width + i])
    }
}

const NEAR: f64 = 0.5;

/// Clips a triangle against `z >= NEAR`: up to 4 vertices, returned with their count.
fn clip_near(v: &[(V3, f32); 3]) -> ([(V3, f32); 4], usize) {
    let mut out = [([0.0; 3], 0f32); 4];
    let mut n = 0;
    for k in 0..3 {
        let (p, s) = v[k];
        let (q, t) = v[(k + 1) % 3];
        let pin = p[2] >= NEAR;
        let qin = q[2] >= NEAR;
        if pin && n < 4 {
            out[n] = (p, s);
            n += 1;
        }
        if pin != qin && n < 4 {
            let a = (NEAR - p[2]) / (q[2] - p[2]);
            let x = [p[0] + a * (q[0] - p[0]), p[1] + a * (q[1] - p[1]), NEAR];
            out[n] = (x, s + a as f32 * (t - s));
            n += 1;
        }
    }
    (out, n)
}

/// Rasterises `scene` seen by the world-to-camera pose `image` through a pinhole.
pub fn render_pinhole(
    scene: &Scene,
    image: &Image,
    (fx, fy, cx, cy): (f64, f64, f64, f64),
    width: usize,
    height: usize,
) -> PinholeBuffer {
    let mut buf = PinholeBuffer {
        width,
        height,
        fx,
        fy,
        cx,
        cy,
        grey: vec![f32::NAN; width * height],
        depth: vec![f32::INFINITY; width * height],
        alpha: vec![1.0; width * height],
    };
    let r = image.rotation();
    let t = image.tvec;
    let to_cam = |p: V3| -> V3 {
        [
            r[(0, 0)] * p[0] + r[(0, 1)] * p[1] + r[(0, 2)] * p[2] + t[0],
            r[(1, 0)] * p[0] + r[(1, 1)] * p[1] + r[(1, 2)] * p[2] + t[1],
            r[(2, 0)] * p[0] + r[(2, 1)] * p[1] + r[(2, 2)] * p[2] + t[2],
        ]
    };
    // inverse depth buffer: larger is nearer
    let mut inv = vec![0f32; width * height];
    // camera → world for the texture lookup
    let rt = r.transpose();
    let to_world = move |c: V3| -> V3 {
        let d = [c[0] - t[0], c[1] - t[1], c[2] - t[2]];
        [
            rt[(0, 0)] * d[0] + rt[(0, 1)] * d[1] + rt[(0, 2)] * d[2],
            rt[(1, 0)] * d[0] + rt[(1, 1)] * d[1] + rt[(1, 2)] * d[2],
            rt[(2, 0)] * d[0] + rt[(2, 1)] * d[1] + rt[(2, 2)] * d[2],
        ]
    };
    let texture = (scene.texture != 0.0).then_some((scene.texture, &to_world as &dyn Fn(V3) -> V3));
    for (tri, sh) in scene.tris.iter().zip(&scene.shade) {
        let v = [
            (to_cam(tri[0]), sh[0]),
            (to_cam(tri[1]), sh[1]),
            (to_cam(tri[2]), sh[2]),
        ];
        if v.iter().all(|(p, _)| p[2] < NEAR) {
            continue;
        }
        let (poly, n) = if v.iter().all(|(p, _)| p[2] >= NEAR) {
            ([v[0], v[1], v[2], v[2]], 3)
        } else {
            clip_near(&v)
        };
        for k in 1..n.saturating_sub(1) {
            raster_tri(
                [poly[0], poly[k], poly[k + 1]],
                (fx, fy, cx, cy),
                width,
                height,
                &mut inv,
                &mut buf.grey,
                texture.as_ref(),
            );
        }
    }
    for (ends, r, sh) in &scene.lines {
        raster_line([to_cam(ends[0]), to_cam(ends[1])], *r, *sh, &mut buf, &inv);
    }
    for (d, i) in buf.depth.iter_mut().zip(&inv) {
        if *i > 0.0 {
            *d = 1.0 / *i;
        }
    }
    buf
}

fn raster_tri(
    v: [(V3, f32); 3],
    (fx, fy, cx, cy): (f64, f64, f64, f64),
    width: usize,
    height: usize,
    inv: &mut [f32],
    grey: &mut [f32],
    texture: Option<&(f32, &dyn Fn(V3) -> V3)>,
) {
    let s: [[f64; 3]; 3] =
        v.map(|(p, _)| [fx * p[0] / p[2] + cx, fy * p[1] / p[2] + cy, 1.0 / p[2]]);
    let area =
        (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[2][0] - s[0][0]) * (s[1][1] - s[0][1]);
    if area.abs() <= 1e-12 || !area.is_finite() {
        return;
    }
    let minx = s
        .iter()
        .map(|q| q[0])
        .fold(f64::INFINITY, f64::min)
        .floor()
        .max(0.0);
    let maxx = s
        .iter()
        .map(|q| q[0])
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil()
        .min(width as f64);
    let miny = s
        .iter()
        .map(|q| q[1])
        .fold(f64::INFINITY, f64::min)
        .floor()
        .max(0.0);
    let maxy = s
        .iter()
        .map(|q| q[1])
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil()
        .min(height as f64);
    if minx >= maxx || miny >= maxy {
        return;
    }
    let (y0, y1) = (miny as usize, maxy as usize);
    let ia = 1.0 / area;
    for j in y0..y1 {
        let py = j as f64 + 0.5;
        // the triangle's span on this scanline (edges crossed by y = py)
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (a, b) in [(s[0], s[1]), (s[1], s[2]), (s[2], s[0])] {
            let (ya, yb) = (a[1].min(b[1]), a[1].max(b[1]));
            if py < ya || py > yb || yb <= ya {
                continue;
            }
            let x = a[0] + (py - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            lo = lo.min(x);
            hi = hi.max(x);
        }
        if lo > hi {
            continue;
        }
        let i0 = (lo - 0.5).ceil().max(minx) as usize;
        let i1 = ((hi - 0.5).floor() + 1.0).min(maxx).max(0.0) as usize;
        for i in i0..i1 {
            let px = i as f64 + 0.5;
            let w0 = ((s[1][0] - px) * (s[2][1] - py) - (s[2][0] - px) * (s[1][1] - py)) * ia;
            let w1 = ((s[2][0] - px) * (s[0][1] - py) - (s[0][0] - px) * (s[2][1] - py)) * ia;
            let w2 = 1.0 - w0 - w1;
            if w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9 {
                continue;
            }
            let iz = (w0 * s[0][2] + w1 * s[1][2] + w2 * s[2][2]) as f32;
            let k = j * width + i;
            if iz > inv[k] {
                inv[k] = iz;
                let mut g = (w0 as f32) * v[0].1 + (w1 as f32) * v[1].1 + (w2 as f32) * v[2].1;
                if let Some((amp, to_world)) = texture {
                    // perspective-correct camera-frame point of the pixel
                    let z = 1.0 / (w0 * s[0][2] + w1 * s[1][2] + w2 * s[2][2]);
                    let pc = [0, 1, 2].map(|c| {
                        z * (w0 * v[0].0[c] * s[0][2]
                            + w1 * v[1].0[c] * s[1][2]
                            + w2 * v[2].0[c] * s[2][2])
                    });
                    g = (g * (1.0 + amp * (texture_noise(to_world(pc)) - 0.5))).clamp(0.0, 1.0);
                }
                grey[k] = g;
            }
        }
    }
}

/// Draws a thin cylinder (camera-frame endpoints, radius `r`) as a line whose grey
/// coverage is its projected width, where that width is under 1.5 px.
fn raster_line(ends: [V3; 2], r: f64, shade: f32, buf: &mut PinholeBuffer, inv: &[f32]) {
    let [mut p, mut q] = ends;
    if p[2] < NEAR && q[2] < NEAR {
        return;
    }
    for (a, b) in [(&mut p, q), (&mut q, ends[0])] {
        if a[2] < NEAR {
            let t = (NEAR - a[2]) / (b[2] - a[2]);
            *a = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), NEAR];
        }
    }
    let sp = [
        buf.fx * p[0] / p[2] + buf.cx,
        buf.fy * p[1] / p[2] + buf.cy,
        1.0 / p[2],
    ];
    let sq = [
        buf.fx * q[0] / q[2] + buf.cx,
        buf.fy * q[1] / q[2] + buf.cy,
        1.0 / q[2],
    ];
    let len = (sq[0] - sp[0]).hypot(sq[1] - sp[1]);
    if !len.is_finite() {
        return;
    }
    let steps = (len.ceil() as usize).clamp(1, 1 << 16);
    let mut last = usize::MAX;
    for k in 0..=steps {
        let t = k as f64 / steps as f64;
        let x = sp[0] + t * (sq[0] - sp[0]);
        let y = sp[1] + t * (sq[1] - sp[1]);
        let iz = sp[2] + t * (sq[2] - sp[2]);
        if !(x >= 0.0 && y >= 0.0) || x >= buf.width as f64 || y >= buf.height as f64 || iz <= 0.0 {
            continue;
        }
        let width = buf.fx * 2.0 * r * iz;
        if width >= 1.5 {
            continue;
        }
        let idx = y as usize * buf.width + x as usize;
        if idx == last || (iz as f32) < inv[idx] {
            continue;
        }
        last = idx;
        let a = (0.85 * width as f32).clamp(0.04, 1.0);
        let g = &mut buf.grey[idx];
        if g.is_nan() {
            *g = shade;
            buf.alpha[idx] = a;
        } else if buf.alpha[idx] < 1.0 {
            buf.alpha[idx] = (buf.alpha[idx] + a).min(1.0);
        } else {
            *g = *g * (1.0 - a) + shade * a;
        }
    }
}

/// The pinhole buffer a distorted camera's render is resampled from: same focal
/// lengths, a margin of `margin` × the image size on every side.
pub fn pinhole_for(camera: &Camera, margin: f64) -> ((f64, f64, f64, f64), usize, usize) {
    let (fx, fy, cx, cy) = camera.intrinsics();
    let mx = (camera.width as f64 * margin).ceil();
    let my = (camera.height as f64 * margin).ceil();
    (
        (fx, fy, cx + mx, cy + my),
        camera.width as usize + 2 * mx as usize,
        camera.height as usize + 2 * my as usize,
    )
}

/// For every pixel centre of `camera`, the pinhole-buffer coordinate it samples
/// (the undistorted ray through the pixel), row-major.
pub fn undistort_map(camera: &Camera, pin: (f64, f64, f64, f64)) -> Vec<[f32; 2]> {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut out = Vec::with_capacity(w * h);
    for j in 0..h {
        for i in 0..w {
            let n = camera.pixel_to_cam([i as f64 + 0.5, j as f64 + 0.5]);
            out.push([(pin.0 * n[0] + pin.2) as f32, (pin.1 * n[1] + pin.3) as f32]);
        }
    }
    out
}

/// Renders `scene` through a distorted COLMAP `camera` at pose `image`: grey levels in
/// `[0, 1]`, row-major `height × width`, `background(i, j)` where nothing is hit.
/// (Batch renders of one camera share [`undistort_map`] instead.)
pub fn render_view(
    scene: &Scene,
    camera: &Camera,
    image: &Image,
    background: &dyn Fn(usize, usize) -> f32,
) -> Vec<f32> {
    let (pin, pw, ph) = pinhole_for(camera, 0.08);
    let map = undistort_map(camera, pin);
    let buf = render_pinhole(scene, image, pin, pw, ph);
    resample(&buf, &map, camera.width as usize, background)
}

/// Resamples a pinhole grey buffer through `map` into the distorted image, filling
/// misses with `background(i, j)`; values in `[0, 1]`.
pub fn resample(
    buf: &PinholeBuffer,
    map: &[[f32; 2]],
    width: usize,
    background: &dyn Fn(usize, usize) -> f32,
) -> Vec<f32> {
    let mut out = vec![0f32; map.len()];
    for (k, m) in map.iter().enumerate() {
        let (i, j) = (k % width, k / width);
        let bg = background(i, j);
        // bilinear over pixel centres
        let x = m[0] - 0.5;
        let y = m[1] - 0.5;
        let (xi, yi) = (x.floor(), y.floor());
        let (fx, fy) = (x - xi, y - yi);
        let mut acc = 0f32;
        for (dx, dy, wgt) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            let (u, v) = (xi as i64 + dx, yi as i64 + dy);
            let g = if u >= 0 && v >= 0 && (u as usize) < buf.width && (v as usize) < buf.height {
                let k = v as usize * buf.width + u as usize;
                let g = buf.grey[k];
                if g.is_nan() {
                    bg
                } else {
                    let a = buf.alpha[k];
                    g * a + bg * (1.0 - a)
                }
            } else {
                bg
            };
            acc += wgt * g;
        }
        out[k] = acc;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam_image() -> (Camera, Image) {
        let cam = Camera::new(
            1,
            bridgerecon_geom::camera::CameraModel::Pinhole,
            64,
            48,
            vec![50.0, 50.0, 32.0, 24.0],
        )
        .expect("camera");
        let img = Image::look_at(
            1,
            1,
            "a",
            [0.0, -10.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
        )
        .expect("pose");
        (cam, img)
    }

    /// Brute force: per pixel, the nearest ray–triangle hit (Möller–Trumbore).
    fn brute_depth(
        scene: &Scene,
        img: &Image,
        k: (f64, f64, f64, f64),
        w: usize,
        h: usize,
    ) -> Vec<f32> {
        let c = img.center();
        let rt = img.rotation().transpose();
        let mut out = vec![f32::INFINITY; w * h];
        for j in 0..h {
            for i in 0..w {
                let dcam = nalgebra::Vector3::new(
                    (i as f64 + 0.5 - k.2) / k.0,
                    (j as f64 + 0.5 - k.3) / k.1,
                    1.0,
                );
                let d = rt * dcam;
                let d = [d.x, d.y, d.z];
                for t in &scene.tris {
                    let e1 = sub(t[1], t[0]);
                    let e2 = sub(t[2], t[0]);
                    let pv = cross(d, e2);
                    let det = dot(e1, pv);
                    if det.abs() < 1e-12 {
                        continue;
                    }
                    let tv = sub(c, t[0]);
                    let u = dot(tv, pv) / det;
                    let qv = cross(tv, e1);
                    let v = dot(d, qv) / det;
                    let s = dot(e2, qv) / det;
                    if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && s > 0.0 {
                        // s is the ray parameter with dcam.z = 1, so it is the depth
                        out[j * w + i] = out[j * w + i].min(s as f32);
                    }
                }
            }
        }
        out
    }

    #[test]
    fn depth_matches_brute_force_ray_casting() {
        let (cam, img) = cam_image();
        let mut scene = Scene::default();
        let verts = [
            [-3.0, 0.0, -2.0],
            [3.0, 2.0, -2.0],
            [0.0, -1.0, 3.0],
            [-1.0, 5.0, 1.0],
        ];
        scene.add_flat(
            &verts,
            &[[0, 1, 2], [0, 3, 1], [3, 2, 1]],
            0.8,
            [0.0, -1.0, 0.0],
            0.3,
        );
        let k = cam.intrinsics();
        let buf = render_pinhole(&scene, &img, k, 64, 48);
        let bf = brute_depth(&scene, &img, k, 64, 48);
        let mut agree = 0;
        for (a, b) in buf.depth.iter().zip(&bf) {
            if a.is_finite() == b.is_finite() && (!a.is_finite() || (a - b).abs() < 1e-3 * b) {
                agree += 1;
            }
        }
        // only pixels whose centre lies on an edge may disagree
        assert!(
            agree as f64 >= 0.99 * bf.len() as f64,
            "{agree} of {}",
            bf.len()
        );
        assert!(buf.depth.iter().any(|d| d.is_finite()));
    }

    #[test]
    fn distorted_render_agrees_with_the_camera_projection() {
        // a strongly distorted camera: surface points projected with the camera model
        // must land on rendered pixels (the render resamples through the inverse)
        let cam = Camera::new(
            1,
            bridgerecon_geom::camera::CameraModel::OpenCv,
            120,
            90,
            vec![80.0, 81.0, 60.0, 45.0, 0.3, -0.02, 0.002, -0.001],
        )
        .expect("camera");
        let img = Image::look_at(
            1,
            1,
            "a",
            [0.0, -12.0, 1.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
        )
        .expect("pose");
        let c = bridgerecon_geom::Cuboid {
            a: [-6.0, 0.0, 0.0],
            b: [6.0, 0.0, 0.0],
            w: 1.0,
            h: 4.0,
        };
        let m = c.to_mesh().expect("mesh");
        let mut scene = Scene::default();
        scene.add_flat(&m.vertices, &m.faces, 1.0, [0.0, -1.0, 0.0], 1.0);
        let g = render_view(&scene, &cam, &img, &|_, _| 0.0);
        // points 0.2 m (≈ 1.4 px) inside the front face's edges must be lit, points
        // 0.2 m outside them dark; ignoring the distortion (k1 = 0.3) moves the
        // left and right ends by ≈ 3 px and fails this
        let (mut hit, mut n, mut miss, mut m_out) = (0, 0, 0, 0);
        let mut probes = Vec::new();
        for k in 0..=20 {
            let t = -1.0 + 2.0 * k as f64 / 20.0;
            probes.extend([
                ([-5.8, t * 1.8], true),
                ([5.8, t * 1.8], true),
                ([t * 5.8, 1.8], true),
                ([t * 5.8, -1.8], true),
            ]);
            probes.extend([
                ([-6.2, t * 1.8], false),
                ([6.2, t * 1.8], false),
                ([t * 5.8, 2.2], false),
                ([t * 5.8, -2.2], false),
            ]);
        }
        for ([x, z], inside) in probes {
            let p = [x, -0.5, z];
            let Some(px) = cam.cam_to_pixel(img.world_to_cam(p)) else {
                continue;
            };
            if px[0] < 1.0 || px[1] < 1.0 || px[0] > 119.0 || px[1] > 89.0 {
                continue;
            }
            let v = g[px[1] as usize * 120 + px[0] as usize];
            if inside {
                n += 1;
                hit += usize::from(v > 0.5);
            } else {
                m_out += 1;
                miss += usize::from(v < 0.5);
            }
        }
        assert!(n > 60 && hit == n, "{hit} of {n} inside points lit");
        assert!(
            m_out > 50 && miss == m_out,
            "{miss} of {m_out} outside points dark"
        );
    }

    #[test]
    fn near_plane_clipping_keeps_the_visible_part() {
        let (cam, img) = cam_image();
        let mut scene = Scene::default();
        // a ground quad running from behind the camera to far ahead
        let verts = [
            [-50.0, -30.0, -2.0],
            [50.0, -30.0, -2.0],
            [50.0, 200.0, -2.0],
            [-50.0, 200.0, -2.0],
        ];
        scene.add_flat(&verts, &[[0, 1, 2], [0, 2, 3]], 1.0, [0.0, 0.0, 1.0], 0.0);
        let buf = render_pinhole(&scene, &img, cam.intrinsics(), 64, 48);
        // the lower half of the image sees the ground, the upper half the sky
        assert!(buf.depth[47 * 64 + 32].is_finite());
        assert!(!buf.depth[0].is_finite());
    }
}
