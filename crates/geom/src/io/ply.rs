//! PLY: ascii, binary little- and big-endian; `vertex` and `face` elements.
//!
//! The reader takes `x y z` (any scalar type), colours from `red green blue` (or
//! `r g b`, `diffuse_red …`; 8-bit, or 16-bit scaled down), normals from `nx ny nz`, and
//! faces from the list property `vertex_indices` (or `vertex_index`), fan-triangulating
//! polygons. Unknown elements and properties are skipped. Errors name the file and the
//! header line, element row, or byte offset.

use crate::colmap::write_atomic;
use crate::{GeomError, PointCloud, Result, TriMesh};
use rayon::prelude::*;
use std::path::Path;

/// Largest header accepted (bytes): a PLY header is a few hundred bytes; anything
/// beyond this is a wrong or hostile file.
pub const MAX_HEADER_BYTES: usize = 64 * 1024;

/// A PLY file's encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyEncoding {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

/// Scalar type used for written coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyScalar {
    /// `float` — what COLMAP's `fused.ply` uses; keep coordinates small (an offset).
    F32,
    /// `double` — keeps UTM-sized coordinates exact.
    F64,
}

/// Options for the writers.
#[derive(Debug, Clone, Copy)]
pub struct PlyWriteOptions {
    pub encoding: PlyEncoding,
    pub scalar: PlyScalar,
}

impl Default for PlyWriteOptions {
    fn default() -> Self {
        PlyWriteOptions {
            encoding: PlyEncoding::BinaryLittleEndian,
            scalar: PlyScalar::F32,
        }
    }
}

/// What a PLY file holds: its vertices as a cloud (with colours and normals when
/// present) and its triangles (empty for a point cloud).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlyData {
    pub cloud: PointCloud,
    pub faces: Vec<[u32; 3]>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    #[inline]
    fn read(self, b: &[u8], big: bool) -> f64 {
        macro_rules! rd {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                (if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }) as f64
            }};
        }
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => rd!(i16, 2),
            Scalar::U16 => rd!(u16, 2),
            Scalar::I32 => rd!(i32, 4),
            Scalar::U32 => rd!(u32, 4),
            Scalar::F32 => rd!(f32, 4),
            Scalar::F64 => rd!(f64, 8),
        }
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar {
        name: String,
        ty: Scalar,
    },
    List {
        name: String,
        count: Scalar,
        item: Scalar,
    },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

struct Header {
    encoding: PlyEncoding,
    elements: Vec<Element>,
    body_start: usize,
}

fn parse_header(path: &Path, data: &[u8]) -> Result<Header> {
    let perr = |loc: String, m: String| GeomError::parse(path, loc, m);
    if !data.starts_with(b"ply") || !matches!(data.get(3), Some(b'\n') | Some(b'\r')) {
        return Err(perr(
            "byte 0".into(),
            "not a PLY file: it must start with the line \"ply\"".into(),
        ));
    }
    let limit = data.len().min(MAX_HEADER_BYTES);
    let end_tag = b"end_header";
    let end = data[..limit]
        .windows(end_tag.len())
        .position(|w| w == end_tag)
        .ok_or_else(|| {
            perr(
                "header".into(),
                if data.len() > MAX_HEADER_BYTES {
                    format!("no end_header within the first {MAX_HEADER_BYTES} bytes: header too large or not a PLY file")
                } else {
                    "no end_header line: truncated header".into()
                },
            )
        })?;
    let mut body_start = end + end_tag.len();
    if data.get(body_start) == Some(&b'\r') {
        body_start += 1;
    }
    if data.get(body_start) == Some(&b'\n') {
        body_start += 1;
    }
    let text = std::str::from_utf8(&data[..end]).map_err(|e| {
        perr(
            format!("byte {}", e.valid_up_to()),
            "header is not ASCII text".into(),
        )
    })?;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let ln = i + 1;
        let t: Vec<&str> = line.split_whitespace().collect();
        let loc = || format!("header line {ln}");
        match t.first().copied() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                encoding = Some(match t.get(1).copied() {
                    Some("ascii") => PlyEncoding::Ascii,
                    Some("binary_little_endian") => PlyEncoding::BinaryLittleEndian,
                    Some("binary_big_endian") => PlyEncoding::BinaryBigEndian,
                    other => return Err(perr(loc(), format!("unknown format {other:?}: expected ascii, binary_little_endian or binary_big_endian"))),
                });
            }
            Some("element") => {
                if t.len() != 3 {
                    return Err(perr(loc(), "expected `element NAME COUNT`".into()));
                }
                let count: usize = t[2].parse().map_err(|_| {
                    perr(
                        loc(),
                        format!("element count {:?} is not a non-negative integer", t[2]),
                    )
                })?;
                elements.push(Element {
                    name: t[1].to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            Some("property") => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| perr(loc(), "property before any element".into()))?;
                let p = if t.get(1) == Some(&"list") {
                    if t.len() != 5 {
                        return Err(perr(
                            loc(),
                            "expected `property list COUNT_TYPE ITEM_TYPE NAME`".into(),
                        ));
                    }
                    let count = Scalar::parse(t[2])
                        .ok_or_else(|| perr(loc(), format!("unknown type {:?}", t[2])))?;
                    let item = Scalar::parse(t[3])
                        .ok_or_else(|| perr(loc(), format!("unknown type {:?}", t[3])))?;
                    if matches!(count, Scalar::F32 | Scalar::F64) {
                        return Err(perr(loc(), "a list count must be an integer type".into()));
                    }
                    Property::List {
                        name: t[4].to_string(),
                        count,
                        item,
                    }
                } else {
                    if t.len() != 3 {
                        return Err(perr(loc(), "expected `property TYPE NAME`".into()));
                    }
                    let ty = Scalar::parse(t[1])
                        .ok_or_else(|| perr(loc(), format!("unknown type {:?}", t[1])))?;
                    Property::Scalar {
                        name: t[2].to_string(),
                        ty,
                    }
                };
                el.props.push(p);
            }
            Some(other) => return Err(perr(loc(), format!("unknown header keyword {other:?}"))),
        }
    }
    let encoding = encoding.ok_or_else(|| perr("header".into(), "no `format` line".into()))?;
    Ok(Header {
        encoding,
        elements,
        body_start,
    })
}

/// Where the vertex element's wanted properties are.
struct VertexLayout {
    xyz: [usize; 3],
    rgb: Option<([usize; 3], f64)>,
    normal: Option<[usize; 3]>,
}

fn vertex_layout(path: &Path, el: &Element) -> Result<VertexLayout> {
    let find = |names: &[&str]| {
        el.props
            .iter()
            .position(|p| names.contains(&p.name()) && matches!(p, Property::Scalar { .. }))
    };
    let need = |n: &str| {
        find(&[n]).ok_or_else(|| {
            GeomError::parse(
                path,
                "header",
                format!("element vertex has no scalar property {n:?}"),
            )
        })
    };
    let xyz = [need("x")?, need("y")?, need("z")?];
    let rgb = match (
        find(&["red", "r", "diffuse_red"]),
        find(&["green", "g", "diffuse_green"]),
        find(&["blue", "b", "diffuse_blue"]),
    ) {
        (Some(r), Some(g), Some(b)) => {
            let scale = match &el.props[r] {
                Property::Scalar {
                    ty: Scalar::U16, ..
                } => 1.0 / 257.0,
                Property::Scalar {
                    ty: Scalar::F32 | Scalar::F64,
                    ..
                } => 255.0,
                _ => 1.0,
            };
            Some(([r, g, b], scale))
        }
        _ => None,
    };
    let normal = match (find(&["nx"]), find(&["ny"]), find(&["nz"])) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    Ok(VertexLayout { xyz, rgb, normal })
}

/// Reads a PLY file.
pub fn read_ply(path: &Path) -> Result<PlyData> {
    let data = std::fs::read(path).map_err(|e| GeomError::io(path, e))?;
    parse_ply(path, &data)
}

/// Parses PLY bytes; `path` is only used in messages.
pub fn parse_ply(path: &Path, data: &[u8]) -> Result<PlyData> {
    let h = parse_header(path, data)?;
    let mut out = PlyData::default();
    let mut have_vertex = false;
    match h.encoding {
        PlyEncoding::Ascii => {
            let body = std::str::from_utf8(&data[h.body_start..]).map_err(|e| {
                GeomError::parse(
                    path,
                    format!("byte {}", h.body_start + e.valid_up_to()),
                    "ascii PLY body is not text",
                )
            })?;
            let header_lines = data[..h.body_start].iter().filter(|&&b| b == b'\n').count();
            let mut lines = body
                .lines()
                .enumerate()
                .filter(|(_, l)| !l.trim().is_empty());
            for el in &h.elements {
                let mut rows: Vec<Vec<f64>> = Vec::new();
                let lay = if el.name == "vertex" {
                    Some(vertex_layout(path, el)?)
                } else {
                    None
                };
                let is_face = el.name == "face";
                for r in 0..el.count {
                    let (i, line) = lines.next().ok_or_else(|| {
                        GeomError::parse(
                            path,
                            format!("element {} row {r}", el.name),
                            format!(
                                "file ends after {r} of {} rows: truncated or wrong count",
                                el.count
                            ),
                        )
                    })?;
                    let ln = header_lines + i + 1;
                    let mut vals = Vec::with_capacity(el.props.len());
                    let mut tok = line.split_whitespace();
                    let mut next = |what: &str| -> Result<f64> {
                        let t = tok.next().ok_or_else(|| {
                            GeomError::parse(
                                path,
                                format!("line {ln}"),
                                format!("element {} row {r}: missing value for {what}", el.name),
                            )
                        })?;
                        t.parse::<f64>().map_err(|_| {
                            GeomError::parse(
                                path,
                                format!("line {ln}"),
                                format!(
                                    "element {} row {r}: {t:?} is not a number ({what})",
                                    el.name
                                ),
                            )
                        })
                    };
                    let mut face: Vec<f64> = Vec::new();
                    for p in &el.props {
                        match p {
                            Property::Scalar { name, .. } => vals.push(next(name)?),
                            Property::List { name, .. } => {
                                let n = next(name)?;
                                if n < 0.0 || n.fract() != 0.0 || n > 1e6 {
                                    return Err(GeomError::parse(
                                        path,
                                        format!("line {ln}"),
                                        format!("list length {n} is not a valid count"),
                                    ));
                                }
                                let items: Vec<f64> =
                                    (0..n as usize).map(|_| next(name)).collect::<Result<_>>()?;
                                if is_face && (name == "vertex_indices" || name == "vertex_index") {
                                    face = items;
                                }
                                vals.push(f64::NAN);
                            }
                        }
                    }
                    if let Some(l) = &lay {
                        push_vertex(path, &mut out.cloud, l, &vals, r)?;
                    } else if is_face {
                        push_face(&mut out.faces, &face);
                    }
                    let _ = &mut rows;
                }
                if lay.is_some() {
                    have_vertex = true;
                }
            }
        }
        PlyEncoding::BinaryLittleEndian | PlyEncoding::BinaryBigEndian => {
            let big = h.encoding == PlyEncoding::BinaryBigEndian;
            let mut pos = h.body_start;
            for el in &h.elements {
                let fixed: Option<Vec<(usize, Scalar)>> = {
                    let mut off = 0;
                    let mut v = Vec::new();
                    let mut ok = true;
                    for p in &el.props {
                        match p {
                            Property::Scalar { ty, .. } => {
                                v.push((off, *ty));
                                off += ty.size();
                            }
                            Property::List { .. } => ok = false,
                        }
                    }
                    if ok {
                        Some(v)
                    } else {
                        None
                    }
                };
                if let Some(offs) = fixed {
                    let stride: usize = el
                        .props
                        .iter()
                        .map(|p| match p {
                            Property::Scalar { ty, .. } => ty.size(),
                            _ => 0,
                        })
                        .sum();
                    let need = stride.checked_mul(el.count).ok_or_else(|| {
                        GeomError::parse(
                            path,
                            "header",
                            format!("element {} count {} overflows", el.name, el.count),
                        )
                    })?;
                    if data.len() - pos < need {
                        let rows = (data.len() - pos) / stride.max(1);
                        return Err(GeomError::parse(path, format!("byte {}", pos + rows * stride), format!("element {} has {} rows in the header but the file ends after {rows}: truncated or wrong count", el.name, el.count)));
                    }
                    let body = &data[pos..pos + need];
                    if el.name == "vertex" {
                        let l = vertex_layout(path, el)?;
                        decode_vertices(path, &mut out.cloud, &l, &offs, body, stride, big, pos)?;
                        have_vertex = true;
                    }
                    pos += need;
                } else {
                    let is_face = el.name == "face";
                    let lay = if el.name == "vertex" {
                        Some(vertex_layout(path, el)?)
                    } else {
                        None
                    };
                    let mut vals = Vec::with_capacity(el.props.len());
                    for r in 0..el.count {
                        vals.clear();
                        let mut face: Vec<f64> = Vec::new();
                        for p in &el.props {
                            match p {
                                Property::Scalar { ty, .. } => {
                                    let b = data
                                        .get(pos..pos + ty.size())
                                        .ok_or_else(|| trunc(path, pos, el, r))?;
                                    vals.push(ty.read(b, big));
                                    pos += ty.size();
                                }
                                Property::List { name, count, item } => {
                                    let b = data
                                        .get(pos..pos + count.size())
                                        .ok_or_else(|| trunc(path, pos, el, r))?;
                                    let n = count.read(b, big);
                                    if n < 0.0 {
                                        return Err(GeomError::parse(
                                            path,
                                            format!("byte {pos}"),
                                            format!(
                                                "element {} row {r}: negative list length",
                                                el.name
                                            ),
                                        ));
                                    }
                                    pos += count.size();
                                    let n = n as usize;
                                    let len = n * item.size();
                                    let items = data
                                        .get(pos..pos + len)
                                        .ok_or_else(|| trunc(path, pos, el, r))?;
                                    if is_face
                                        && (name == "vertex_indices" || name == "vertex_index")
                                    {
                                        face = items
                                            .chunks_exact(item.size())
                                            .map(|c| item.read(c, big))
                                            .collect();
                                    }
                                    pos += len;
                                    vals.push(f64::NAN);
                                }
                            }
                        }
                        if let Some(l) = &lay {
                            push_vertex(path, &mut out.cloud, l, &vals, r)?;
                        } else if is_face {
                            push_face(&mut out.faces, &face);
                        }
                    }
                    if lay.is_some() {
                        have_vertex = true;
                    }
                }
            }
        }
    }
    if !have_vertex {
        return Err(GeomError::parse(path, "header", "no `vertex` element"));
    }
    let n = out.cloud.positions.len() as u32;
    if let Some((i, f)) = out
        .faces
        .iter()
        .enumerate()
        .find(|(_, f)| f.iter().any(|&k| k >= n))
    {
        return Err(GeomError::parse(
            path,
            format!("element face row {i}"),
            format!(
                "vertex index {:?} out of range (the file has {n} vertices)",
                f
            ),
        ));
    }
    Ok(out)
}

fn trunc(path: &Path, pos: usize, el: &Element, r: usize) -> GeomError {
    GeomError::parse(
        path,
        format!("byte {pos}"),
        format!(
            "file ends in element {} row {r} of {}: truncated or wrong count",
            el.name, el.count
        ),
    )
}

fn push_face(faces: &mut Vec<[u32; 3]>, idx: &[f64]) {
    if idx.len() >= 3 {
        let to = |x: f64| if x < 0.0 { u32::MAX } else { x as u32 };
        for k in 1..idx.len() - 1 {
            faces.push([to(idx[0]), to(idx[k]), to(idx[k + 1])]);
        }
    }
}

fn push_vertex(
    path: &Path,
    c: &mut PointCloud,
    l: &VertexLayout,
    vals: &[f64],
    row: usize,
) -> Result<()> {
    let p = [vals[l.xyz[0]], vals[l.xyz[1]], vals[l.xyz[2]]];
    if !p.iter().all(|v| v.is_finite()) {
        return Err(GeomError::parse(
            path,
            format!("element vertex row {row}"),
            format!("non-finite coordinate {p:?}"),
        ));
    }
    c.positions.push(p);
    if let Some((rgb, s)) = l.rgb {
        let col = c.colors.get_or_insert_with(Vec::new);
        col.push([0, 1, 2].map(|k| (vals[rgb[k]] * s).round().clamp(0.0, 255.0) as u8));
    }
    if let Some(n) = l.normal {
        c.normals
            .get_or_insert_with(Vec::new)
            .push([0, 1, 2].map(|k| vals[n[k]] as f32));
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn decode_vertices(
    path: &Path,
    c: &mut PointCloud,
    l: &VertexLayout,
    offs: &[(usize, Scalar)],
    body: &[u8],
    stride: usize,
    big: bool,
    base: usize,
) -> Result<()> {
    let get = |row: &[u8], k: usize| {
        let (o, t) = offs[k];
        t.read(&row[o..], big)
    };
    if stride == 0 {
        return Ok(());
    }
    c.positions = body
        .par_chunks_exact(stride)
        .map(|r| [get(r, l.xyz[0]), get(r, l.xyz[1]), get(r, l.xyz[2])])
        .collect();
    if let Some(i) = c
        .positions
        .par_iter()
        .position_first(|p| !p.iter().all(|v| v.is_finite()))
    {
        return Err(GeomError::parse(
            path,
            format!("byte {} (element vertex row {i})", base + i * stride),
            format!("non-finite coordinate {:?}", c.positions[i]),
        ));
    }
    if let Some((rgb, s)) = l.rgb {
        c.colors = Some(
            body.par_chunks_exact(stride)
                .map(|r| [0, 1, 2].map(|k| (get(r, rgb[k]) * s).round().clamp(0.0, 255.0) as u8))
                .collect(),
        );
    }
    if let Some(n) = l.normal {
        c.normals = Some(
            body.par_chunks_exact(stride)
                .map(|r| [0, 1, 2].map(|k| get(r, n[k]) as f32))
                .collect(),
        );
    }
    Ok(())
}

fn header_text(
    enc: PlyEncoding,
    scalar: PlyScalar,
    n: usize,
    colors: bool,
    normals: bool,
    faces: Option<usize>,
) -> String {
    let fmt = match enc {
        PlyEncoding::Ascii => "ascii",
        PlyEncoding::BinaryLittleEndian => "binary_little_endian",
        PlyEncoding::BinaryBigEndian => "binary_big_endian",
    };
    let ty = match scalar {
        PlyScalar::F32 => "float",
        PlyScalar::F64 => "double",
    };
    let mut s = format!("ply\nformat {fmt} 1.0\ncomment written by bridgerecon\nelement vertex {n}\nproperty {ty} x\nproperty {ty} y\nproperty {ty} z\n");
    if normals {
        s.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    if colors {
        s.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    if let Some(f) = faces {
        s.push_str(&format!(
            "element face {f}\nproperty list uchar int vertex_indices\n"
        ));
    }
    s.push_str("end_header\n");
    s
}

fn encode(cloud: &PointCloud, faces: Option<&[[u32; 3]]>, o: PlyWriteOptions) -> Vec<u8> {
    let n = cloud.positions.len();
    let mut out = header_text(
        o.encoding,
        o.scalar,
        n,
        cloud.colors.is_some(),
        cloud.normals.is_some(),
        faces.map(|f| f.len()),
    )
    .into_bytes();
    let big = o.encoding == PlyEncoding::BinaryBigEndian;
    macro_rules! put {
        ($buf:expr, $v:expr) => {
            if big {
                $buf.extend_from_slice(&$v.to_be_bytes())
            } else {
                $buf.extend_from_slice(&$v.to_le_bytes())
            }
        };
    }
    use std::fmt::Write as _;
    let mut s = String::new();
    for i in 0..n {
        let p = cloud.positions[i];
        match o.encoding {
            PlyEncoding::Ascii => {
                match o.scalar {
                    PlyScalar::F32 => {
                        let _ = write!(s, "{} {} {}", p[0] as f32, p[1] as f32, p[2] as f32);
                    }
                    PlyScalar::F64 => {
                        let _ = write!(s, "{} {} {}", p[0], p[1], p[2]);
                    }
                }
                if let Some(nr) = &cloud.normals {
                    let _ = write!(s, " {} {} {}", nr[i][0], nr[i][1], nr[i][2]);
                }
                if let Some(c) = &cloud.colors {
                    let _ = write!(s, " {} {} {}", c[i][0], c[i][1], c[i][2]);
                }
                s.push('\n');
            }
            _ => {
                for v in p {
                    match o.scalar {
                        PlyScalar::F32 => put!(out, (v as f32)),
                        PlyScalar::F64 => put!(out, v),
                    }
                }
                if let Some(nr) = &cloud.normals {
                    for v in nr[i] {
                        put!(out, v);
                    }
                }
                if let Some(c) = &cloud.colors {
                    out.extend_from_slice(&c[i]);
                }
            }
        }
    }
    if let Some(faces) = faces {
        for f in faces {
            match o.encoding {
                PlyEncoding::Ascii => {
                    let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
                }
                _ => {
                    out.push(3u8);
                    for v in f {
                        put!(out, (*v as i32));
                    }
                }
            }
        }
    }
    out.extend_from_slice(s.as_bytes());
    out
}

/// Writes a point cloud (positions, and normals and colours when present).
pub fn write_ply_cloud(path: &Path, cloud: &PointCloud, opts: PlyWriteOptions) -> Result<()> {
    cloud.validate()?;
    write_atomic(path, &encode(cloud, None, opts))
}

/// Writes a triangle mesh.
pub fn write_ply_mesh(path: &Path, mesh: &TriMesh, opts: PlyWriteOptions) -> Result<()> {
    mesh.validate()?;
    let cloud = PointCloud::from_positions(mesh.vertices.clone());
    write_atomic(path, &encode(&cloud, Some(&mesh.faces), opts))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> PointCloud {
        PointCloud {
            positions: vec![[1.0, 2.0, 3.0], [-4.5, 5.25, 6.0], [0.0, 0.0, 1e3]],
            colors: Some(vec![[1, 2, 3], [255, 0, 7], [9, 9, 9]]),
            normals: Some(vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
        }
    }

    #[test]
    fn round_trips_every_encoding() {
        let d = tempfile::tempdir().expect("tmp");
        for enc in [
            PlyEncoding::Ascii,
            PlyEncoding::BinaryLittleEndian,
            PlyEncoding::BinaryBigEndian,
        ] {
            for scalar in [PlyScalar::F32, PlyScalar::F64] {
                let p = d.path().join("c.ply");
                write_ply_cloud(
                    &p,
                    &cloud(),
                    PlyWriteOptions {
                        encoding: enc,
                        scalar,
                    },
                )
                .expect("write");
                let back = read_ply(&p).expect("read");
                assert_eq!(back.cloud, cloud(), "{enc:?} {scalar:?}");
                let m = TriMesh {
                    vertices: cloud().positions,
                    faces: vec![[0, 1, 2]],
                };
                write_ply_mesh(
                    &p,
                    &m,
                    PlyWriteOptions {
                        encoding: enc,
                        scalar,
                    },
                )
                .expect("write");
                assert_eq!(read_ply(&p).expect("read").faces, vec![[0, 1, 2]]);
            }
        }
    }

    #[test]
    fn skips_unknown_properties_and_elements() {
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float confidence\nproperty float y\nproperty float z\nelement edge 1\nproperty int a\nproperty int b\nelement face 1\nproperty list uchar uint vertex_index\nproperty uchar flags\nend_header\n1 0.5 2 3\n4 0.5 5 6\n0 1\n4 0 1 1 0 7\n";
        let d = parse_ply(Path::new("t.ply"), text.as_bytes()).expect("parse");
        assert_eq!(d.cloud.positions, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert_eq!(d.faces, vec![[0, 1, 1], [0, 1, 0]]);
    }

    #[test]
    fn broken_files_name_the_place() {
        let p = Path::new("bad.ply");
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"plx\n".to_vec(), "not a PLY file"),
            (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n".to_vec(), "no end_header"),
            (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n".to_vec(), "truncated or wrong count"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 nan 3\n".to_vec(), "non-finite"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 b 3\n".to_vec(), "line 8"),
            (b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0".to_vec(), "file ends after 0"),
            (b"ply\nformat weird 1.0\nend_header\n".to_vec(), "unknown format"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n".to_vec(), "no scalar property \"y\""),
            ([b"ply\nformat ascii 1.0\n".to_vec(), vec![b'c'; MAX_HEADER_BYTES + 10]].concat(), "header too large"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n1 2 3\n3 0 1 5\n".to_vec(), "out of range"),
        ];
        for (bytes, want) in cases {
            let e = parse_ply(p, &bytes).unwrap_err().to_string();
            assert!(
                e.contains(want) && e.starts_with("bad.ply"),
                "{e:?} lacks {want:?}"
            );
        }
    }
}
