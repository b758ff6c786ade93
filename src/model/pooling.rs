//! Chamfer part pooling (the paper's Appendix B, equation 3): group embeddings φ_j to part embeddings ψ_k.

use burn::prelude::*;
use burn::tensor::activation::softmax;

use crate::cloud::{Grouping, group_part_chamfer};

/// How many floats one chunk of the [N, parts, N] masked distance tensor may hold.
const CHUNK_ELEMENTS: usize = 1 << 24;

#[derive(Config, Debug)]
pub struct PoolingConfig {
    /// τ in softmax_j((1 / (CD_jk + ε)) / τ). The paper's form is τ = 1.
    #[config(default = 1.0)]
    pub temperature: f64,
    /// ε keeps 1 / CD finite where a group lies exactly on a part.
    #[config(default = 1e-6)]
    pub epsilon: f64,
}

impl PoolingConfig {
    pub fn init(&self) -> ChamferPooling {
        ChamferPooling {
            temperature: self.temperature,
            epsilon: self.epsilon,
        }
    }
}

/// M_jk = softmax over groups j of 1 / (ChamferDist(group_j, part_k) + ε), and ψ_k = Σ_j M_jk φ_j.
///
/// ChamferDist is the Chamfer-L2 of [`super::chamfer::chamfer_l2`]: the mean squared distance from each point of one
/// set to the other, summed over both directions. Because 1/CD is large (clouds live in the unit sphere), the
/// softmax is nearly one-hot: each part takes the embedding of the group closest to it.
#[derive(Debug, Clone)]
pub struct ChamferPooling {
    pub temperature: f64,
    pub epsilon: f64,
}

impl ChamferPooling {
    /// CD between every group and every part. Group points are cloud points, so one [N, N] distance matrix
    /// serves both directions: rows gathered by `members` give group → cloud, and a masked minimum over each
    /// part's columns gives every point's distance to every part.
    ///
    /// # Shapes
    /// `cloud`: [N, 3]; `labels`: [N] in 0..num_parts; `members`: [G · M], each group's point indices;
    /// returns [G, num_parts].
    pub fn chamfer_matrix(
        &self,
        cloud: Tensor<2>,
        labels: Tensor<1, Int>,
        members: Tensor<1, Int>,
        group_size: usize,
        num_parts: usize,
    ) -> Tensor<2> {
        let [n, _] = cloud.dims();
        let m = group_size.max(1);
        let g = members.dims()[0] / m;
        let d = gram_sq_distances(cloud); // [N, N]
        // [N, K] membership; not `one_hot`, which refuses a single class.
        let parts = Tensor::<1, Int>::arange(0..num_parts as i64, &labels.device());
        let member = labels
            .unsqueeze_dim::<2>(1)
            .expand([n, num_parts])
            .equal(parts.unsqueeze_dim::<2>(0).expand([n, num_parts]))
            .float();
        let counts = member.clone().sum_dim(0); // [1, K]

        // Part → group: each part point's nearest point of group j, averaged over the part.
        let part_to_group = d
            .clone()
            .select(0, members.clone())
            .reshape([g, m, n])
            .min_dim(1)
            .squeeze_dim::<2>(1); // [G, N]
        let part_to_group = part_to_group.matmul(member.clone()) / counts.clamp_min(1.0); // [G, K]

        // Group → part: every point's nearest point of part k (others pushed out of reach), then averaged over
        // each group's members.
        let far = 1e12;
        let outside = (member.ones_like() - member).swap_dims(0, 1) * far; // [K, N]
        let chunk = (CHUNK_ELEMENTS / (n * n).max(1)).clamp(1, num_parts.max(1));
        let mut columns = Vec::with_capacity(num_parts.div_ceil(chunk));
        for start in (0..num_parts).step_by(chunk) {
            let end = (start + chunk).min(num_parts);
            let mask = outside
                .clone()
                .narrow(0, start, end - start)
                .unsqueeze_dim::<3>(0); // [1, c, N]
            columns.push(
                (d.clone().unsqueeze_dim::<3>(1) + mask)
                    .min_dim(2)
                    .squeeze_dim::<2>(2),
            ); // [N, c]
        }
        let nearest = Tensor::cat(columns, 1); // [N, K]
        let group_to_part = nearest
            .select(0, members)
            .reshape([g, m, num_parts])
            .mean_dim(1)
            .squeeze_dim::<2>(1); // [G, K]
        group_to_part + part_to_group
    }

    /// The pooling weights M: [G, K], each column summing to 1 over groups.
    pub fn weights(&self, chamfer: Tensor<2>) -> Tensor<2> {
        softmax((chamfer + self.epsilon).recip() / self.temperature, 0)
    }

    /// ψ: [K, token_dim] from φ: [G, token_dim].
    pub fn pool(&self, weights: Tensor<2>, phi: Tensor<2>) -> Tensor<2> {
        weights.swap_dims(0, 1).matmul(phi)
    }

    /// Equation 3 for one cloud held on the host, the form training and the decomposer use: the Chamfer matrix
    /// from [`group_part_chamfer`], then [`weights`](Self::weights) and [`pool`](Self::pool) on `phi`'s device.
    /// Returns (M [G, K], ψ [K, token_dim]).
    pub fn forward_host(
        &self,
        points: &[[f32; 3]],
        labels: &[u32],
        grouping: &Grouping,
        num_parts: usize,
        phi: Tensor<2>,
    ) -> (Tensor<2>, Tensor<2>) {
        let chamfer = group_part_chamfer(
            points,
            labels,
            &grouping.members,
            grouping.group_size,
            num_parts,
        );
        let groups = chamfer.len() / num_parts.max(1);
        let chamfer =
            Tensor::from_data(TensorData::new(chamfer, [groups, num_parts]), &phi.device());
        self.weigh_and_pool(chamfer, phi)
    }

    /// The whole of equation 3 for one cloud; returns (M [G, K], ψ [K, token_dim]).
    pub fn forward(
        &self,
        cloud: Tensor<2>,
        labels: Tensor<1, Int>,
        members: Tensor<1, Int>,
        group_size: usize,
        num_parts: usize,
        phi: Tensor<2>,
    ) -> (Tensor<2>, Tensor<2>) {
        let chamfer = self.chamfer_matrix(cloud, labels, members, group_size, num_parts);
        self.weigh_and_pool(chamfer, phi)
    }

    /// (M, ψ) from the Chamfer matrix, whichever form computed it.
    fn weigh_and_pool(&self, chamfer: Tensor<2>, phi: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let weights = self.weights(chamfer);
        let psi = self.pool(weights.clone(), phi);
        (weights, psi)
    }
}

/// [N, N] squared distances as |a|² + |b|² − 2a·b, one matrix product. Pooling needs only which group is
/// nearest, which the form's rounding (about 1e-7 in the unit sphere) does not change; it is clamped at zero.
fn gram_sq_distances(points: Tensor<2>) -> Tensor<2> {
    let norms = points.clone().powi_scalar(2).sum_dim(1); // [N, 1]
    let gram = points.clone().matmul(points.transpose()); // [N, N]
    (norms.clone() + norms.transpose() - gram * 2.0).clamp_min(0.0)
}
