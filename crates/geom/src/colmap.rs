//! COLMAP sparse models (`cameras`, `images`, `points3D` in text or binary, as COLMAP
//! writes them) and the [`Workspace`] folder layout.
//!
//! Poses are COLMAP's: `qvec = (qw, qx, qy, qz)` and `tvec` map world to camera,
//! `p_cam = R(q)·p_world + t`. COLMAP 4 models also carry `rigs` and `frames` files;
//! they are accepted and reported, and poses are taken from the `images` file, which
//! COLMAP 4 still writes in the same layout.

use crate::camera::{Camera, CameraModel};
use crate::{GeomError, Result};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A 2D keypoint of an image; `point3d_id` is the 3D point it observes, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point2D {
    pub xy: [f64; 2],
    pub point3d_id: Option<u64>,
}

/// A registered image: its pose (world → camera), camera and keypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub id: u32,
    /// `(qw, qx, qy, qz)`, world-to-camera rotation.
    pub qvec: [f64; 4],
    /// World-to-camera translation.
    pub tvec: [f64; 3],
    pub camera_id: u32,
    pub name: String,
    pub points2d: Vec<Point2D>,
}

impl Image {
    /// The world-to-camera rotation matrix of the normalised `qvec`.
    pub fn rotation(&self) -> Matrix3<f64> {
        let q = Quaternion::new(self.qvec[0], self.qvec[1], self.qvec[2], self.qvec[3]);
        *UnitQuaternion::from_quaternion(q)
            .to_rotation_matrix()
            .matrix()
    }
    /// World point → camera frame.
    pub fn world_to_cam(&self, p: [f64; 3]) -> [f64; 3] {
        let c = self.rotation() * Vector3::new(p[0], p[1], p[2])
            + Vector3::new(self.tvec[0], self.tvec[1], self.tvec[2]);
        [c.x, c.y, c.z]
    }
    /// The projection centre in the world, `-Rᵀ t`.
    pub fn center(&self) -> [f64; 3] {
        let c =
            -(self.rotation().transpose() * Vector3::new(self.tvec[0], self.tvec[1], self.tvec[2]));
        [c.x, c.y, c.z]
    }
    /// An image at `center` looking at `target` with `up` roughly up in the picture
    /// (COLMAP camera: x right, y down, z forward). `None` if `target == center` or
    /// `up` is parallel to the viewing direction.
    pub fn look_at(
        id: u32,
        camera_id: u32,
        name: impl Into<String>,
        center: [f64; 3],
        target: [f64; 3],
        up: [f64; 3],
    ) -> Option<Image> {
        let c = Vector3::from(center);
        let z = (Vector3::from(target) - c).try_normalize(1e-12)?;
        let x = z.cross(&Vector3::from(up)).try_normalize(1e-9)?;
        let y = z.cross(&x);
        let r = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
        let q = UnitQuaternion::from_matrix(&r);
        let t = -(r * c);
        Some(Image {
            id,
            qvec: [q.w, q.i, q.j, q.k],
            tvec: [t.x, t.y, t.z],
            camera_id,
            name: name.into(),
            points2d: Vec::new(),
        })
    }
}

/// A triangulated point with its colour, reprojection error and track
/// `(image_id, point2d_idx)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Point3D {
    pub xyz: [f64; 3],
    pub rgb: [u8; 3],
    pub error: f64,
    pub track: Vec<(u32, u32)>,
}

/// On-disk encoding of a sparse model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum ModelFormat {
    Text,
    Binary,
}

/// A COLMAP sparse model.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Reconstruction {
    pub cameras: BTreeMap<u32, Camera>,
    pub images: BTreeMap<u32, Image>,
    pub points3d: BTreeMap<u64, Point3D>,
    /// Names of COLMAP 4 rig/frame files found beside the model (accepted, not used).
    pub rig_files: Vec<String>,
}

fn exists(dir: &Path, stem: &str, ext: &str) -> bool {
    dir.join(format!("{stem}.{ext}")).is_file()
}

impl Reconstruction {
    /// Which encoding `dir` holds: binary when `cameras.bin`, `images.bin` and
    /// `points3D.bin` all exist, else text when the three `.txt` files exist.
    pub fn detect(dir: &Path) -> Result<ModelFormat> {
        let all = |ext| {
            ["cameras", "images", "points3D"]
                .iter()
                .all(|s| exists(dir, s, ext))
        };
        if all("bin") {
            Ok(ModelFormat::Binary)
        } else if all("txt") {
            Ok(ModelFormat::Text)
        } else {
            let missing: Vec<String> = ["cameras", "images", "points3D"]
                .iter()
                .filter(|s| !exists(dir, s, "bin") && !exists(dir, s, "txt"))
                .map(|s| format!("{s}.bin|txt"))
                .collect();
            Err(GeomError::Workspace {
                path: dir.to_path_buf(),
                message: format!(
                    "not a COLMAP sparse model: missing {} (expected cameras, images and points3D as .bin or .txt)",
                    if missing.is_empty() { "a consistent set of one encoding".to_string() } else { missing.join(", ") }
                ),
            })
        }
    }

    /// Reads the model in `dir`, binary or text (see [`Reconstruction::detect`]).
    pub fn read(dir: &Path) -> Result<Reconstruction> {
        let mut r = match Self::detect(dir)? {
            ModelFormat::Binary => Self::read_binary(dir)?,
            ModelFormat::Text => Self::read_text(dir)?,
        };
        for f in ["rigs.txt", "frames.txt", "rigs.bin", "frames.bin"] {
            if dir.join(f).is_file() {
                r.rig_files.push(f.to_string());
            }
        }
        r.check_references(dir)?;
        Ok(r)
    }

    fn check_references(&self, dir: &Path) -> Result<()> {
        for im in self.images.values() {
            if !self.cameras.contains_key(&im.camera_id) {
                return Err(GeomError::Workspace {
                    path: dir.to_path_buf(),
                    message: format!(
                        "image {} ({}) refers to camera {}, which the model does not have",
                        im.id, im.name, im.camera_id
                    ),
                });
            }
        }
        Ok(())
    }

    /// Reads `cameras.txt`, `images.txt` and `points3D.txt` from `dir`.
    pub fn read_text(dir: &Path) -> Result<Reconstruction> {
        let mut r = Reconstruction::default();
        let path = dir.join("cameras.txt");
        for (ln, line) in text_lines(&path)? {
            let t: Vec<&str> = line.split_whitespace().collect();
            let at = |m: String| GeomError::parse(&path, format!("line {ln}"), m);
            if t.len() < 4 {
                return Err(at(format!(
                    "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[], found {} fields",
                    t.len()
                )));
            }
            let id: u32 = num(t[0]).map_err(|m| at(format!("CAMERA_ID: {m}")))?;
            let model = CameraModel::from_name(t[1])
                .ok_or_else(|| at(format!("unknown or unsupported camera model {:?}", t[1])))?;
            let width = num(t[2]).map_err(|m| at(format!("WIDTH: {m}")))?;
            let height = num(t[3]).map_err(|m| at(format!("HEIGHT: {m}")))?;
            let params = t[4..]
                .iter()
                .map(|s| num::<f64>(s))
                .collect::<std::result::Result<Vec<_>, _>>()
                .map_err(|m| at(format!("PARAMS: {m}")))?;
            let cam =
                Camera::new(id, model, width, height, params).map_err(|e| at(e.to_string()))?;
            if r.cameras.insert(id, cam).is_some() {
                return Err(at(format!("camera {id} appears twice")));
            }
        }
        let path = dir.join("images.txt");
        let lines = text_lines(&path)?;
        let mut it = lines.into_iter();
        while let Some((ln, line)) = it.next() {
            let at = |l: usize, m: String| GeomError::parse(&path, format!("line {l}"), m);
            let t: Vec<&str> = line.split_whitespace().collect();
            if t.len() < 10 {
                return Err(at(
                    ln,
                    format!(
                        "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, found {} fields",
                        t.len()
                    ),
                ));
            }
            let f =
                |k: usize, what: &str| num::<f64>(t[k]).map_err(|m| at(ln, format!("{what}: {m}")));
            let id: u32 = num(t[0]).map_err(|m| at(ln, format!("IMAGE_ID: {m}")))?;
            let qvec = [f(1, "QW")?, f(2, "QX")?, f(3, "QY")?, f(4, "QZ")?];
            let tvec = [f(5, "TX")?, f(6, "TY")?, f(7, "TZ")?];
            let camera_id: u32 = num(t[8]).map_err(|m| at(ln, format!("CAMERA_ID: {m}")))?;
            // A name may contain spaces: everything after CAMERA_ID.
            let name = nth_field_rest(&line, 9).to_string();
            // The points line follows; COLMAP writes an empty line for no points, which
            // text_lines keeps (only comments are dropped).
            let mut points2d = Vec::new();
            if let Some((ln2, pl)) = it.next() {
                let p: Vec<&str> = pl.split_whitespace().collect();
                if !p.len().is_multiple_of(3) {
                    return Err(at(
                        ln2,
                        format!(
                            "POINTS2D must be triples (X Y POINT3D_ID), found {} numbers",
                            p.len()
                        ),
                    ));
                }
                for c in p.chunks(3) {
                    let x = num::<f64>(c[0]).map_err(|m| at(ln2, format!("X: {m}")))?;
                    let y = num::<f64>(c[1]).map_err(|m| at(ln2, format!("Y: {m}")))?;
                    let pid = num::<i64>(c[2]).map_err(|m| at(ln2, format!("POINT3D_ID: {m}")))?;
                    points2d.push(Point2D {
                        xy: [x, y],
                        point3d_id: if pid < 0 { None } else { Some(pid as u64) },
                    });
                }
            }
            if r.images
                .insert(
                    id,
                    Image {
                        id,
                        qvec,
                        tvec,
                        camera_id,
                        name,
                        points2d,
                    },
                )
                .is_some()
            {
                return Err(at(ln, format!("image {id} appears twice")));
            }
        }
        let path = dir.join("points3D.txt");
        for (ln, line) in text_lines(&path)? {
            let at = |m: String| GeomError::parse(&path, format!("line {ln}"), m);
            let t: Vec<&str> = line.split_whitespace().collect();
            if t.len() < 8 || !(t.len() - 8).is_multiple_of(2) {
                return Err(at(format!(
                    "expected POINT3D_ID X Y Z R G B ERROR TRACK[] (pairs), found {} fields",
                    t.len()
                )));
            }
            let id: u64 = num(t[0]).map_err(|m| at(format!("POINT3D_ID: {m}")))?;
            let c = |k: usize| num::<f64>(t[k]).map_err(|m| at(format!("coordinate: {m}")));
            let u = |k: usize| num::<u8>(t[k]).map_err(|m| at(format!("colour: {m}")));
            let track = t[8..]
                .chunks(2)
                .map(|p| Ok((num::<u32>(p[0])?, num::<u32>(p[1])?)))
                .collect::<std::result::Result<Vec<_>, String>>()
                .map_err(|m| at(format!("TRACK: {m}")))?;
            let p = Point3D {
                xyz: [c(1)?, c(2)?, c(3)?],
                rgb: [u(4)?, u(5)?, u(6)?],
                error: c(7)?,
                track,
            };
            if r.points3d.insert(id, p).is_some() {
                return Err(at(format!("point {id} appears twice")));
            }
        }
        Ok(r)
    }

    /// Writes the three text files into `dir` (created if needed), as COLMAP does.
    /// Each file is written to a temporary name and renamed when complete.
    pub fn write_text(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| GeomError::io(dir, e))?;
        let mut s = String::new();
        s.push_str("# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n");
        let _ = writeln!(s, "# Number of cameras: {}", self.cameras.len());
        for c in self.cameras.values() {
            let _ = write!(s, "{} {} {} {}", c.id, c.model.name(), c.width, c.height);
            for p in &c.params {
                let _ = write!(s, " {p}");
            }
            s.push('\n');
        }
        write_atomic(&dir.join("cameras.txt"), s.as_bytes())?;

        let mut s = String::new();
        let obs: usize = self
            .images
            .values()
            .map(|i| i.points2d.iter().filter(|p| p.point3d_id.is_some()).count())
            .sum();
        let mean = if self.images.is_empty() {
            0.0
        } else {
            obs as f64 / self.images.len() as f64
        };
        s.push_str("# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n");
        let _ = writeln!(
            s,
            "# Number of images: {}, mean observations per image: {mean}",
            self.images.len()
        );
        for im in self.images.values() {
            if im.name.is_empty() || im.name.contains(char::is_whitespace) {
                return Err(GeomError::Invalid(format!(
                    "image {}: name {:?} is empty or contains whitespace, which COLMAP's text format cannot hold; write the model as binary",
                    im.id, im.name
                )));
            }
            let [qw, qx, qy, qz] = im.qvec;
            let [tx, ty, tz] = im.tvec;
            let _ = writeln!(
                s,
                "{} {qw} {qx} {qy} {qz} {tx} {ty} {tz} {} {}",
                im.id, im.camera_id, im.name
            );
            let mut first = true;
            for p in &im.points2d {
                if !first {
                    s.push(' ');
                }
                first = false;
                match p.point3d_id {
                    Some(id) => {
                        let _ = write!(s, "{} {} {id}", p.xy[0], p.xy[1]);
                    }
                    None => {
                        let _ = write!(s, "{} {} -1", p.xy[0], p.xy[1]);
                    }
                }
            }
            s.push('\n');
        }
        write_atomic(&dir.join("images.txt"), s.as_bytes())?;

        let mut s = String::new();
        let tl: usize = self.points3d.values().map(|p| p.track.len()).sum();
        let mean = if self.points3d.is_empty() {
            0.0
        } else {
            tl as f64 / self.points3d.len() as f64
        };
        s.push_str("# 3D point list with one line of data per point:\n#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n");
        let _ = writeln!(
            s,
            "# Number of points: {}, mean track length: {mean}",
            self.points3d.len()
        );
        for (id, p) in &self.points3d {
            let _ = write!(
                s,
                "{id} {} {} {} {} {} {} {}",
                p.xyz[0], p.xyz[1], p.xyz[2], p.rgb[0], p.rgb[1], p.rgb[2], p.error
            );
            for (i, k) in &p.track {
                let _ = write!(s, " {i} {k}");
            }
            s.push('\n');
        }
        write_atomic(&dir.join("points3D.txt"), s.as_bytes())
    }

    /// Reads `cameras.bin`, `images.bin` and `points3D.bin` from `dir`.
    pub fn read_binary(dir: &Path) -> Result<Reconstruction> {
        let mut r = Reconstruction::default();
        let path = dir.join("cameras.bin");
        let data = read_file(&path)?;
        let mut c = Cursor::new(&data, &path);
        let n = c.u64("number of cameras")?;
        c.check_count(n, 24, "cameras")?;
        for _ in 0..n {
            let at = c.pos;
            let id = c.u32("CAMERA_ID")?;
            let model_id = c.i32("MODEL_ID")?;
            let model = CameraModel::from_id(model_id).ok_or_else(|| {
                c.err_at(
                    at + 4,
                    format!("camera {id}: unknown or unsupported model id {model_id}"),
                )
            })?;
            let width = c.u64("WIDTH")?;
            let height = c.u64("HEIGHT")?;
            let mut params = Vec::with_capacity(model.num_params());
            for _ in 0..model.num_params() {
                params.push(c.f64("PARAMS")?);
            }
            let cam = Camera::new(id, model, width, height, params)
                .map_err(|e| c.err_at(at, e.to_string()))?;
            r.cameras.insert(id, cam);
        }
        c.finish()?;

        let path = dir.join("images.bin");
        let data = read_file(&path)?;
        let mut c = Cursor::new(&data, &path);
        let n = c.u64("number of images")?;
        c.check_count(n, 64, "images")?;
        for _ in 0..n {
            let id = c.u32("IMAGE_ID")?;
            let qvec = [c.f64("QW")?, c.f64("QX")?, c.f64("QY")?, c.f64("QZ")?];
            let tvec = [c.f64("TX")?, c.f64("TY")?, c.f64("TZ")?];
            let camera_id = c.u32("CAMERA_ID")?;
            let name = c.cstr("NAME")?;
            let np = c.u64("number of 2D points")?;
            c.check_count(np, 24, "2D points")?;
            let mut points2d = Vec::with_capacity(np as usize);
            for _ in 0..np {
                let x = c.f64("X")?;
                let y = c.f64("Y")?;
                let pid = c.u64("POINT3D_ID")?;
                points2d.push(Point2D {
                    xy: [x, y],
                    point3d_id: if pid == u64::MAX { None } else { Some(pid) },
                });
            }
            r.images.insert(
                id,
                Image {
                    id,
                    qvec,
                    tvec,
                    camera_id,
                    name,
                    points2d,
                },
            );
        }
        c.finish()?;

        let path = dir.join("points3D.bin");
        let data = read_file(&path)?;
        let mut c = Cursor::new(&data, &path);
        let n = c.u64("number of points")?;
        c.check_count(n, 43, "points")?;
        for _ in 0..n {
            let id = c.u64("POINT3D_ID")?;
            let xyz = [c.f64("X")?, c.f64("Y")?, c.f64("Z")?];
            let rgb = [c.u8("R")?, c.u8("G")?, c.u8("B")?];
            let error = c.f64("ERROR")?;
            let tl = c.u64("track length")?;
            c.check_count(tl, 8, "track elements")?;
            let mut track = Vec::with_capacity(tl as usize);
            for _ in 0..tl {
                track.push((c.u32("IMAGE_ID")?, c.u32("POINT2D_IDX")?));
            }
            r.points3d.insert(
                id,
                Point3D {
                    xyz,
                    rgb,
                    error,
                    track,
                },
            );
        }
        c.finish()?;
        Ok(r)
    }

    /// Writes the three binary files into `dir` (created if needed), as COLMAP does.
    pub fn write_binary(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| GeomError::io(dir, e))?;
        let mut b: Vec<u8> = Vec::new();
        b.extend((self.cameras.len() as u64).to_le_bytes());
        for c in self.cameras.values() {
            b.extend(c.id.to_le_bytes());
            b.extend(c.model.id().to_le_bytes());
            b.extend(c.width.to_le_bytes());
            b.extend(c.height.to_le_bytes());
            for p in &c.params {
                b.extend(p.to_le_bytes());
            }
        }
        write_atomic(&dir.join("cameras.bin"), &b)?;
        let mut b: Vec<u8> = Vec::new();
        b.extend((self.images.len() as u64).to_le_bytes());
        for im in self.images.values() {
            b.extend(im.id.to_le_bytes());
            for q in im.qvec {
                b.extend(q.to_le_bytes());
            }
            for t in im.tvec {
                b.extend(t.to_le_bytes());
            }
            b.extend(im.camera_id.to_le_bytes());
            b.extend(im.name.as_bytes());
            b.push(0);
            b.extend((im.points2d.len() as u64).to_le_bytes());
            for p in &im.points2d {
                b.extend(p.xy[0].to_le_bytes());
                b.extend(p.xy[1].to_le_bytes());
                b.extend(p.point3d_id.unwrap_or(u64::MAX).to_le_bytes());
            }
        }
        write_atomic(&dir.join("images.bin"), &b)?;
        let mut b: Vec<u8> = Vec::new();
        b.extend((self.points3d.len() as u64).to_le_bytes());
        for (id, p) in &self.points3d {
            b.extend(id.to_le_bytes());
            for x in p.xyz {
                b.extend(x.to_le_bytes());
            }
            b.extend(p.rgb);
            b.extend(p.error.to_le_bytes());
            b.extend((p.track.len() as u64).to_le_bytes());
            for (i, k) in &p.track {
                b.extend(i.to_le_bytes());
                b.extend(k.to_le_bytes());
            }
        }
        write_atomic(&dir.join("points3D.bin"), &b)
    }

    /// Writes in the given encoding.
    pub fn write(&self, dir: &Path, format: ModelFormat) -> Result<()> {
        match format {
            ModelFormat::Text => self.write_text(dir),
            ModelFormat::Binary => self.write_binary(dir),
        }
    }

    /// The camera of image `image_id`.
    pub fn camera_of(&self, image: &Image) -> Option<&Camera> {
        self.cameras.get(&image.camera_id)
    }
}

fn nth_field_rest(line: &str, n: usize) -> &str {
    let mut rest = line.trim_start();
    for _ in 0..n {
        match rest.find(char::is_whitespace) {
            Some(i) => rest = rest[i..].trim_start(),
            None => return "",
        }
    }
    rest.trim_end()
}

fn num<T: std::str::FromStr>(s: &str) -> std::result::Result<T, String> {
    s.parse::<T>()
        .map_err(|_| format!("cannot parse {s:?} as {}", std::any::type_name::<T>()))
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| GeomError::io(path, e))
}

/// Non-comment lines with their 1-based numbers. Blank lines are kept only in
/// `images.txt`-style files where they carry meaning; callers of other files skip them.
fn text_lines(path: &Path) -> Result<Vec<(usize, String)>> {
    let data = read_file(path)?;
    let text = String::from_utf8(data).map_err(|e| {
        GeomError::parse(
            path,
            format!("byte {}", e.utf8_error().valid_up_to()),
            "not valid UTF-8 text",
        )
    })?;
    let keep_blank = path.file_name().is_some_and(|n| n == "images.txt");
    Ok(text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with('#') && (keep_blank || !l.trim().is_empty()))
        .map(|(i, l)| (i + 1, l.to_string()))
        .collect())
}

/// Writes `bytes` to `path` through a temporary file in the same folder, renamed when
/// complete, so an interrupted write never leaves a file that looks finished.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = tmp_path(path);
    let res = (|| {
        let f = std::fs::File::create(&tmp)?;
        let mut w = BufWriter::new(f);
        w.write_all(bytes)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    res.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        GeomError::io(path, e)
    })
}

/// The temporary sibling `path` is written through: `.NAME.partial`.
pub fn tmp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}

/// A little-endian byte reader that names the file and byte offset in its errors.
pub(crate) struct Cursor<'a> {
    data: &'a [u8],
    pub(crate) pos: usize,
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    pub(crate) fn new(data: &'a [u8], path: &'a Path) -> Self {
        Cursor { data, pos: 0, path }
    }
    pub(crate) fn err_at(&self, pos: usize, msg: String) -> GeomError {
        GeomError::parse(self.path, format!("byte {pos}"), msg)
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        if self.data.len() - self.pos < n {
            return Err(self.err_at(
                self.pos,
                format!(
                    "file ends while reading {what} ({n} bytes needed, {} left): truncated?",
                    self.data.len() - self.pos
                ),
            ));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn arr<const N: usize>(&mut self, what: &str) -> Result<[u8; N]> {
        let s = self.take(N, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    pub(crate) fn u8(&mut self, what: &str) -> Result<u8> {
        Ok(self.arr::<1>(what)?[0])
    }
    pub(crate) fn u32(&mut self, what: &str) -> Result<u32> {
        Ok(u32::from_le_bytes(self.arr(what)?))
    }
    pub(crate) fn i32(&mut self, what: &str) -> Result<i32> {
        Ok(i32::from_le_bytes(self.arr(what)?))
    }
    pub(crate) fn u64(&mut self, what: &str) -> Result<u64> {
        Ok(u64::from_le_bytes(self.arr(what)?))
    }
    pub(crate) fn f64(&mut self, what: &str) -> Result<f64> {
        Ok(f64::from_le_bytes(self.arr(what)?))
    }
    fn cstr(&mut self, what: &str) -> Result<String> {
        let start = self.pos;
        let end = self.data[start..]
            .iter()
            .position(|&b| b == 0)
            .ok_or_else(|| {
                self.err_at(
                    start,
                    format!("{what}: no terminating NUL before the end of the file"),
                )
            })?;
        let s = std::str::from_utf8(&self.data[start..start + end])
            .map_err(|_| self.err_at(start, format!("{what} is not valid UTF-8")))?
            .to_string();
        self.pos = start + end + 1;
        Ok(s)
    }
    /// Rejects a count that could not fit in the rest of the file (`min_size` bytes each).
    fn check_count(&self, n: u64, min_size: u64, what: &str) -> Result<()> {
        let left = (self.data.len() - self.pos) as u64;
        if n.saturating_mul(min_size) > left {
            return Err(self.err_at(
                self.pos - 8,
                format!("header says {n} {what}, but only {left} bytes remain (at least {min_size} each): wrong count or truncated file"),
            ));
        }
        Ok(())
    }
    fn finish(&self) -> Result<()> {
        if self.pos != self.data.len() {
            return Err(self.err_at(
                self.pos,
                format!(
                    "{} unexpected bytes after the last record",
                    self.data.len() - self.pos
                ),
            ));
        }
        Ok(())
    }
}

/// What [`Workspace::open`] found in a workspace folder.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WorkspaceReport {
    pub found: Vec<String>,
    pub missing: Vec<String>,
    pub warnings: Vec<String>,
}

/// A COLMAP workspace folder: `images/`, `sparse/0/` (or `sparse/`), optional
/// `dense/fused.ply`.
#[derive(Debug, Clone)]
pub struct Workspace {
    pub root: PathBuf,
    pub images_dir: Option<PathBuf>,
    pub sparse_dir: PathBuf,
    pub sparse_format: ModelFormat,
    pub dense_ply: Option<PathBuf>,
    pub reconstruction: Reconstruction,
    pub report: WorkspaceReport,
}

impl Workspace {
    /// Opens `root`, reads its sparse model and reports what it found and what is
    /// missing. Fails only when there is no readable sparse model.
    pub fn open(root: &Path) -> Result<Workspace> {
        if !root.is_dir() {
            return Err(GeomError::Workspace {
                path: root.to_path_buf(),
                message: "not a folder (a COLMAP workspace holds images/, sparse/0/ and optionally dense/fused.ply)".into(),
            });
        }
        let mut found = Vec::new();
        let mut missing = Vec::new();
        let mut warnings = Vec::new();
        let candidates = [
            root.join("sparse/0"),
            root.join("sparse"),
            root.to_path_buf(),
        ];
        let sparse_dir = candidates
            .iter()
            .find(|d| Reconstruction::detect(d).is_ok())
            .cloned()
            .ok_or_else(|| GeomError::Workspace {
                path: root.to_path_buf(),
                message: "no sparse model: expected sparse/0/ or sparse/ with cameras, images and points3D (.bin or .txt)".into(),
            })?;
        let sparse_format = Reconstruction::detect(&sparse_dir)?;
        let reconstruction = Reconstruction::read(&sparse_dir)?;
        found.push(format!(
            "sparse model {} ({:?}): {} cameras, {} images, {} points",
            sparse_dir
                .strip_prefix(root)
                .unwrap_or(&sparse_dir)
                .display(),
            sparse_format,
            reconstruction.cameras.len(),
            reconstruction.images.len(),
            reconstruction.points3d.len()
        ));
        for f in &reconstruction.rig_files {
            found.push(format!(
                "COLMAP 4 {f} (accepted; poses read from the images file)"
            ));
        }
        let images_dir = root.join("images");
        let images_dir = if images_dir.is_dir() {
            let absent: Vec<&str> = reconstruction
                .images
                .values()
                .filter(|im| !images_dir.join(&im.name).is_file())
                .map(|im| im.name.as_str())
                .collect();
            found.push(format!(
                "images/ ({} of {} registered images present)",
                reconstruction.images.len() - absent.len(),
                reconstruction.images.len()
            ));
            if !absent.is_empty() {
                warnings.push(format!(
                    "{} registered images are missing from images/, e.g. {}",
                    absent.len(),
                    absent[0]
                ));
            }
            Some(images_dir)
        } else {
            missing.push("images/ (photographs; needed for masks and views)".into());
            None
        };
        let dense = root.join("dense/fused.ply");
        let dense_ply = if dense.is_file() {
            found.push("dense/fused.ply".into());
            Some(dense)
        } else {
            missing.push(
                "dense/fused.ply (dense cloud; the sparse points will be used instead)".into(),
            );
            None
        };
        Ok(Workspace {
            root: root.to_path_buf(),
            images_dir,
            sparse_dir,
            sparse_format,
            dense_ply,
            reconstruction,
            report: WorkspaceReport {
                found,
                missing,
                warnings,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Reconstruction {
        let mut r = Reconstruction::default();
        r.cameras.insert(
            1,
            Camera::new(
                1,
                CameraModel::OpenCv,
                640,
                480,
                vec![500.0, 510.0, 320.0, 240.0, -0.05, 0.01, 0.001, -0.002],
            )
            .expect("cam"),
        );
        r.cameras.insert(
            2,
            Camera::new(
                2,
                CameraModel::SimpleRadial,
                800,
                600,
                vec![700.0, 400.0, 300.0, 0.01],
            )
            .expect("cam"),
        );
        let mut im = Image::look_at(
            1,
            1,
            "dir/a_1.png",
            [10.0, 0.0, 5.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
        )
        .expect("pose");
        im.points2d = vec![
            Point2D {
                xy: [10.5, 20.25],
                point3d_id: Some(7),
            },
            Point2D {
                xy: [1.0, 2.0],
                point3d_id: None,
            },
        ];
        r.images.insert(1, im);
        let im2 = Image::look_at(
            3,
            2,
            "b.png",
            [0.0, 10.0, 5.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
        )
        .expect("pose");
        r.images.insert(3, im2);
        r.points3d.insert(
            7,
            Point3D {
                xyz: [0.1, -0.2, 0.3],
                rgb: [1, 2, 3],
                error: 0.5,
                track: vec![(1, 0)],
            },
        );
        r
    }

    #[test]
    fn text_and_binary_round_trip() {
        let d = tempfile::tempdir().expect("tmp");
        let r = sample();
        r.write_text(d.path()).expect("write");
        assert_eq!(Reconstruction::read_text(d.path()).expect("read"), r);
        let d2 = tempfile::tempdir().expect("tmp");
        r.write_binary(d2.path()).expect("write");
        assert_eq!(Reconstruction::read(d2.path()).expect("read"), r);
    }

    #[test]
    fn text_rejects_names_with_spaces() {
        let mut r = sample();
        if let Some(im) = r.images.get_mut(&1) {
            im.name = "a b.png".into();
        }
        let d = tempfile::tempdir().expect("tmp");
        let e = r.write_text(d.path()).unwrap_err().to_string();
        assert!(e.contains("write the model as binary"), "{e}");
        r.write_binary(d.path()).expect("binary holds any name");
        assert_eq!(
            Reconstruction::read_binary(d.path()).expect("read").images[&1].name,
            "a b.png"
        );
    }

    #[test]
    fn look_at_points_the_camera() {
        let im = Image::look_at(
            1,
            1,
            "a",
            [10.0, 0.0, 5.0],
            [0.0, 0.0, 5.0],
            [0.0, 0.0, 1.0],
        )
        .expect("pose");
        let p = im.world_to_cam([0.0, 0.0, 5.0]);
        assert!(p[0].abs() < 1e-12 && p[1].abs() < 1e-12 && (p[2] - 10.0).abs() < 1e-12);
        // World up is image up (negative camera y).
        assert!(im.world_to_cam([0.0, 0.0, 6.0])[1] < 0.0);
        let c = im.center();
        assert!((c[0] - 10.0).abs() < 1e-12 && (c[2] - 5.0).abs() < 1e-12);
    }

    #[test]
    fn truncated_binary_names_the_byte() {
        let d = tempfile::tempdir().expect("tmp");
        sample().write_binary(d.path()).expect("write");
        let p = d.path().join("images.bin");
        let b = std::fs::read(&p).expect("read");
        std::fs::write(&p, &b[..b.len() - 5]).expect("write");
        let e = Reconstruction::read(d.path()).unwrap_err().to_string();
        assert!(
            e.contains("images.bin") && e.contains("byte") && e.contains("truncated"),
            "{e}"
        );
    }

    #[test]
    fn huge_count_is_rejected_without_allocating() {
        let d = tempfile::tempdir().expect("tmp");
        sample().write_binary(d.path()).expect("write");
        let p = d.path().join("points3D.bin");
        let mut b = std::fs::read(&p).expect("read");
        b[..8].copy_from_slice(&u64::MAX.to_le_bytes());
        std::fs::write(&p, &b).expect("write");
        let e = Reconstruction::read(d.path()).unwrap_err().to_string();
        assert!(e.contains("wrong count"), "{e}");
    }

    #[test]
    fn bad_text_line_is_named() {
        let d = tempfile::tempdir().expect("tmp");
        sample().write_text(d.path()).expect("write");
        let p = d.path().join("cameras.txt");
        let s = std::fs::read_to_string(&p)
            .expect("read")
            .replace("OPENCV", "NOPE");
        std::fs::write(&p, s).expect("write");
        let e = Reconstruction::read(d.path()).unwrap_err().to_string();
        assert!(
            e.contains("cameras.txt: line 4") && e.contains("NOPE"),
            "{e}"
        );
    }

    #[test]
    fn workspace_reports_what_is_missing() {
        let d = tempfile::tempdir().expect("tmp");
        sample()
            .write_binary(&d.path().join("sparse/0"))
            .expect("write");
        let ws = Workspace::open(d.path()).expect("open");
        assert_eq!(ws.sparse_format, ModelFormat::Binary);
        assert!(ws.dense_ply.is_none());
        assert!(ws.report.missing.iter().any(|m| m.starts_with("images/")));
        let e = Workspace::open(&d.path().join("sparse/0/cameras.bin"))
            .map(|_| ())
            .unwrap_err();
        assert!(e.to_string().contains("not a folder"), "{e}");
        let empty = tempfile::tempdir().expect("tmp");
        let e = Workspace::open(empty.path()).map(|_| ()).unwrap_err();
        assert!(e.to_string().contains("no sparse model"), "{e}");
    }
}
