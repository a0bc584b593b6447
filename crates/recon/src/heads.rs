//! The bundle's networks behind the decoder's [`HeadRunner`] and roi's
//! [`BoxEstimator`] traits.

use bridgerecon_nn::{Bundle, NnError};
use bridgerecon_roi::{BirdInput, BoxEstimator, FrontInput, Obb2, RoiError, View};
use bridgerecon_tree::decode::{HeadError, HeadRunner, IrregularOutput};

/// The decoder heads of a bundle, for the tree of one root code.
pub struct BundleHeads<'a> {
    pub bundle: &'a Bundle,
    /// The tree's root code: a bundle whose `node_cls` also reads it
    /// (`inputs.node_cls_root`) gets it beside every node's code.
    pub root: &'a [f32],
}

fn rows<const K: usize>(t: &bridgerecon_nn::Tensor) -> Vec<[f32; K]> {
    t.data
        .chunks_exact(K)
        .map(|c| {
            let mut a = [0.0; K];
            a.copy_from_slice(c);
            a
        })
        .collect()
}

fn out<'t>(
    m: &'t std::collections::BTreeMap<String, bridgerecon_nn::Tensor>,
    net: &str,
    name: &str,
) -> Result<&'t bridgerecon_nn::Tensor, HeadError> {
    m.get(name).ok_or_else(|| {
        Box::new(NnError::Run {
            network: net.into(),
            message: format!("no output {name:?}"),
        }) as HeadError
    })
}

impl BundleHeads<'_> {
    fn run(
        &self,
        net: &str,
        codes: &[f32],
    ) -> Result<std::collections::BTreeMap<String, bridgerecon_nn::Tensor>, HeadError> {
        Ok(self
            .bundle
            .net(net)?
            .run_codes(codes, self.bundle.inputs().code_dim)?)
    }
}

impl HeadRunner for BundleHeads<'_> {
    fn code_dim(&self) -> usize {
        self.bundle.inputs().code_dim
    }
    fn node_cls(&mut self, codes: &[f32]) -> Result<Vec<[f32; 3]>, HeadError> {
        let m = if self.bundle.inputs().node_cls_root {
            let d = self.bundle.inputs().code_dim;
            if self.root.len() != d || d == 0 || !codes.len().is_multiple_of(d) {
                return Err(format!(
                    "node_cls: a root code of {d} values and node codes in rows of {d} \
                     wanted, got {} and {}",
                    self.root.len(),
                    codes.len()
                )
                .into());
            }
            let n = codes.len() / d;
            let roots = self.root.repeat(n);
            self.bundle
                .net("node_cls")?
                .run(&[("code", &[n, d], codes), ("root", &[n, d], &roots)])?
        } else {
            self.run("node_cls", codes)?
        };
        Ok(rows::<3>(out(&m, "node_cls", "logits")?))
    }
    fn split(&mut self, codes: &[f32]) -> Result<(Vec<f32>, Vec<f32>), HeadError> {
        let mut m = self.run("split", codes)?;
        let l = m.remove("left").map(|t| t.data);
        let r = m.remove("right").map(|t| t.data);
        match (l, r) {
            (Some(l), Some(r)) => Ok((l, r)),
            _ => Err("split: missing output left/right".into()),
        }
    }
    fn similar(&mut self, codes: &[f32]) -> Result<(Vec<f32>, Vec<[f32; 16]>), HeadError> {
        let m = self.run("similar", codes)?;
        let child = out(&m, "similar", "child")?.data.clone();
        Ok((child, rows::<16>(out(&m, "similar", "params")?)))
    }
    fn shape_cls(&mut self, codes: &[f32]) -> Result<Vec<[f32; 3]>, HeadError> {
        let m = self.run("shape_cls", codes)?;
        Ok(rows::<3>(out(&m, "shape_cls", "logits")?))
    }
    fn cuboid(&mut self, codes: &[f32]) -> Result<Vec<[f32; 8]>, HeadError> {
        let m = self.run("cuboid", codes)?;
        Ok(rows::<8>(out(&m, "cuboid", "params")?))
    }
    fn cylinder(&mut self, codes: &[f32]) -> Result<Vec<[f32; 7]>, HeadError> {
        let m = self.run("cylinder", codes)?;
        Ok(rows::<7>(out(&m, "cylinder", "params")?))
    }
    fn irregular(&mut self, codes: &[f32]) -> Result<Vec<IrregularOutput>, HeadError> {
        let m = self.run("irregular", codes)?;
        let r = self.bundle.inputs().occupancy_resolution;
        let boxes = rows::<6>(out(&m, "irregular", "box")?);
        let occ = out(&m, "irregular", "occupancy")?;
        Ok(boxes
            .into_iter()
            .zip(occ.data.chunks_exact(r * r * r))
            .map(|(bbox, o)| IrregularOutput {
                bbox,
                resolution: [r, r, r],
                occupancy: o.to_vec(),
            })
            .collect())
    }
}

/// The learned two-step box estimator (obb_bird, obb_front), mapping the networks'
/// fractions back to metres through each view's [`bridgerecon_roi::ViewMap`]
/// (docs/model-bundle.md).
pub struct LearnedBox<'a> {
    pub bundle: &'a Bundle,
}

fn view_tensor(v: &View, channels: usize) -> Vec<f32> {
    let mut t = v.density.clone();
    if channels >= 2 {
        match &v.height {
            Some(h) => t.extend_from_slice(h),
            None => t.extend(std::iter::repeat_n(0.0, v.density.len())),
        }
    }
    t
}

fn nn_roi(e: NnError) -> RoiError {
    RoiError::Invalid(format!("learned box estimator: {e}"))
}

impl LearnedBox<'_> {
    fn run(&self, net: &str, input: &str, v: &View, output: &str) -> Result<Vec<f32>, RoiError> {
        let i = self.bundle.inputs();
        let (c, s) = (i.bird_channels, i.bird_size);
        if v.map.width != s || v.map.height != s {
            return Err(RoiError::Invalid(format!(
                "{net}: view is {}x{}, the network takes {s}x{s}",
                v.map.width, v.map.height
            )));
        }
        let data = view_tensor(v, c);
        let m = self
            .bundle
            .net(net)
            .and_then(|n| n.run(&[(input, &[1, c, s, s], &data)]))
            .map_err(nn_roi)?;
        m.get(output)
            .map(|t| t.data.clone())
            .ok_or_else(|| RoiError::Invalid(format!("{net}: no output {output:?}")))
    }
}

impl BoxEstimator for LearnedBox<'_> {
    fn footprint(&self, input: &BirdInput<'_>) -> bridgerecon_roi::Result<Obb2> {
        let o = self.run("obb_bird", "bird", input.view, "obb_xy")?;
        let m = &input.view.map;
        let (w, h) = (m.width as f64, m.height as f64);
        let [x, y] = m.to_plane(f64::from(o[0]) * w, f64::from(o[1]) * h);
        let metric_w = w * m.pixel_size;
        let b = Obb2 {
            tx: x,
            ty: y,
            rz: f64::from(o[2]),
            dx: (f64::from(o[3]) * metric_w).abs(),
            dy: (f64::from(o[4]) * metric_w).abs(),
        };
        b.validate()?;
        Ok(b.canonical())
    }
    fn height(&self, input: &FrontInput<'_>) -> bridgerecon_roi::Result<[f64; 2]> {
        let o = self.run("obb_front", "front", input.view, "obb_z")?;
        let m = &input.view.map;
        let metric_h = m.height as f64 * m.pixel_size;
        let bottom = m.origin[1] - metric_h;
        Ok([
            bottom + f64::from(o[0]) * metric_h,
            (f64::from(o[1]) * metric_h).abs(),
        ])
    }
}
