//! Point-BERT's FoldingNet-style decoder: coarse points per group from an MLP, then each folded into four fine
//! points by a 2×2 grid, optionally laid in a plane of the decoder's choosing.

use crate::model::norm::batch_norm_rows;
use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

/// The 2×2 folding grid's half-width in cloud units, as in Point-BERT.
const GRID: f64 = 0.05;

#[derive(Module, Debug)]
pub struct FoldingDecoder {
    mlp: Vec<Linear>,
    fold: Vec<Linear>,
    fold_bn: Vec<BatchNorm>,
    /// Per coarse point a 3 × 2 map that lays the grid in 3-D, added to the folding MLP's output.
    frame: Option<Linear>,
    num_coarse: usize,
    /// The grid's half-width in the decoder's units: Point-BERT's, times the point scale. Left at 0.05 in
    /// scaled units the four seeds of a coarse point are nearly equal and the fine points collapse onto it.
    grid: f64,
}

impl FoldingDecoder {
    /// `group_size` (M) fine points per group, M / 4 coarse ones. With `frame`, each coarse point's four seeds
    /// are also mapped into 3-D by a learned 3 × 2 matrix and added to its fine points (see
    /// [`DvaeConfig::fold_frame`](super::DvaeConfig::fold_frame)).
    pub fn new(
        input: usize,
        mlp_hidden: usize,
        fold_hidden: usize,
        group_size: usize,
        point_scale: f64,
        frame: bool,
        device: &Device,
    ) -> Self {
        let num_coarse = group_size / 4;
        Self {
            mlp: vec![
                LinearConfig::new(input, mlp_hidden).init(device),
                LinearConfig::new(mlp_hidden, mlp_hidden).init(device),
                LinearConfig::new(mlp_hidden, 3 * num_coarse).init(device),
            ],
            fold: vec![
                LinearConfig::new(input + 5, fold_hidden).init(device),
                LinearConfig::new(fold_hidden, fold_hidden).init(device),
                LinearConfig::new(fold_hidden, 3).init(device),
            ],
            fold_bn: vec![
                BatchNormConfig::new(fold_hidden).init(device),
                BatchNormConfig::new(fold_hidden).init(device),
            ],
            frame: frame.then(|| LinearConfig::new(input, 6 * num_coarse).init(device)),
            num_coarse,
            grid: GRID * point_scale,
        }
    }

    /// # Shapes
    /// `features`: [rows, C]; returns (coarse [rows, M/4, 3], fine [rows, M, 3]), both relative to group centres.
    pub fn forward(&self, features: Tensor<2>) -> (Tensor<3>, Tensor<3>) {
        let [rows, c] = features.dims();
        let (mc, fine_n) = (self.num_coarse, 4 * self.num_coarse);
        let mut h = features.clone();
        for (i, layer) in self.mlp.iter().enumerate() {
            h = layer.forward(h);
            if i + 1 < self.mlp.len() {
                h = relu(h);
            }
        }
        let coarse = h.reshape([rows, mc, 3]);
        let centre = coarse
            .clone()
            .unsqueeze_dim::<4>(2)
            .expand([rows, mc, 4, 3])
            .reshape([rows, fine_n, 3]);
        let g = self.grid as f32;
        let grid = Tensor::<2>::from_data(
            TensorData::new(vec![-g, -g, -g, g, g, -g, g, g], [4, 2]),
            &features.device(),
        );
        let seed = grid
            .reshape([1, 1, 4, 2])
            .expand([rows, mc, 4, 2])
            .reshape([rows, fine_n, 2]);
        let global = features
            .clone()
            .unsqueeze_dim::<3>(1)
            .expand([rows, fine_n, c]);
        let mut f = Tensor::cat(vec![global, seed.clone(), centre.clone()], 2)
            .reshape([rows * fine_n, c + 5]);
        for (i, layer) in self.fold.iter().enumerate() {
            f = layer.forward(f);
            if let Some(bn) = self.fold_bn.get(i) {
                f = relu(batch_norm_rows(bn, f));
            }
        }
        let mut fine = f.reshape([rows, fine_n, 3]) + centre; // [rows, M, 3]
        if let Some(frame) = &self.frame {
            // offset = A · seed, A = [a0 a1] per coarse point: a0 · seed_x + a1 · seed_y.
            let a = frame
                .forward(features)
                .reshape([rows, mc, 1, 6])
                .expand([rows, mc, 4, 6]);
            let seed = seed.reshape([rows, mc, 4, 2]);
            let along = |k: usize| {
                a.clone().narrow(3, 3 * k, 3)
                    * seed.clone().narrow(3, k, 1).expand([rows, mc, 4, 3])
            };
            fine = fine + (along(0) + along(1)).reshape([rows, fine_n, 3]);
        }
        (coarse, fine)
    }
}
