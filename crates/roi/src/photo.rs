//! The grey channel of a network view: a photograph (any size, any aspect ratio)
//! resampled to the network's `S × S` input with a triangle (bilinear, area-widened
//! when shrinking) filter — the same pixels whether the photograph is a synthetic
//! render made for training or a file read at inference. The mask of the same view
//! ([`crate::occupancy_masks`] at `S × S`) uses the matching anisotropic scale
//! `S/W, S/H`, so the two channels line up.

use crate::{Result, RoiError};

/// `grey` (`height × width` bytes, row-major) resampled to `size × size` bytes.
///
/// Errors: a zero size or a buffer whose length is not `width · height`.
pub fn grey_view(grey: &[u8], width: u32, height: u32, size: u32) -> Result<Vec<u8>> {
    if width == 0 || height == 0 || size == 0 {
        return Err(RoiError::Invalid(format!(
            "grey view: sizes must be > 0, got a {width}x{height} image and size {size}"
        )));
    }
    if grey.len() != width as usize * height as usize {
        return Err(RoiError::Invalid(format!(
            "grey view: a {width}x{height} image needs {} bytes, got {}",
            width as usize * height as usize,
            grey.len()
        )));
    }
    let img = image::GrayImage::from_raw(width, height, grey.to_vec()).ok_or_else(|| {
        RoiError::Invalid(format!("grey view: cannot wrap a {width}x{height} buffer"))
    })?;
    if (width, height) == (size, size) {
        return Ok(img.into_raw());
    }
    Ok(image::imageops::resize(&img, size, size, image::imageops::FilterType::Triangle).into_raw())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_images_stay_flat_and_bad_sizes_fail() {
        let g = vec![77u8; 128 * 96];
        let v = grey_view(&g, 128, 96, 64).expect("resize");
        assert_eq!(v.len(), 64 * 64);
        assert!(v.iter().all(|&x| x == 77));
        assert_eq!(grey_view(&g, 128, 96, 1).expect("1x1"), vec![77]);
        assert!(grey_view(&g, 128, 95, 64).is_err());
        assert!(grey_view(&g, 0, 96, 64).is_err());
        assert!(grey_view(&g, 128, 96, 0).is_err());
    }

    #[test]
    fn halves_keep_their_side_under_an_anisotropic_squeeze() {
        // left half black, right half white: after 128x96 -> 64x64 the left quarter of
        // the output is black and the right quarter white
        let (w, h) = (128u32, 96u32);
        let g: Vec<u8> = (0..h)
            .flat_map(|_| (0..w).map(move |x| if x < w / 2 { 0 } else { 255 }))
            .collect();
        let v = grey_view(&g, w, h, 64).expect("resize");
        for r in 0..64 {
            assert!(v[r * 64..r * 64 + 16].iter().all(|&x| x == 0));
            assert!(v[r * 64 + 48..r * 64 + 64].iter().all(|&x| x == 255));
        }
    }
}
