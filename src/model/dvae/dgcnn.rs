//! Point-BERT's DGCNN over group centres: EdgeConv layers on a k-nearest-neighbour graph of the centres.

use burn::nn::{GroupNorm, GroupNormConfig, Linear, LinearConfig};
use burn::prelude::*;

use crate::model::norm::group_norm_leaky_rows;
use crate::ops::linear::{affine_rows, linear_rows};
use crate::ops::max_pool::max_over_middle;

/// One EdgeConv: for each centre and each of its k neighbours, [x_j − x_i, x_i] through a kernel-1 Conv2d
/// (a Linear), GroupNorm(4), LeakyReLU(0.2), then the max over neighbours.
#[derive(Module, Debug)]
pub struct EdgeConv {
    linear: Linear,
    norm: GroupNorm,
}

impl EdgeConv {
    pub fn new(input: usize, output: usize, device: &Device) -> Self {
        Self {
            linear: LinearConfig::new(2 * input, output)
                .with_bias(false)
                .init(device),
            norm: GroupNormConfig::new(4, output).init(device),
        }
    }

    /// # Shapes
    /// `x`: [batch · G, C]; `neighbours`: [batch · G · k] row indices; returns [batch · G, output].
    pub fn forward(
        &self,
        x: Tensor<2>,
        neighbours: Tensor<1, Int>,
        batch: usize,
        k: usize,
    ) -> Tensor<2> {
        let rows = x.dims()[0];
        let g = rows / batch;
        let h = self.edge_features(x, neighbours, k); // [rows·k, out]
        let out = h.dims()[1];
        let h = group_norm_leaky_rows(&self.norm, h.reshape([batch, g * k, out]), SLOPE); // [batch, G·k, out]
        max_over_middle(h.reshape([rows, k, out])) // [rows, out]
    }

    /// The Linear over [x_j − x_i, x_i] for every centre i and neighbour j, as x_j·W_d + x_i·(W_c − W_d): both
    /// products are taken once per centre, then gathered, instead of once per (centre, neighbour) pair. The same
    /// math with 1/(2k) of the multiply-adds, and the [rows·k, 2·C] concatenation is never built. W_d and W_c are
    /// the one Linear's weights, split by rows.
    ///
    /// # Shapes
    /// `x`: [rows, C]; `neighbours`: [rows · k]; returns [rows · k, out].
    fn edge_features(&self, x: Tensor<2>, neighbours: Tensor<1, Int>, k: usize) -> Tensor<2> {
        let [rows, c] = x.dims();
        let weight = self.linear.weight.val(); // [2C, out]
        let out = weight.dims()[1];
        let w_difference = weight.clone().narrow(0, 0, c);
        let w_centre = weight.narrow(0, c, c) - w_difference.clone();
        let neighbour = affine_rows(x.clone(), w_difference, None).select(0, neighbours); // [rows·k, out]
        let centre = affine_rows(x, w_centre, None).reshape([rows, 1, out]);
        (neighbour.reshape([rows, k, out]) + centre).reshape([rows * k, out])
    }
}

/// Point-BERT's LeakyReLU slope after every GroupNorm.
const SLOPE: f64 = 0.2;

/// The output layer's weight, [output, 18w], row-major: a copy for inference, where one cloud's 64 rows meet
/// Point-BERT's [2304, 8192] weight. The product as (Wᵀ · fᵀ)ᵀ with Wᵀ contiguous took 12.5 ms on flex where f · W
/// took 37.5 (19.7 against 34.5 on ndarray): the matrix kernels pack a large right-hand side for every call.
#[derive(Debug, Clone)]
pub struct OutputRows(Tensor<2>);

/// input Conv1d C_in→w, EdgeConv w→2w, 2w→4w, 4w→4w, 4w→8w, then the concatenation (18w) through Conv1d, GroupNorm(4)
/// and LeakyReLU(0.2) to `output`. Point-BERT's sizes are w = 128 (18w = 2304).
#[derive(Module, Debug)]
pub struct Dgcnn {
    input: Linear,
    layers: Vec<EdgeConv>,
    output: Linear,
    output_norm: GroupNorm,
}

impl Dgcnn {
    pub fn new(input: usize, width: usize, output: usize, device: &Device) -> Self {
        let w = width;
        let dims = [(w, 2 * w), (2 * w, 4 * w), (4 * w, 4 * w), (4 * w, 8 * w)];
        Self {
            input: LinearConfig::new(input, w).init(device),
            layers: dims
                .iter()
                .map(|&(i, o)| EdgeConv::new(i, o, device))
                .collect(),
            output: LinearConfig::new(18 * w, output)
                .with_bias(false)
                .init(device),
            output_norm: GroupNormConfig::new(4, output).init(device),
        }
    }

    /// # Shapes
    /// `features`: [batch, G, C_in]; `neighbours`: [batch · G · k] row indices of each centre's k nearest centres
    /// (itself included); returns [batch, G, output].
    pub fn forward(&self, features: Tensor<3>, neighbours: Tensor<1, Int>, k: usize) -> Tensor<3> {
        self.forward_with(features, neighbours, k, None)
    }

    /// The output layer's weight copied as rows, for [`forward_with`](Self::forward_with).
    pub fn output_rows(&self) -> OutputRows {
        let weight = self.output.weight.val(); // [18w, output]
        let device = weight.device();
        OutputRows(Tensor::from_data(weight.transpose().into_data(), &device))
    }

    /// [`forward`](Self::forward), with the output layer multiplied from `rows` when given: the same values.
    pub fn forward_with(
        &self,
        features: Tensor<3>,
        neighbours: Tensor<1, Int>,
        k: usize,
        rows: Option<&OutputRows>,
    ) -> Tensor<3> {
        let [batch, g, c] = features.dims();
        let mut f = linear_rows(&self.input, features.reshape([batch * g, c])); // [rows, w]
        let mut levels = Vec::with_capacity(self.layers.len());
        for layer in &self.layers {
            f = layer.forward(f, neighbours.clone(), batch, k);
            levels.push(f.clone());
        }
        let f = Tensor::cat(levels, 1); // [rows, 18w]
        let f = match rows {
            Some(OutputRows(w_t)) => w_t.clone().matmul(f.transpose()).transpose(),
            None => linear_rows(&self.output, f),
        }; // [rows, output]
        let out = f.dims()[1];
        group_norm_leaky_rows(&self.output_norm, f.reshape([batch, g, out]), SLOPE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    #[test]
    fn the_factored_edge_features_are_the_concatenated_linear() {
        let device = crate::device::DeviceChoice::Ndarray.device();
        let conv = EdgeConv::new(5, 8, &device);
        let (rows, k, c) = (6, 3, 5);
        let x = Tensor::<2>::random([rows, c], Distribution::Normal(0.0, 1.0), &device);
        let neighbours = Tensor::<1, Int>::from_ints(
            [0, 2, 5, 1, 0, 3, 2, 4, 1, 3, 5, 0, 4, 4, 2, 5, 1, 3],
            &device,
        );
        let factored = conv.edge_features(x.clone(), neighbours.clone(), k);
        let x_j = x.clone().select(0, neighbours).reshape([rows, k, c]);
        let x_i = x.unsqueeze_dim::<3>(1).expand([rows, k, c]);
        let concatenated = conv
            .linear
            .forward(Tensor::cat(vec![x_j - x_i.clone(), x_i], 2).reshape([rows * k, 2 * c]));
        assert_eq!(factored.dims(), [rows * k, 8]);
        crate::ops::assert_close(factored, concatenated, 1e-5);
    }

    #[test]
    fn the_output_from_rows_is_the_linear() {
        for choice in [
            crate::device::DeviceChoice::Ndarray,
            crate::device::DeviceChoice::Flex,
        ] {
            let device = choice.device();
            let net = Dgcnn::new(6, 4, 8, &device);
            let (batch, g, k) = (2, 5, 3);
            let features =
                Tensor::<3>::random([batch, g, 6], Distribution::Normal(0.0, 1.0), &device);
            let neighbours: Vec<i64> = (0..batch * g)
                .flat_map(|i| (0..k).map(move |j| ((i / g) * g + (i + j) % g) as i64))
                .collect();
            let neighbours =
                Tensor::<1, Int>::from_data(TensorData::new(neighbours, [batch * g * k]), &device);
            let plain = net.forward(features.clone(), neighbours.clone(), k);
            let rows = net.forward_with(features, neighbours, k, Some(&net.output_rows()));
            assert_eq!(rows.dims(), [batch, g, 8]);
            crate::ops::assert_close(
                rows.reshape([batch * g, 8]),
                plain.reshape([batch * g, 8]),
                1e-4,
            );
        }
    }
}
