//! Point-BERT's discrete VAE, the tokenizer: group encoder → DGCNN → token logits → Gumbel-softmax over a codebook →
//! DGCNN → folding decoder.

mod decoder;
mod dgcnn;
mod encoder;
mod gumbel;

pub use decoder::FoldingDecoder;
pub use dgcnn::{Dgcnn, EdgeConv, OutputRows};
pub use encoder::GroupEncoder;
pub use gumbel::{cosine_schedule, gumbel_softmax, gumbel_softmax_with, one_hot_argmax};

use burn::module::Param;
use burn::prelude::*;
use burn::tensor::Distribution;

use super::chamfer::chamfer_l1;
use crate::cloud::GroupingConfig;
use crate::ops::linear::affine_rows;
use crate::ops::softmax::softmax_last;

/// Every size of the tokenizer. The defaults pretrain in minutes on 2 cores; `configs/dvae_paper.json` holds
/// the authors' sizes (1024 points, 64 × 32 groups, 8192 tokens of dimension 768, DGCNN width 128).
#[derive(Config, Debug)]
pub struct DvaeConfig {
    #[config(default = "GroupingConfig::new()")]
    pub grouping: GroupingConfig,
    /// Neighbours per centre in the DGCNN graph, and the offsets the decoder sees with
    /// [`decoder_centre_offsets`](Self::decoder_centre_offsets). Point-BERT: 4.
    #[config(default = 16)]
    pub dgcnn_k: usize,
    /// Point-BERT: [128, 256, 512].
    #[config(default = "[32, 64, 64]")]
    pub encoder_hidden: [usize; 3],
    /// Point-BERT: 256.
    #[config(default = 64)]
    pub encoder_dim: usize,
    /// Codebook entries. Point-BERT: 8192.
    #[config(default = 256)]
    pub num_tokens: usize,
    /// φ's dimension, the shape embedding. Point-BERT: 256; the paper's embeddings: 768.
    #[config(default = 256)]
    pub token_dim: usize,
    /// DGCNN base width w (layers 2w, 4w, 4w, 8w). Point-BERT: 128.
    #[config(default = 16)]
    pub dgcnn_width: usize,
    /// Point-BERT: 256.
    #[config(default = 64)]
    pub decoder_dim: usize,
    /// Hidden width of the coarse MLP. Point-BERT: 1024.
    #[config(default = 128)]
    pub decoder_mlp_hidden: usize,
    /// Hidden width of the folding layers. Point-BERT: 512.
    #[config(default = 32)]
    pub decoder_fold_hidden: usize,
    /// Group points are multiplied by this before the encoder and the decoder's points divided by it, so that
    /// the networks work at unit scale: a group of a unit-sphere cloud spans about 0.1. Point-BERT: 1. Losses
    /// and metrics stay in cloud units.
    #[config(default = 10.0)]
    pub point_scale: f64,
    /// Lay each coarse point's 2×2 folding grid in a plane the decoder predicts (a 3 × 2 map per coarse point,
    /// added to the folding MLP's output). Point-BERT's folding MLP must learn to spread the four points from the
    /// seed alone; with the map a short run's first epochs reconstruct better. It does not lift the end result:
    /// there the coarse points themselves are placed poorly (`cd_l1_coarse`). Point-BERT: false.
    #[config(default = true)]
    pub fold_frame: bool,
    /// Give the decoding DGCNN each centre's offsets to its k nearest centres beside its token. Point-BERT's
    /// decoder uses the centres only to build its graph, so a group's extent and orientation must come through
    /// one token of `num_tokens`; the centres are part of the encoding and already say much of both. Point-BERT:
    /// `null` or false (a config written before the option reads as Point-BERT's form).
    #[config(default = "Some(true)")]
    pub decoder_centre_offsets: Option<bool>,
}

impl DvaeConfig {
    /// Whether the decoder gets the centres' offsets ([`decoder_centre_offsets`](Self::decoder_centre_offsets)).
    pub fn centre_offsets(&self) -> bool {
        self.decoder_centre_offsets.unwrap_or(false)
    }

    /// Neighbours per centre as built: `dgcnn_k`, or every centre when there are fewer groups than that.
    pub fn neighbours(&self) -> usize {
        self.dgcnn_k.min(self.grouping.num_groups)
    }

    pub fn init(&self, device: &Device) -> DiscreteVae {
        DiscreteVae {
            encoder: GroupEncoder::new(self.encoder_hidden, self.encoder_dim, device),
            dgcnn_logits: Dgcnn::new(self.encoder_dim, self.dgcnn_width, self.num_tokens, device),
            codebook: Param::from_tensor(Tensor::random(
                [self.num_tokens, self.token_dim],
                Distribution::Normal(0.0, 1.0),
                device,
            )),
            dgcnn_decode: Dgcnn::new(
                self.token_dim + self.centre_offsets() as usize * 3 * self.neighbours(),
                self.dgcnn_width,
                self.decoder_dim,
                device,
            ),
            decoder: FoldingDecoder::new(
                self.decoder_dim,
                self.decoder_mlp_hidden,
                self.decoder_fold_hidden,
                self.grouping.group_size,
                self.point_scale,
                self.fold_frame,
                device,
            ),
            dgcnn_k: self.neighbours(),
            point_scale: self.point_scale,
            centre_offsets: self.centre_offsets(),
        }
    }
}

#[derive(Module, Debug)]
pub struct DiscreteVae {
    encoder: GroupEncoder,
    dgcnn_logits: Dgcnn,
    codebook: Param<Tensor<2>>,
    dgcnn_decode: Dgcnn,
    decoder: FoldingDecoder,
    dgcnn_k: usize,
    point_scale: f64,
    centre_offsets: bool,
}

/// The tokenizer's input: grouped clouds, with the centres' neighbour graph built on the host.
#[derive(Debug, Clone)]
pub struct GroupedClouds {
    /// [batch · G, M, 3]: group points relative to their centres.
    pub neighbourhoods: Tensor<3>,
    /// [batch, G, 3].
    pub centres: Tensor<3>,
    /// [batch · G · k]: row indices of each centre's k nearest centres in the same cloud.
    pub centre_knn: Tensor<1, Int>,
}

/// One forward pass.
#[derive(Debug, Clone)]
pub struct DvaeOutput {
    /// [batch, G, num_tokens].
    pub logits: Tensor<3>,
    /// [batch · G, M/4, 3] and [batch · G, M, 3].
    pub coarse: Tensor<3>,
    pub fine: Tensor<3>,
}

/// The loss and its parts.
#[derive(Debug, Clone)]
pub struct DvaeLoss {
    /// [1]: CD-L1(coarse) + CD-L1(fine) + w · KL.
    pub total: Tensor<1>,
    /// [1]: CD-L1 of the fine points, mean over groups.
    pub cd_l1_fine: Tensor<1>,
    /// [1]: CD-L1 of the M/4 coarse points, mean over groups.
    pub cd_l1_coarse: Tensor<1>,
    /// [1]: KL(mean token distribution ‖ uniform).
    pub kl: Tensor<1>,
    /// [1]: the mean entropy of each group's token distribution.
    pub entropy: Tensor<1>,
}

impl DiscreteVae {
    pub fn num_tokens(&self) -> usize {
        self.codebook.dims()[0]
    }

    pub fn token_dim(&self) -> usize {
        self.codebook.dims()[1]
    }

    /// [batch, G, num_tokens]: the token logits of every group.
    pub fn logits(&self, input: &GroupedClouds) -> Tensor<3> {
        self.logits_with(input, None)
    }

    /// The logits layer's weight laid out for [`encode_with`](Self::encode_with).
    pub fn logits_rows(&self) -> OutputRows {
        self.dgcnn_logits.output_rows()
    }

    fn logits_with(&self, input: &GroupedClouds, rows: Option<&OutputRows>) -> Tensor<3> {
        let [batch, g, _] = input.centres.dims();
        let f = self
            .encoder
            .forward(input.neighbourhoods.clone() * self.point_scale); // [batch·G, encoder_dim]
        let dim = f.dims()[1];
        self.dgcnn_logits.forward_with(
            f.reshape([batch, g, dim]),
            input.centre_knn.clone(),
            self.dgcnn_k,
            rows,
        )
    }

    /// Encodes and reconstructs with Gumbel-softmax at `temperature`; `hard` makes the samples one-hot.
    pub fn forward(&self, input: &GroupedClouds, temperature: f64, hard: bool) -> DvaeOutput {
        self.sample_and_decode(input, None, temperature, hard)
    }

    /// [`forward`](Self::forward) with the Gumbel noise drawn from `uniform` ([batch, G, num_tokens], in (0, 1]):
    /// one training step, the same on any backend.
    pub fn forward_with_noise(
        &self,
        input: &GroupedClouds,
        uniform: Tensor<3>,
        temperature: f64,
        hard: bool,
    ) -> DvaeOutput {
        self.sample_and_decode(input, Some(uniform), temperature, hard)
    }

    /// Logits, Gumbel-softmax samples (noise from `uniform`, else drawn from the backend), then the decoder.
    fn sample_and_decode(
        &self,
        input: &GroupedClouds,
        uniform: Option<Tensor<3>>,
        temperature: f64,
        hard: bool,
    ) -> DvaeOutput {
        let [batch, g, _] = input.centres.dims();
        let logits = self.logits(input);
        let n = logits.dims()[2];
        let sample = match uniform {
            Some(u) => gumbel_softmax_with(logits.clone(), u, temperature, hard),
            None => gumbel_softmax(logits.clone(), temperature, hard),
        }; // [batch, G, N]
        self.decode(input, logits, sample.reshape([batch * g, n]))
    }

    /// Reconstructs with hard tokens, the argmax of every group's logits: no noise, so the same input gives the
    /// same output.
    pub fn reconstruct(&self, input: &GroupedClouds) -> DvaeOutput {
        let [batch, g, _] = input.centres.dims();
        let logits = self.logits(input);
        let n = logits.dims()[2];
        let sample = one_hot_argmax(logits.clone().detach());
        self.decode(input, logits, sample.reshape([batch * g, n]))
    }

    /// Codebook mixing by `sample` ([batch · G, N]), then the DGCNN and the folding decoder.
    fn decode(&self, input: &GroupedClouds, logits: Tensor<3>, sample: Tensor<2>) -> DvaeOutput {
        let [batch, g, _] = input.centres.dims();
        let mut tokens = affine_rows(sample, self.codebook.val(), None); // [batch·G, token_dim]
        if self.centre_offsets {
            tokens = Tensor::cat(vec![tokens, self.centre_offsets(input)], 1);
        }
        let d = tokens.dims()[1];
        let f = self.dgcnn_decode.forward(
            tokens.reshape([batch, g, d]),
            input.centre_knn.clone(),
            self.dgcnn_k,
        );
        let dd = f.dims()[2];
        let (coarse, fine) = self.decoder.forward(f.reshape([batch * g, dd]));
        DvaeOutput {
            logits,
            coarse: coarse / self.point_scale,
            fine: fine / self.point_scale,
        }
    }

    /// [batch · G, 3k]: each centre's offsets to its k nearest centres (itself first, so the first three are 0),
    /// nearest first, at the networks' scale.
    fn centre_offsets(&self, input: &GroupedClouds) -> Tensor<2> {
        let [batch, g, _] = input.centres.dims();
        let rows = batch * g;
        let k = self.dgcnn_k;
        let centres = input.centres.clone().reshape([rows, 3]);
        let neighbours = centres
            .clone()
            .select(0, input.centre_knn.clone())
            .reshape([rows, k, 3]);
        ((neighbours - centres.unsqueeze_dim::<3>(1)) * self.point_scale).reshape([rows, 3 * k])
    }

    /// Chamfer-L1(coarse) + Chamfer-L1(fine) + `kl_weight` · KL(q̄ ‖ uniform), q̄ the token distribution averaged
    /// over a cloud's groups. (Point-BERT's `kl_div(log q̄, log u, log_target=True)` is the reverse direction,
    /// KL(u ‖ q̄); both vanish exactly when q̄ is uniform.) With `entropy_weight`, plus that weight times each
    /// group's own entropy: a cloud has fewer groups than there are tokens, so the KL alone is met by flat
    /// distributions whose argmax can fall on a few tokens; peaked ones must spread their argmax instead.
    pub fn loss(
        &self,
        input: &GroupedClouds,
        output: &DvaeOutput,
        kl_weight: f64,
        entropy_weight: Option<f64>,
    ) -> DvaeLoss {
        let coarse = chamfer_l1(output.coarse.clone(), input.neighbourhoods.clone()).mean();
        let fine = chamfer_l1(output.fine.clone(), input.neighbourhoods.clone()).mean();
        let [batch, g, n] = output.logits.dims();
        let q = softmax_last(output.logits.clone(), 1.0); // [batch, G, N]
        let q_mean = q.clone().mean_dim(1); // [batch, 1, N]
        let log_q_mean = q_mean.clone().clamp_min(1e-20).log();
        let kl = (q_mean * (log_q_mean + (n as f64).ln())).sum() / batch as f64;
        let entropy = (q.clone() * q.clamp_min(1e-20).log()).sum().neg() / (batch * g) as f64;
        let mut total = coarse.clone() + fine.clone() + kl.clone() * kl_weight;
        if let Some(w) = entropy_weight {
            total = total + entropy.clone() * w;
        }
        DvaeLoss {
            total,
            cd_l1_fine: fine,
            cd_l1_coarse: coarse,
            kl,
            entropy,
        }
    }

    /// φ: for every group the codebook vector of its hard token (the argmax, no noise), and the tokens.
    ///
    /// # Shapes
    /// returns ([batch, G, token_dim], [batch, G]).
    pub fn encode(&self, input: &GroupedClouds) -> (Tensor<3>, Tensor<2, Int>) {
        self.encode_with(input, None)
    }

    /// [`encode`](Self::encode) with the logits layer multiplied from [`logits_rows`](Self::logits_rows): the
    /// same tokens, faster on one cloud at Point-BERT's sizes.
    pub fn encode_with(
        &self,
        input: &GroupedClouds,
        rows: Option<&OutputRows>,
    ) -> (Tensor<3>, Tensor<2, Int>) {
        let logits = self.logits_with(input, rows);
        let [batch, g, _] = logits.dims();
        let tokens = logits.argmax(2).reshape([batch * g]);
        let phi = self.codebook.val().select(0, tokens.clone()); // [batch·G, token_dim]
        (
            phi.reshape([batch, g, self.token_dim()]),
            tokens.reshape([batch, g]),
        )
    }
}
