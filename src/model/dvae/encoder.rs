//! Point-BERT's group encoder: a mini-PointNet over the M points of each group.

use crate::model::norm::batch_norm_relu_rows;
use crate::ops::linear::{affine_rows, linear_rows};
use crate::ops::max_pool::max_over_middle;
use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::prelude::*;

/// Conv1d 3→h1, BN, ReLU, Conv1d h1→h2, max-pool; the pooled feature concatenated back (2·h2); Conv1d 2·h2→h3, BN,
/// ReLU, Conv1d h3→encoder_dim, max-pool. A kernel-1 Conv1d is a Linear over points, which is how it runs here.
#[derive(Module, Debug)]
pub struct GroupEncoder {
    first: Linear,
    first_bn: BatchNorm,
    second: Linear,
    third: Linear,
    third_bn: BatchNorm,
    fourth: Linear,
}

impl GroupEncoder {
    pub fn new(hidden: [usize; 3], encoder_dim: usize, device: &Device) -> Self {
        let [h1, h2, h3] = hidden;
        Self {
            first: LinearConfig::new(3, h1).init(device),
            first_bn: BatchNormConfig::new(h1).init(device),
            second: LinearConfig::new(h1, h2).init(device),
            third: LinearConfig::new(2 * h2, h3).init(device),
            third_bn: BatchNormConfig::new(h3).init(device),
            fourth: LinearConfig::new(h3, encoder_dim).init(device),
        }
    }

    /// # Shapes
    /// `groups`: [rows, M, 3] recentred group points (rows = batch · G); returns [rows, encoder_dim].
    pub fn forward(&self, groups: Tensor<3>) -> Tensor<2> {
        let [rows, m, _] = groups.dims();
        let f = groups.reshape([rows * m, 3]);
        let f = batch_norm_relu_rows(&self.first_bn, linear_rows(&self.first, f)); // [rows·M, h1]
        let f = linear_rows(&self.second, f); // [rows·M, h2]
        let h2 = f.dims()[1];
        let global = max_over_middle(f.clone().reshape([rows, m, h2])); // [rows, h2]
        let f = batch_norm_relu_rows(&self.third_bn, self.third_layer(global, f, m)); // [rows·M, h3]
        let f = linear_rows(&self.fourth, f); // [rows·M, encoder_dim]
        let dim = f.dims()[1];
        max_over_middle(f.reshape([rows, m, dim])) // [rows, encoder_dim]
    }

    /// The third Linear over [global, f_p] for every point p of a group, as global·W_g + f_p·W_f + b: the
    /// global feature's product is taken once per group, not once per point, and the [rows·M, 2·h2]
    /// concatenation is never built. The same math with about half the layer's multiply-adds; the weights are
    /// the one Linear's, split by rows.
    ///
    /// # Shapes
    /// `global`: [rows, h2]; `f`: [rows·M, h2]; returns [rows·M, h3].
    fn third_layer(&self, global: Tensor<2>, f: Tensor<2>, m: usize) -> Tensor<2> {
        let [rows, h2] = global.dims();
        let weight = self.third.weight.val(); // [2·h2, h3]
        let h3 = weight.dims()[1];
        let w_global = weight.clone().narrow(0, 0, h2);
        let w_point = weight.narrow(0, h2, h2);
        let bias = self.third.bias.as_ref().map(|b| b.val());
        let per_group = affine_rows(global, w_global, bias); // [rows, h3]
        let per_point = affine_rows(f, w_point, None).reshape([rows, m, h3]);
        (per_point + per_group.reshape([rows, 1, h3])).reshape([rows * m, h3])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    #[test]
    fn the_factored_third_layer_is_the_concatenated_linear() {
        let device = crate::device::DeviceChoice::Ndarray.device();
        let encoder = GroupEncoder::new([4, 6, 5], 3, &device);
        let (rows, m, h2) = (3, 7, 6);
        let f = Tensor::<2>::random([rows * m, h2], Distribution::Normal(0.0, 1.0), &device);
        let global = f
            .clone()
            .reshape([rows, m, h2])
            .max_dim(1)
            .reshape([rows, h2]);
        let factored = encoder.third_layer(global.clone(), f.clone(), m);
        let expanded = global.reshape([rows, 1, h2]).expand([rows, m, h2]);
        let concatenated = encoder.third.forward(
            Tensor::cat(vec![expanded, f.reshape([rows, m, h2])], 2).reshape([rows * m, 2 * h2]),
        );
        assert_eq!(factored.dims(), [rows * m, 5]);
        crate::ops::assert_close(factored, concatenated, 1e-5);
    }
}
