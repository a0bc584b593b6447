//! Where a bridge's cloud is its own mirror image: the plane along the bridge (or
//! across it) about which the cloud, reflected, best covers itself.
//!
//! A decoded tree's reflections carry their plane's offset as one more regressed
//! number: on the synthetic test split the deck's mirrors (normal y: girders, cable
//! planes, tower legs either side) came out up to 0.27 box heights off the box's
//! middle, which puts the mirrored half 40–80 m from where the cloud shows it, more
//! than the fit moves a plane. The cloud says where the plane is: [`mirror_offset`]
//! (recon reads the plane along the bridge from it; across the bridge a cloud whose
//! far end is sparsely covered is no measure, [`MirrorOptions`]).

use crate::{Result, RoiError};

/// How [`mirror_offset`] reads the cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MirrorOptions {
    /// The histogram's bin, metres.
    pub bin_m: f64,
    /// The histogram is smoothed by a Gaussian of this σ, metres, before it is
    /// compared with its mirror (0: not smoothed). Of the first 40 synthetic test
    /// bridges' clouds (24k points each, the true plane the box's middle), the plane
    /// across the bridge read from the points above the deck came out a mean 0.29 m
    /// off unsmoothed (7.2 m at most), 0.26 m at σ = 1 m (7.2 m), 0.56 m at 3 m;
    /// from all the points (the terrain and the approaches too) 1.4 m at 3 m and
    /// 4.4 m at 10 m (45 m at most). The plane along it, from all the points, 0.02 m
    /// unsmoothed, 0.08 m at 1 m, 0.42 m at 10 m.
    pub sigma_m: f64,
}

impl Default for MirrorOptions {
    fn default() -> Self {
        MirrorOptions {
            bin_m: 0.5,
            sigma_m: 0.0,
        }
    }
}

/// The offset (local units along `axis`: 0 = x along the bridge, 1 = y across it)
/// of the plane normal to `axis` about which the points `local` (bridge-local,
/// local unit = `dz_m` metres) are most their own mirror image, searched within
/// `max_offset` of the box's mid-plane: the points' histogram along the axis over
/// `[-half − max_offset, half + max_offset]` ([`MirrorOptions`]: bins of half a metre,
/// unsmoothed by default) overlaps its reflection about each candidate plane (half-bin steps,
/// the overlap being the sum of the smaller of each bin and its mirror), and the
/// plane of the largest overlap wins (the nearest the middle of equal ones).
/// `None` without points within the histogram. Errors on a non-positive or
/// non-finite size, offset or option, or an axis other than 0 or 1.
pub fn mirror_offset(
    local: &[[f32; 3]],
    axis: usize,
    half: f64,
    max_offset: f64,
    dz_m: f64,
    opts: &MirrorOptions,
) -> Result<Option<f64>> {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    if axis > 1
        || !(ok(half) && ok(dz_m) && ok(opts.bin_m) && opts.sigma_m.is_finite())
        || !(max_offset.is_finite() && max_offset >= 0.0 && opts.sigma_m >= 0.0)
    {
        return Err(RoiError::Invalid(format!(
            "a mirror plane needs axis 0 or 1, a positive half size, height and bin, and an offset and σ of at least 0, got axis {axis}, {half}, {dz_m} m, bin {} m, offset {max_offset}, σ {} m",
            opts.bin_m, opts.sigma_m
        )));
    }
    let bin = opts.bin_m / dz_m;
    // an even number n of bins, symmetric about the middle, over at least
    // [-half − max_offset, half + max_offset]
    let n = 2 * (((half + max_offset) / bin).ceil() as usize).max(1);
    let e0 = -0.5 * n as f64 * bin;
    let mut h = vec![0.0f64; n];
    let mut any = false;
    for p in local {
        let x = f64::from(p[axis]);
        if !x.is_finite() {
            continue;
        }
        let i = ((x - e0) / bin).floor();
        if i >= 0.0 && (i as usize) < n {
            h[i as usize] += 1.0;
            any = true;
        }
    }
    if !any {
        return Ok(None);
    }
    let s = opts.sigma_m / opts.bin_m;
    if s > 0.0 {
        let r = (3.0 * s).ceil() as isize;
        let w: Vec<f64> = (-r..=r)
            .map(|k| (-0.5 * (k as f64 / s).powi(2)).exp())
            .collect();
        let src = h.clone();
        for (i, out) in h.iter_mut().enumerate() {
            *out = w
                .iter()
                .enumerate()
                .map(|(j, wj)| {
                    let k = i as isize + j as isize - r;
                    if k >= 0 && (k as usize) < n {
                        wj * src[k as usize]
                    } else {
                        0.0
                    }
                })
                .sum();
        }
    }
    // bin i's centre e0 + (i + ½)·bin mirrored about o = k·bin / 2 (e0 = −n·bin / 2)
    // is bin j = n + k − 1 − i
    let kmax = (2.0 * max_offset / bin).floor() as i64;
    let mut best: Option<(f64, f64)> = None;
    // from the middle outwards, so that of equal overlaps the nearest wins
    for k in (0..=kmax).flat_map(|k| if k == 0 { vec![0] } else { vec![k, -k] }) {
        let o = 0.5 * k as f64 * bin;
        let score: f64 = (0..n)
            .filter_map(|i| {
                let j = n as i64 + k - 1 - i as i64;
                (j >= 0 && (j as usize) < n).then(|| h[i].min(h[j as usize]))
            })
            .sum();
        if best.is_none_or(|(b, _)| score > b * (1.0 + 1e-12)) {
            best = Some((score, o));
        }
    }
    Ok(best.map(|(_, o)| o))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points of a bridge 800 m long (half 4 local units at 100 m) whose towers stand
    /// 250 m either side of `centre_m`, on a deck of posts every 9 m from end to end
    /// of a span symmetric about the same centre.
    fn bridge(centre_m: f64) -> Vec<[f32; 3]> {
        let c = centre_m / 100.0;
        let mut v = Vec::new();
        let mut x = -3.6;
        while x <= 3.6 + 1e-9 {
            for k in 0..20 {
                v.push([(c + x) as f32, 0.0, -0.1 + 0.01 * k as f32]);
            }
            x += 0.09;
        }
        for t in [-2.5, 2.5] {
            for k in 0..400 {
                let dx = 0.05 * ((k % 10) as f64 / 9.0 - 0.5);
                v.push([(c + t + dx) as f32, 0.0, -0.5 + 0.0025 * k as f32]);
            }
        }
        v
    }

    #[test]
    fn the_plane_is_where_the_cloud_mirrors_itself_not_a_panel_off() {
        let opts = MirrorOptions::default();
        for centre in [0.0, 12.0, -7.5] {
            let o = mirror_offset(&bridge(centre), 0, 4.0, 0.2, 100.0, &opts)
                .expect("valid")
                .expect("points");
            assert!(
                (o * 100.0 - centre).abs() <= 0.5,
                "{centre} m: {} m",
                o * 100.0
            );
        }
        // smoothed over a metre too (unsmoothed, the 9 m posts mirror themselves about
        // planes 4.5 m off as well as about the middle; the towers tell them apart)
        let raw = MirrorOptions {
            sigma_m: 1.0,
            ..opts
        };
        let o = mirror_offset(&bridge(0.0), 0, 4.0, 0.2, 100.0, &raw)
            .expect("valid")
            .expect("points");
        assert!(o.abs() * 100.0 <= 0.5, "{}", o * 100.0);
    }

    #[test]
    fn the_plane_is_looked_for_within_the_search_only_and_no_points_give_none() {
        // 30 m off, beyond a search of 10 m: a plane within it (the posts' own
        // mirror, 4.5 m multiples off the true one) and not the true one
        let o = mirror_offset(&bridge(30.0), 0, 4.0, 0.1, 100.0, &MirrorOptions::default())
            .expect("valid")
            .expect("points");
        assert!(o.abs() <= 0.1 + 1e-12, "{o}");
        assert_eq!(
            mirror_offset(&[], 1, 0.2, 0.05, 100.0, &MirrorOptions::default()).expect("valid"),
            None
        );
        assert_eq!(
            mirror_offset(
                &[[9.0, 9.0, 0.0]],
                0,
                1.0,
                0.1,
                100.0,
                &MirrorOptions::default()
            )
            .expect("valid"),
            None
        );
    }

    #[test]
    fn bad_sizes_and_axes_are_refused() {
        let p = bridge(0.0);
        let o = MirrorOptions::default();
        for (axis, half, max, dz) in [
            (2, 4.0, 0.1, 100.0),
            (0, 0.0, 0.1, 100.0),
            (0, 4.0, -0.1, 100.0),
            (0, 4.0, 0.1, f64::NAN),
        ] {
            assert!(mirror_offset(&p, axis, half, max, dz, &o).is_err());
        }
        let bad = MirrorOptions { bin_m: 0.0, ..o };
        assert!(mirror_offset(&p, 0, 4.0, 0.1, 100.0, &bad).is_err());
    }
}
