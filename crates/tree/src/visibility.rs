//! Which points of a model the cameras could have seen.
//!
//! A photogrammetric cloud holds only surfaces that two or more cameras saw: a
//! deck's or a cable's underside seen from above, a member's back, the parts outside
//! every photograph have no points, however well the model places them. The fit's
//! model side (a mean distance from the model's surface to the cloud) prices such
//! surfaces as if they were misplaced and shrinks them (the true trees of 10
//! synthetic test bridges, fitted to their clouds, went from a Chamfer / height of
//! 0.0085 to 0.0178). [`Visibility`] answers, for a point on a model's surface and
//! its outward normal, whether at least [`VisibilityOptions::min_views`] cameras see
//! it: it lies in front of the camera and inside its image, and its surface faces
//! the camera; with [`VisibilityOptions::occlusion`] also no cloud point stands in
//! front of it there (a depth map per camera, made once from the cloud, each point
//! splatted over the pixels its neighbourhood covers). The points no camera sees
//! count at [`VisibilityOptions::hidden_weight`] on the model's side of the fit's
//! cost ([`crate::FitOptions::views`]).

use crate::{LocalFrame, Result, TreeError};
use bridgerecon_geom::{Camera, Image, PointIndex};
use rayon::prelude::*;

/// Options of [`Visibility::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisibilityOptions {
    /// The depth maps' longer side in pixels (each camera's image scaled to it).
    pub resolution: u32,
    /// A point is seen when at least this many cameras see it (a cloud point needs
    /// two views to be triangulated).
    pub min_views: usize,
    /// Whether a point behind the cloud's surface (by more than
    /// [`VisibilityOptions::margin`] at its pixel of a depth map) is hidden from that
    /// camera. Off by default: on 20 synthetic test bridges the fitted models came
    /// out farther with it (mean Chamfer / height 0.0274 against 0.0262 without
    /// visibility, every hidden point left out): the members under a truss deck, out
    /// of every camera's sight behind its points, wandered off with nothing to hold
    /// them.
    pub occlusion: bool,
    /// With [`VisibilityOptions::occlusion`], a point behind the cloud's depth at its
    /// pixel by at most this (local units) still counts as seen: the cloud's noise,
    /// and a surface the cloud shows.
    pub margin: f64,
    /// Each cloud point covers a disc of this many times the cloud's median spacing
    /// (its nearest neighbour's distance) in the depth maps.
    pub splat: f64,
    /// A point no camera sees counts on the model's side of the fit's cost at this
    /// weight (a seen one at 1; 0: not at all). On the 100 synthetic test bridges
    /// (the towers' heights set, `bench/chamfer_parts.py`'s fits) the fitted models'
    /// mean Chamfer / height was 0.0248 without visibility, 0.0242 at 0 (median
    /// 0.0226 → 0.0231, closer on 47) and 0.0238 at 0.5 (median 0.0223, closer on
    /// 59): left out entirely, what the cameras cannot see has nothing to hold it.
    pub hidden_weight: f64,
}

impl Default for VisibilityOptions {
    /// Two views, no occlusion (else 200-pixel depth maps, a margin of 0.01 box
    /// heights, splats of 1.5 spacings).
    fn default() -> Self {
        VisibilityOptions {
            resolution: 200,
            min_views: 2,
            occlusion: false,
            margin: 0.01,
            splat: 1.5,
            hidden_weight: 0.5,
        }
    }
}

/// One camera in the bridge-local frame with its depth map of the cloud.
#[derive(Debug, Clone, PartialEq)]
struct View {
    /// Local point → camera frame (local units): `x_c = R x + t`.
    rotation: [[f64; 3]; 3],
    translation: [f64; 3],
    /// The projection centre, local frame.
    centre: [f64; 3],
    /// The camera scaled to the depth map's size.
    camera: Camera,
    width: usize,
    height: usize,
    /// Per pixel (row-major) the nearest cloud depth, `f32::INFINITY` where no
    /// point falls; empty without occlusion.
    depth: Vec<f32>,
}

impl View {
    fn to_cam(&self, p: &[f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + self.translation[i])
    }

    /// The pixel (column, row) of a camera-frame point in front of the camera. A
    /// point where the lens's distortion folds back (its pixel not off the principal
    /// point in its own direction, or a point a little farther off the axis landing
    /// no farther along it) is outside: the distortion polynomial maps points far off
    /// the field back into the image.
    fn pixel(&self, c: [f64; 3]) -> Option<(usize, usize)> {
        if c[2] <= 0.0 {
            return None;
        }
        let [u, v] = self.camera.cam_to_pixel(c)?;
        if c[0] != 0.0 || c[1] != 0.0 {
            let (fx, fy, cx, cy) = self.camera.intrinsics();
            let along = |u: f64, v: f64| (u - cx) / fx * c[0] + (v - cy) / fy * c[1];
            let [u2, v2] = self.camera.cam_to_pixel([1.01 * c[0], 1.01 * c[1], c[2]])?;
            let (s1, s2) = (along(u, v), along(u2, v2));
            if !(s1 > 0.0 && s2 > s1) {
                return None;
            }
        }
        (u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64)
            .then_some((u as usize, v as usize))
    }

    fn sees(&self, p: &[f64; 3], normal: &[f64; 3], margin: f64) -> bool {
        let to = [0, 1, 2].map(|k| self.centre[k] - p[k]);
        if normal[0] * to[0] + normal[1] * to[1] + normal[2] * to[2] < 0.0 {
            return false;
        }
        let c = self.to_cam(p);
        match self.pixel(c) {
            Some(_) if self.depth.is_empty() => true,
            Some((u, v)) => c[2] <= f64::from(self.depth[v * self.width + u]) + margin,
            None => false,
        }
    }
}

/// The cameras of a cloud with their depth maps ([`Visibility::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Visibility {
    views: Vec<View>,
    min_views: usize,
    margin: f64,
    hidden_weight: f64,
}

impl Visibility {
    /// The cameras `images` (COLMAP poses, world → camera, with their intrinsic
    /// cameras) in the local frame `frame`, each with a depth map of `cloud`
    /// (bridge-local points, what the fit reads). Errors: no cameras, no points, a
    /// non-finite point, or bad options.
    pub fn new(
        images: &[(&Camera, &Image)],
        frame: &LocalFrame,
        cloud: &[[f64; 3]],
        opts: &VisibilityOptions,
    ) -> Result<Visibility> {
        let bad = |m: String| TreeError::invalid(crate::path::ROOT, m);
        if images.is_empty() {
            return Err(bad("visibility needs at least one camera".into()));
        }
        if cloud.is_empty() {
            return Err(bad("visibility needs at least one cloud point".into()));
        }
        if opts.resolution < 8
            || opts.min_views == 0
            || !(opts.margin.is_finite() && opts.margin >= 0.0)
            || !(opts.splat.is_finite() && opts.splat >= 0.0)
            || !(0.0..=1.0).contains(&opts.hidden_weight)
        {
            return Err(bad(format!(
                "visibility options need resolution >= 8, min_views >= 1, margin >= 0 \
                 splat >= 0 and hidden_weight in [0, 1], got {opts:?}"
            )));
        }
        frame.check(crate::path::ROOT)?;
        if let Some(i) = cloud.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(bad(format!(
                "visibility: cloud point {i} is not finite: {:?}",
                cloud[i]
            )));
        }
        let radius = if opts.occlusion {
            opts.splat * median_spacing(cloud)
        } else {
            0.0
        };
        // local → world: x_w = k Q x + o; x_c = R x_w + t = k (R Q x + (R o + t) / k)
        let to_world = frame.to_world_affine();
        let k = frame.scale();
        let views = images
            .par_iter()
            .map(|(camera, image)| {
                let r = image.rotation();
                let q = to_world.linear;
                let rotation = [0, 1, 2].map(|i| {
                    [0, 1, 2].map(|j| (0..3).map(|m| r[(i, m)] * q[m][j]).sum::<f64>() / k)
                });
                let o = to_world.translation;
                let translation = [0, 1, 2]
                    .map(|i| ((0..3).map(|m| r[(i, m)] * o[m]).sum::<f64>() + image.tvec[i]) / k);
                // the centre: R x + t = 0, R orthonormal
                let centre = [0, 1, 2]
                    .map(|j| -(0..3).map(|i| rotation[i][j] * translation[i]).sum::<f64>());
                let long = camera.width.max(camera.height).max(1) as f64;
                let s = f64::from(opts.resolution) / long;
                let width = ((camera.width as f64 * s).round() as usize).max(1);
                let height = ((camera.height as f64 * s).round() as usize).max(1);
                let mut view = View {
                    rotation,
                    translation,
                    centre,
                    camera: camera.scaled(width as u64, height as u64),
                    width,
                    height,
                    depth: Vec::new(),
                };
                if !opts.occlusion {
                    return view;
                }
                view.depth = vec![f32::INFINITY; width * height];
                let (fx, fy, _, _) = view.camera.intrinsics();
                for p in cloud {
                    let c = view.to_cam(p);
                    let Some((u, v)) = view.pixel(c) else {
                        continue;
                    };
                    let z = c[2] as f32;
                    let ru = (fx * radius / c[2]).floor().max(0.0) as usize;
                    let rv = (fy * radius / c[2]).floor().max(0.0) as usize;
                    for y in v.saturating_sub(rv)..(v + rv + 1).min(height) {
                        for x in u.saturating_sub(ru)..(u + ru + 1).min(width) {
                            let d = &mut view.depth[y * width + x];
                            if z < *d {
                                *d = z;
                            }
                        }
                    }
                }
                view
            })
            .collect();
        Ok(Visibility {
            views,
            min_views: opts.min_views,
            margin: opts.margin,
            hidden_weight: opts.hidden_weight,
        })
    }

    /// Whether at least `min_views` cameras see the surface point `p` with outward
    /// `normal` (both local; a zero normal faces every camera).
    pub fn sees(&self, p: &[f64; 3], normal: &[f64; 3]) -> bool {
        self.views
            .iter()
            .filter(|v| v.sees(p, normal, self.margin))
            .take(self.min_views)
            .count()
            >= self.min_views
    }

    /// [`VisibilityOptions::hidden_weight`].
    pub fn hidden_weight(&self) -> f64 {
        self.hidden_weight
    }

    /// The number of cameras.
    pub fn len(&self) -> usize {
        self.views.len()
    }

    /// Whether there are no cameras (never: [`Visibility::new`] refuses none).
    pub fn is_empty(&self) -> bool {
        self.views.is_empty()
    }
}

/// The median distance from a cloud point to its nearest neighbour (over at most
/// 2000 evenly chosen points, each against the points not chosen); 0 for a cloud
/// of one point.
fn median_spacing(cloud: &[[f64; 3]]) -> f64 {
    let stride = cloud.len().div_ceil(2000).max(2);
    let (query, rest): (Vec<_>, Vec<_>) =
        cloud.iter().enumerate().partition(|(i, _)| i % stride == 0);
    let rest: Vec<[f64; 3]> = rest.into_iter().map(|(_, p)| *p).collect();
    let Ok(index) = PointIndex::new(&rest) else {
        return 0.0;
    };
    let mut d: Vec<f64> = query.iter().map(|(_, p)| index.nearest(p).1).collect();
    d.sort_by(f64::total_cmp);
    d.get(d.len() / 2).copied().unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use bridgerecon_geom::CameraModel;

    /// Two cameras 5 units above the origin, 0.5 apart, looking down.
    fn owned() -> Vec<(Camera, Image)> {
        let cam = Camera::new(
            1,
            CameraModel::Pinhole,
            400,
            300,
            vec![300.0, 300.0, 200.0, 150.0],
        )
        .expect("camera");
        [[-0.25, 0.0, 5.0], [0.25, 0.0, 5.0]]
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                let im = Image::look_at(i as u32 + 1, 1, "v", c, [0.0, 0.0, 0.0], [0.0, 1.0, 0.0])
                    .expect("pose");
                (cam.clone(), im)
            })
            .collect()
    }

    fn refs(v: &[(Camera, Image)]) -> Vec<(&Camera, &Image)> {
        v.iter().map(|(c, i)| (c, i)).collect()
    }

    /// A 2 × 2 plate of points at z = 0.
    fn plate() -> Vec<[f64; 3]> {
        (0..81)
            .flat_map(|i| {
                (0..81).map(move |j| [-1.0 + 0.025 * i as f64, -1.0 + 0.025 * j as f64, 0.0])
            })
            .collect()
    }

    #[test]
    fn a_surface_is_seen_in_front_of_the_cloud_facing_the_cameras_in_their_images() {
        let cams = owned();
        let occluding = VisibilityOptions {
            occlusion: true,
            ..VisibilityOptions::default()
        };
        let v = Visibility::new(&refs(&cams), &LocalFrame::default(), &plate(), &occluding)
            .expect("visibility");
        assert_eq!(v.len(), 2);
        let up = [0.0, 0.0, 1.0];
        assert!(v.sees(&[0.1, 0.2, 0.0], &up), "on the plate");
        assert!(v.sees(&[0.1, 0.2, 0.005], &up), "within the margin");
        assert!(v.sees(&[0.1, 0.2, 1.0], &up), "above it");
        assert!(v.sees(&[0.1, 0.2, 1.0], &[0.0; 3]), "no normal");
        assert!(!v.sees(&[0.1, 0.2, -0.3], &up), "under the plate");
        assert!(!v.sees(&[0.1, 0.2, 1.0], &[0.0, 0.0, -1.0]), "facing away");
        assert!(!v.sees(&[20.0, 0.0, 0.0], &up), "outside the images");
        assert!(!v.sees(&[0.0, 0.0, 6.0], &up), "behind the cameras");
        // a point off the plate's edge, under its level, is seen: nothing is in front
        assert!(v.sees(&[1.5, 0.0, -0.3], &up));
        // without occlusion, what faces the cameras in their images is seen
        let plain = Visibility::new(
            &refs(&cams),
            &LocalFrame::default(),
            &plate(),
            &VisibilityOptions::default(),
        )
        .expect("plain");
        assert!(plain.sees(&[0.1, 0.2, -0.3], &up), "under the plate");
        assert!(
            !plain.sees(&[0.1, 0.2, 1.0], &[0.0, 0.0, -1.0]),
            "facing away"
        );
        assert!(!plain.sees(&[20.0, 0.0, 0.0], &up), "outside the images");
        // three views needed, two cameras: nothing is seen
        let three = VisibilityOptions {
            min_views: 3,
            ..VisibilityOptions::default()
        };
        let v3 =
            Visibility::new(&refs(&cams), &LocalFrame::default(), &plate(), &three).expect("3");
        assert!(!v3.sees(&[0.1, 0.2, 1.0], &up));
    }

    #[test]
    fn cameras_are_taken_into_the_local_frame() {
        // the same scene with the bridge's frame turned, shifted and 10 m a unit: the
        // cameras stay in the world, the cloud and the queries are local
        let f = LocalFrame::from_obb7([30.0, -20.0, 0.7, 40.0, 20.0, 5.0, 10.0]).expect("frame");
        let world_cams: Vec<(Camera, Image)> = owned()
            .into_iter()
            .map(|(c, _)| c)
            .zip([[-2.5, 0.0, 50.0], [2.5, 0.0, 50.0]])
            .enumerate()
            .map(|(i, (c, p))| {
                let centre = f.to_world(p.map(|x| x / 10.0));
                let im = Image::look_at(
                    i as u32 + 1,
                    1,
                    "v",
                    centre,
                    f.to_world([0.0; 3]),
                    [0.0, 1.0, 0.0],
                )
                .expect("pose");
                (c, im)
            })
            .collect();
        let occluding = VisibilityOptions {
            occlusion: true,
            ..VisibilityOptions::default()
        };
        let v = Visibility::new(&refs(&world_cams), &f, &plate(), &occluding).expect("vis");
        let up = [0.0, 0.0, 1.0];
        assert!(v.sees(&[0.1, 0.2, 0.0], &up));
        assert!(v.sees(&[0.1, 0.2, 0.2], &up));
        assert!(!v.sees(&[0.1, 0.2, -0.3], &up));
        assert!(!v.sees(&[0.1, 0.2, 0.2], &[0.0, 0.0, -1.0]));
        assert!(!v.sees(&[20.0, 0.0, 0.0], &up));
    }

    /// A lens with strong barrel distortion maps a point far off its field back into
    /// the image (normalised x 1.6: 1.6 (1 - 0.5 · 1.6²) = -0.45); it is not seen.
    #[test]
    fn points_far_off_a_distorted_lens_field_are_outside() {
        let cam = Camera::new(
            1,
            CameraModel::SimpleRadial,
            400,
            300,
            vec![150.0, 200.0, 150.0, -0.5],
        )
        .expect("camera");
        assert!(cam
            .cam_to_pixel([1.6, 0.0, 1.0])
            .is_some_and(|[u, _]| (0.0..400.0).contains(&u)));
        let im =
            Image::look_at(1, 1, "v", [0.0, 0.0, 5.0], [0.0; 3], [0.0, 1.0, 0.0]).expect("pose");
        let one = VisibilityOptions {
            min_views: 1,
            ..VisibilityOptions::default()
        };
        let v =
            Visibility::new(&[(&cam, &im)], &LocalFrame::default(), &plate(), &one).expect("vis");
        // looking down from z = 5 the camera's x is the world's x
        assert!(v.sees(&[0.5, 0.0, 0.0], &[0.0; 3]));
        assert!(!v.sees(&[8.0, 0.0, 0.0], &[0.0; 3]), "1.6 off the axis");
    }

    #[test]
    fn bad_input_is_refused_by_name() {
        let cams = owned();
        let f = LocalFrame::default();
        let o = VisibilityOptions::default();
        let e = Visibility::new(&[], &f, &plate(), &o).expect_err("no cameras");
        assert!(e.to_string().contains("camera"), "{e}");
        let e = Visibility::new(&refs(&cams), &f, &[], &o).expect_err("no points");
        assert!(e.to_string().contains("cloud point"), "{e}");
        let e = Visibility::new(&refs(&cams), &f, &[[0.0, f64::NAN, 0.0]], &o).expect_err("NaN");
        assert!(e.to_string().contains("point 0 is not finite"), "{e}");
        for bad in [
            VisibilityOptions { resolution: 4, ..o },
            VisibilityOptions { min_views: 0, ..o },
            VisibilityOptions { margin: -1.0, ..o },
            VisibilityOptions {
                splat: f64::NAN,
                ..o
            },
            VisibilityOptions {
                hidden_weight: 1.5,
                ..o
            },
        ] {
            let e = Visibility::new(&refs(&cams), &f, &plate(), &bad).expect_err("bad options");
            assert!(e.to_string().contains("visibility options"), "{e}");
        }
    }
}
