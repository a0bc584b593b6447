/// The one error type of `bridgerecon-roi`.
///
/// Every message says which stage failed, what it expected and what it found.
#[derive(Debug, thiserror::Error)]
pub enum RoiError {
    /// A stage was given, or left with, no points.
    #[error("{stage}: no points {detail}")]
    Empty { stage: &'static str, detail: String },
    /// A coordinate is NaN or infinite.
    #[error("{stage}: point {index} has a non-finite coordinate {point:?}")]
    NonFinite {
        stage: &'static str,
        index: usize,
        point: [f64; 3],
    },
    /// The points do not span what the stage needs (all equal, collinear, planar).
    #[error("{stage}: degenerate input: {detail}")]
    Degenerate { stage: &'static str, detail: String },
    /// A box with a non-finite parameter or a non-positive extent.
    #[error("invalid box {params:?}: {detail}")]
    InvalidBox { params: Vec<f64>, detail: String },
    /// An argument that cannot be used (zero image size, bad k, wrong lengths, ...).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// A camera view onto which none of the points project.
    #[error("view {view:?} sees none of the {points} points (all behind the camera or outside its {width}x{height} image)")]
    EmptyView {
        view: String,
        points: usize,
        width: u32,
        height: u32,
    },
    /// An error from `bridgerecon-geom` (camera models, I/O).
    #[error(transparent)]
    Geom(#[from] bridgerecon_geom::GeomError),
}

/// `Result` with [`RoiError`].
pub type Result<T> = std::result::Result<T, RoiError>;

/// Fails with [`RoiError::NonFinite`] naming the first non-finite point, and with
/// [`RoiError::Empty`] for an empty slice.
pub(crate) fn check_points(stage: &'static str, points: &[[f64; 3]]) -> Result<()> {
    if points.is_empty() {
        return Err(RoiError::Empty {
            stage,
            detail: "in the input".into(),
        });
    }
    use rayon::prelude::*;
    if let Some(index) = points
        .par_iter()
        .position_first(|p| !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()))
    {
        return Err(RoiError::NonFinite {
            stage,
            index,
            point: points[index],
        });
    }
    Ok(())
}
