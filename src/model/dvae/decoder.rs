//! Point-BERT's FoldingNet-style decoder: coarse points per group from an MLP, then each folded into four fine
//! points by a 2×2 grid, optionally laid in a plane of the decoder's choosing.

use crate::model::norm::batch_norm_relu_rows;
use crate::ops::linear::{affine_rows, linear_rows};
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
        let rows = features.dims()[0];
        let (mc, fine_n) = (self.num_coarse, 4 * self.num_coarse);
        let mut h = features.clone();
        for (i, layer) in self.mlp.iter().enumerate() {
            h = linear_rows(layer, h);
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
        let mut f = self.fold_first_layer(features.clone(), grid.clone(), coarse.clone());
        for (i, layer) in self.fold.iter().enumerate() {
            if i > 0 {
                f = linear_rows(layer, f);
            }
            if let Some(bn) = self.fold_bn.get(i) {
                f = batch_norm_relu_rows(bn, f);
            }
        }
        let mut fine = f.reshape([rows, fine_n, 3]) + centre; // [rows, M, 3]
        if let Some(frame) = &self.frame {
            // offset = A · seed, A = [a0 a1] per coarse point: a0 · seed_x + a1 · seed_y.
            let a = linear_rows(frame, features)
                .reshape([rows, mc, 1, 6])
                .expand([rows, mc, 4, 6]);
            let seed = grid.reshape([1, 1, 4, 2]).expand([rows, mc, 4, 2]);
            let along = |k: usize| {
                a.clone().narrow(3, 3 * k, 3)
                    * seed.clone().narrow(3, k, 1).expand([rows, mc, 4, 3])
            };
            fine = fine + (along(0) + along(1)).reshape([rows, fine_n, 3]);
        }
        (coarse, fine)
    }

    /// The folding MLP's first Linear over [global, seed_s, coarse_p] for every fine point (coarse point p, grid
    /// seed s), as global·W_g + seed_s·W_s + coarse_p·W_c + b: each term taken once per group, per seed or per
    /// coarse point, then broadcast, instead of once per fine point over an M-row concatenation. The same math;
    /// at Point-BERT's sizes (256 + 5 → 512 over 32 fine points per group) it is about 1/30 of the layer's
    /// multiply-adds. The weights are the one Linear's, split by rows.
    ///
    /// # Shapes
    /// `features`: [rows, C]; `grid`: [4, 2]; `coarse`: [rows, M/4, 3]; returns [rows · M, fold_hidden].
    fn fold_first_layer(
        &self,
        features: Tensor<2>,
        grid: Tensor<2>,
        coarse: Tensor<3>,
    ) -> Tensor<2> {
        let [rows, c] = features.dims();
        let mc = coarse.dims()[1];
        let layer = &self.fold[0];
        let weight = layer.weight.val(); // [C + 5, fold_hidden]
        let hidden = weight.dims()[1];
        let w_global = weight.clone().narrow(0, 0, c);
        let w_seed = weight.clone().narrow(0, c, 2);
        let w_coarse = weight.narrow(0, c + 2, 3);
        let bias = layer.bias.as_ref().map(|b| b.val());
        let per_group = affine_rows(features, w_global, bias); // [rows, hidden]
        let per_seed = affine_rows(grid, w_seed, None).reshape([1, 1, 4, hidden]);
        let per_coarse = affine_rows(coarse.reshape([rows * mc, 3]), w_coarse, None);
        let per_point =
            per_coarse.reshape([rows, mc, 1, hidden]) + per_group.reshape([rows, 1, 1, hidden]);
        (per_point.expand([rows, mc, 4, hidden]) + per_seed).reshape([rows * mc * 4, hidden])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ops::assert_close;
    use burn::tensor::Distribution;

    #[test]
    fn the_factored_fold_layer_is_the_concatenated_linear() {
        let device = crate::device::DeviceChoice::Ndarray.device().autodiff();
        let decoder = FoldingDecoder::new(6, 8, 7, 8, 10.0, false, &device);
        let (rows, mc, c) = (3, 2, 6);
        let features =
            Tensor::<2>::random([rows, c], Distribution::Normal(0.0, 1.0), &device).require_grad();
        let coarse = Tensor::<3>::random([rows, mc, 3], Distribution::Normal(0.0, 1.0), &device)
            .require_grad();
        let grid = Tensor::<2>::random([4, 2], Distribution::Normal(0.0, 1.0), &device);
        let factored = decoder.fold_first_layer(features.clone(), grid.clone(), coarse.clone());
        // The concatenation as it was built: fine point p·4 + s holds [global, seed_s, coarse_p].
        let global = features
            .clone()
            .unsqueeze_dim::<3>(1)
            .expand([rows, mc * 4, c]);
        let seed = grid
            .reshape([1, 1, 4, 2])
            .expand([rows, mc, 4, 2])
            .reshape([rows, mc * 4, 2]);
        let centre = coarse
            .clone()
            .unsqueeze_dim::<4>(2)
            .expand([rows, mc, 4, 3])
            .reshape([rows, mc * 4, 3]);
        let concatenated = decoder.fold[0]
            .forward(Tensor::cat(vec![global, seed, centre], 2).reshape([rows * mc * 4, c + 5]));
        assert_eq!(factored.dims(), [rows * mc * 4, 7]);
        assert_close(factored.clone(), concatenated.clone(), 1e-5);
        // Backward through the broadcasts reaches the inputs with the same gradients.
        let grads_a = factored.powi_scalar(2).sum().backward();
        let grads_b = concatenated.powi_scalar(2).sum().backward();
        for (x, y) in [
            (
                features.grad(&grads_a).unwrap(),
                features.grad(&grads_b).unwrap(),
            ),
            (
                coarse.grad(&grads_a).unwrap().reshape([rows * mc, 3]),
                coarse.grad(&grads_b).unwrap().reshape([rows * mc, 3]),
            ),
        ] {
            assert_close(x, y, 1e-4);
        }
    }
}
