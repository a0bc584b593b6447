//! bridgerecon-geom: the geometry every other crate stands on.
//!
//! * [`PointCloud`] and [`TriMesh`] — positions are stored as `f64` metres in the
//!   world (COLMAP) frame. A UTM-sized coordinate (≈ 5·10⁶ m) keeps sub-micrometre
//!   precision in `f64`, while `f32` would round it to 0.5 m; so storage is `f64`
//!   and kernels that want speed (the Chamfer KD-tree) convert to `f32` *after*
//!   subtracting a common origin (see [`chamfer`]).
//! * [`camera`] — COLMAP camera models with distortion, projection and undistortion.
//! * [`colmap`] — COLMAP sparse models in text and binary, and the [`Workspace`] folder.
//! * [`io`] — PLY, LAS/LAZ, OBJ and glTF/GLB readers and writers.
//! * [`primitives`] — the cuboid (8) and cylinder (7) parameter forms and their meshes.
//! * [`sample`] — seeded area-weighted surface sampling.
//! * [`chamfer`] — symmetric Chamfer, F-score, Hausdorff in one pass (kiddo + rayon).
//!
//! Conventions (shared with every crate, see DESIGN.md): world frame = COLMAP frame;
//! COLMAP quaternions are world-to-camera, stored `qw qx qy qz`; pixel centres are at
//! `+0.5` (COLMAP convention: the top-left pixel's centre is `(0.5, 0.5)`).

#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod camera;
pub mod chamfer;
pub mod colmap;
mod error;
pub mod io;
pub mod marching_cubes;
pub mod nearest;
pub mod primitives;
pub mod sample;
pub mod simplify;
mod types;

pub use camera::{Camera, CameraModel};
pub use chamfer::{chamfer, ChamferOptions, ChamferReport, Precision};
pub use colmap::{Image, Reconstruction, Workspace};
pub use error::{GeomError, Result};
pub use nearest::{PointIndex, RadiusIndex};
pub use primitives::{section_frame, Cuboid, Cylinder};
pub use simplify::simplify;
pub use types::{Aabb, PointCloud, TriMesh};
