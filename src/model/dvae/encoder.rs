//! Point-BERT's group encoder: a mini-PointNet over the M points of each group.

use crate::model::norm::batch_norm_rows;
use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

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
        let f = relu(batch_norm_rows(&self.first_bn, self.first.forward(f))); // [rows·M, h1]
        let f = self.second.forward(f); // [rows·M, h2]
        let h2 = f.dims()[1];
        let f = f.reshape([rows, m, h2]);
        let global = f.clone().max_dim(1).expand([rows, m, h2]); // [rows, M, h2]
        let f = Tensor::cat(vec![global, f], 2).reshape([rows * m, 2 * h2]);
        let f = relu(batch_norm_rows(&self.third_bn, self.third.forward(f))); // [rows·M, h3]
        let f = self.fourth.forward(f); // [rows·M, encoder_dim]
        let dim = f.dims()[1];
        f.reshape([rows, m, dim]).max_dim(1).squeeze_dim(1) // [rows, encoder_dim]
    }
}
