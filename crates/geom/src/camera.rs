//! COLMAP camera models: projection with distortion and undistortion.
//!
//! Frames: a camera-frame point `(x, y, z)` has `z` along the optical axis; its
//! normalised image coordinates are `(u, v) = (x/z, y/z)`; pixels follow COLMAP
//! (`px = fx·u' + cx` with `u'` the distorted coordinate; the centre of the top-left
//! pixel is `(0.5, 0.5)`). Parameter layouts and distortion formulas are COLMAP's
//! (`src/colmap/sensor/models.h`), so a COLMAP or pycolmap camera projects to the same
//! pixel to within floating-point rounding.

use crate::{GeomError, Result};

/// The COLMAP camera models bridgerecon projects with. Model ids are COLMAP's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum CameraModel {
    /// `f, cx, cy`
    SimplePinhole,
    /// `fx, fy, cx, cy`
    Pinhole,
    /// `f, cx, cy, k`
    SimpleRadial,
    /// `f, cx, cy, k1, k2`
    Radial,
    /// `fx, fy, cx, cy, k1, k2, p1, p2`
    OpenCv,
    /// `fx, fy, cx, cy, k1, k2, k3, k4`
    OpenCvFisheye,
    /// `fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6`
    FullOpenCv,
}

const ALL: [CameraModel; 7] = [
    CameraModel::SimplePinhole,
    CameraModel::Pinhole,
    CameraModel::SimpleRadial,
    CameraModel::Radial,
    CameraModel::OpenCv,
    CameraModel::OpenCvFisheye,
    CameraModel::FullOpenCv,
];

impl CameraModel {
    /// Every supported model.
    pub fn all() -> &'static [CameraModel] {
        &ALL
    }
    /// COLMAP's numeric model id (as written in `cameras.bin`).
    pub fn id(self) -> i32 {
        match self {
            CameraModel::SimplePinhole => 0,
            CameraModel::Pinhole => 1,
            CameraModel::SimpleRadial => 2,
            CameraModel::Radial => 3,
            CameraModel::OpenCv => 4,
            CameraModel::OpenCvFisheye => 5,
            CameraModel::FullOpenCv => 6,
        }
    }
    /// The model with COLMAP id `id`.
    pub fn from_id(id: i32) -> Option<CameraModel> {
        ALL.iter().copied().find(|m| m.id() == id)
    }
    /// COLMAP's model name (as written in `cameras.txt`).
    pub fn name(self) -> &'static str {
        match self {
            CameraModel::SimplePinhole => "SIMPLE_PINHOLE",
            CameraModel::Pinhole => "PINHOLE",
            CameraModel::SimpleRadial => "SIMPLE_RADIAL",
            CameraModel::Radial => "RADIAL",
            CameraModel::OpenCv => "OPENCV",
            CameraModel::OpenCvFisheye => "OPENCV_FISHEYE",
            CameraModel::FullOpenCv => "FULL_OPENCV",
        }
    }
    /// The model called `name` (case-sensitive, as COLMAP writes it).
    pub fn from_name(name: &str) -> Option<CameraModel> {
        ALL.iter().copied().find(|m| m.name() == name)
    }
    /// Number of parameters.
    pub fn num_params(self) -> usize {
        match self {
            CameraModel::SimplePinhole => 3,
            CameraModel::Pinhole => 4,
            CameraModel::SimpleRadial => 4,
            CameraModel::Radial => 5,
            CameraModel::OpenCv => 8,
            CameraModel::OpenCvFisheye => 8,
            CameraModel::FullOpenCv => 12,
        }
    }
    /// Comma-separated parameter names, COLMAP's `params_info`.
    pub fn params_info(self) -> &'static str {
        match self {
            CameraModel::SimplePinhole => "f, cx, cy",
            CameraModel::Pinhole => "fx, fy, cx, cy",
            CameraModel::SimpleRadial => "f, cx, cy, k",
            CameraModel::Radial => "f, cx, cy, k1, k2",
            CameraModel::OpenCv => "fx, fy, cx, cy, k1, k2, p1, p2",
            CameraModel::OpenCvFisheye => "fx, fy, cx, cy, k1, k2, k3, k4",
            CameraModel::FullOpenCv => "fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6",
        }
    }
    fn single_focal(self) -> bool {
        matches!(
            self,
            CameraModel::SimplePinhole | CameraModel::SimpleRadial | CameraModel::Radial
        )
    }
}

/// An intrinsic camera: model, image size in pixels, parameters in COLMAP's order.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Camera {
    pub id: u32,
    pub model: CameraModel,
    pub width: u64,
    pub height: u64,
    pub params: Vec<f64>,
}

impl Camera {
    /// A camera, checking the parameter count and that every parameter is finite.
    pub fn new(
        id: u32,
        model: CameraModel,
        width: u64,
        height: u64,
        params: Vec<f64>,
    ) -> Result<Camera> {
        if params.len() != model.num_params() {
            return Err(GeomError::Invalid(format!(
                "camera {id}: model {} takes {} parameters ({}), got {}",
                model.name(),
                model.num_params(),
                model.params_info(),
                params.len()
            )));
        }
        if let Some(p) = params.iter().find(|p| !p.is_finite()) {
            return Err(GeomError::Invalid(format!(
                "camera {id}: non-finite parameter {p}"
            )));
        }
        Ok(Camera {
            id,
            model,
            width,
            height,
            params,
        })
    }

    /// `(fx, fy, cx, cy)`.
    pub fn intrinsics(&self) -> (f64, f64, f64, f64) {
        let p = &self.params;
        if self.model.single_focal() {
            (p[0], p[0], p[1], p[2])
        } else {
            (p[0], p[1], p[2], p[3])
        }
    }

    fn extra(&self) -> &[f64] {
        if self.model.single_focal() {
            &self.params[3..]
        } else {
            &self.params[4..]
        }
    }

    /// The same camera for an image resized to `width × height` (intrinsics scaled
    /// by `width / self.width` and `height / self.height`; distortion unchanged,
    /// since it acts on normalised coordinates). Single-focal models use the mean scale.
    pub fn scaled(&self, width: u64, height: u64) -> Camera {
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        let mut params = self.params.clone();
        if self.model.single_focal() {
            params[0] *= 0.5 * (sx + sy);
            params[1] *= sx;
            params[2] *= sy;
        } else {
            params[0] *= sx;
            params[1] *= sy;
            params[2] *= sx;
            params[3] *= sy;
        }
        Camera {
            id: self.id,
            model: self.model,
            width,
            height,
            params,
        }
    }

    /// Distortion offset `(du, dv)` at normalised `(u, v)` (COLMAP's `Distortion`).
    fn distortion(&self, u: f64, v: f64) -> (f64, f64) {
        let e = self.extra();
        match self.model {
            CameraModel::SimplePinhole | CameraModel::Pinhole => (0.0, 0.0),
            CameraModel::SimpleRadial => {
                let r2 = u * u + v * v;
                let radial = e[0] * r2;
                (u * radial, v * radial)
            }
            CameraModel::Radial => {
                let r2 = u * u + v * v;
                let radial = e[0] * r2 + e[1] * r2 * r2;
                (u * radial, v * radial)
            }
            CameraModel::OpenCv => {
                let (k1, k2, p1, p2) = (e[0], e[1], e[2], e[3]);
                let (u2, v2, uv) = (u * u, v * v, u * v);
                let r2 = u2 + v2;
                let radial = k1 * r2 + k2 * r2 * r2;
                (
                    u * radial + 2.0 * p1 * uv + p2 * (r2 + 2.0 * u2),
                    v * radial + 2.0 * p2 * uv + p1 * (r2 + 2.0 * v2),
                )
            }
            CameraModel::OpenCvFisheye => {
                let (k1, k2, k3, k4) = (e[0], e[1], e[2], e[3]);
                let r = (u * u + v * v).sqrt();
                if r > f64::EPSILON {
                    let theta = r.atan();
                    let t2 = theta * theta;
                    let t4 = t2 * t2;
                    let t6 = t4 * t2;
                    let t8 = t4 * t4;
                    let thetad = theta * (1.0 + k1 * t2 + k2 * t4 + k3 * t6 + k4 * t8);
                    (u * thetad / r - u, v * thetad / r - v)
                } else {
                    (0.0, 0.0)
                }
            }
            CameraModel::FullOpenCv => {
                let (k1, k2, p1, p2, k3, k4, k5, k6) =
                    (e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7]);
                let (u2, v2, uv) = (u * u, v * v, u * v);
                let r2 = u2 + v2;
                let r4 = r2 * r2;
                let r6 = r4 * r2;
                let radial =
                    (1.0 + k1 * r2 + k2 * r4 + k3 * r6) / (1.0 + k4 * r2 + k5 * r4 + k6 * r6);
                (
                    u * radial + 2.0 * p1 * uv + p2 * (r2 + 2.0 * u2) - u,
                    v * radial + 2.0 * p2 * uv + p1 * (r2 + 2.0 * v2) - v,
                )
            }
        }
    }

    /// Normalised image coordinates → pixel, distortion included (COLMAP's `ImgFromCam`
    /// applied to `(u, v, 1)`).
    pub fn normalized_to_pixel(&self, uv: [f64; 2]) -> [f64; 2] {
        let (fx, fy, cx, cy) = self.intrinsics();
        let (du, dv) = self.distortion(uv[0], uv[1]);
        [fx * (uv[0] + du) + cx, fy * (uv[1] + dv) + cy]
    }

    /// Camera-frame point → pixel. `None` when the point is not in front of the
    /// camera (`z <= 0` or non-finite).
    pub fn cam_to_pixel(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        if p[2].is_nan() || p[2] <= 0.0 || !p[2].is_finite() {
            return None;
        }
        Some(self.normalized_to_pixel([p[0] / p[2], p[1] / p[2]]))
    }

    /// Pixel → undistorted normalised coordinates `(u, v)` (the ray `(u, v, 1)`),
    /// COLMAP's `CamFromImg`. Distortion is inverted by Newton iteration with an
    /// analytic-by-differences Jacobian to `1e-14`, the fixed point COLMAP's iterative
    /// undistortion converges to.
    pub fn pixel_to_cam(&self, px: [f64; 2]) -> [f64; 2] {
        let (fx, fy, cx, cy) = self.intrinsics();
        let xd = [(px[0] - cx) / fx, (px[1] - cy) / fy];
        if matches!(
            self.model,
            CameraModel::SimplePinhole | CameraModel::Pinhole
        ) {
            return xd;
        }
        // Solve g(x) = x + d(x) - xd = 0.
        let mut x = xd;
        let f = |x: [f64; 2]| {
            let (du, dv) = self.distortion(x[0], x[1]);
            [x[0] + du - xd[0], x[1] + dv - xd[1]]
        };
        for _ in 0..100 {
            let g = f(x);
            if g[0].abs() < 1e-15 && g[1].abs() < 1e-15 {
                break;
            }
            let h = 1e-7 * (1.0 + x[0].abs().max(x[1].abs()));
            let gu = f([x[0] + h, x[1]]);
            let gv = f([x[0], x[1] + h]);
            let (j00, j10) = ((gu[0] - g[0]) / h, (gu[1] - g[1]) / h);
            let (j01, j11) = ((gv[0] - g[0]) / h, (gv[1] - g[1]) / h);
            let det = j00 * j11 - j01 * j10;
            if det.abs() < 1e-300 || !det.is_finite() {
                break;
            }
            let dx0 = (j11 * g[0] - j01 * g[1]) / det;
            let dx1 = (-j10 * g[0] + j00 * g[1]) / det;
            x = [x[0] - dx0, x[1] - dx1];
            if dx0.abs() < 1e-16 && dx1.abs() < 1e-16 {
                break;
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cams() -> Vec<Camera> {
        let p = |m: CameraModel, v: &[f64]| Camera::new(1, m, 640, 480, v.to_vec()).expect("cam");
        vec![
            p(CameraModel::SimplePinhole, &[500.0, 320.0, 240.0]),
            p(CameraModel::Pinhole, &[500.0, 510.0, 320.0, 240.0]),
            p(CameraModel::SimpleRadial, &[500.0, 320.0, 240.0, -0.05]),
            p(CameraModel::Radial, &[500.0, 320.0, 240.0, -0.05, 0.01]),
            p(
                CameraModel::OpenCv,
                &[500.0, 510.0, 320.0, 240.0, -0.05, 0.01, 0.001, -0.002],
            ),
            p(
                CameraModel::OpenCvFisheye,
                &[500.0, 510.0, 320.0, 240.0, 0.02, -0.01, 0.003, -0.001],
            ),
            p(
                CameraModel::FullOpenCv,
                &[
                    500.0, 510.0, 320.0, 240.0, -0.05, 0.01, 0.001, -0.002, 0.001, 0.002, -0.001,
                    0.0005,
                ],
            ),
        ]
    }

    #[test]
    fn undistort_inverts_distort() {
        for c in cams() {
            for &(u, v) in &[(0.0, 0.0), (0.3, -0.2), (-0.5, 0.4), (0.1, 0.55)] {
                let px = c.normalized_to_pixel([u, v]);
                let back = c.pixel_to_cam(px);
                assert!(
                    (back[0] - u).abs() < 1e-10 && (back[1] - v).abs() < 1e-10,
                    "{:?}",
                    c.model
                );
            }
        }
    }

    #[test]
    fn names_and_ids_round_trip() {
        for &m in CameraModel::all() {
            assert_eq!(CameraModel::from_id(m.id()), Some(m));
            assert_eq!(CameraModel::from_name(m.name()), Some(m));
            assert_eq!(m.params_info().split(", ").count(), m.num_params());
        }
    }

    #[test]
    fn wrong_param_count_is_an_error() {
        let e = Camera::new(3, CameraModel::OpenCv, 10, 10, vec![1.0; 4]).unwrap_err();
        assert!(e.to_string().contains("OPENCV takes 8 parameters"), "{e}");
    }

    #[test]
    fn behind_camera_is_none() {
        let c = &cams()[0];
        assert!(c.cam_to_pixel([0.0, 0.0, -1.0]).is_none());
        assert_eq!(c.cam_to_pixel([0.0, 0.0, 2.0]), Some([320.0, 240.0]));
    }

    #[test]
    fn scaled_camera_maps_pixels_proportionally() {
        let c = &cams()[4];
        let s = c.scaled(320, 240);
        let p = c.cam_to_pixel([0.2, -0.1, 1.0]).expect("front");
        let q = s.cam_to_pixel([0.2, -0.1, 1.0]).expect("front");
        assert!((q[0] - p[0] * 0.5).abs() < 1e-9 && (q[1] - p[1] * 0.5).abs() < 1e-9);
    }
}
