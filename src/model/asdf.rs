//! A-SDF (Mu et al., ICCV 2021), the paper's baseline for joint states: a DeepSDF-style auto-decoder that maps a
//! point, a shape code and an articulation code (the joint states, one value per joint) to a signed distance.
//!
//! Each training instance owns its shape code, a parameter of its own, so a step only reaches the codes of the
//! instances in its batch: Burn's optimisers update only parameters that received a gradient. At test time the
//! decoder is frozen and the two codes of an unseen pose are fitted to its SDF samples ([`fit_codes`]).

use burn::module::Param;
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use burn::tensor::Distribution;
use burn::tensor::activation::{relu, tanh};

#[derive(Config, Debug)]
pub struct AsdfConfig {
    /// Training instances, one shape code each; set from the data when training.
    #[config(default = 0)]
    pub num_instances: usize,
    /// Joints per object, fixed per group of objects: the articulation code's length; set from the data.
    #[config(default = 0)]
    pub num_joints: usize,
    /// The authors': 253 (with the articulation code, 256 inputs beside the point).
    #[config(default = 61)]
    pub shape_dim: usize,
    /// The authors': 512.
    #[config(default = 128)]
    pub hidden: usize,
    /// Hidden layers; the input is concatenated again before layer `layers / 2`, as in DeepSDF. The authors': 8.
    #[config(default = 4)]
    pub layers: usize,
    /// Standard deviation of the codes' initial values (DeepSDF: 0.01).
    #[config(default = 0.01)]
    pub code_init_std: f64,
    /// The clamp δ of the training loss (DeepSDF: 0.1, for shapes in the unit sphere).
    #[config(default = 0.1)]
    pub delta: f64,
    /// The weight of the codes' squared norm in the training loss (DeepSDF: 1e-4).
    #[config(default = 1e-4)]
    pub code_weight: f64,
}

impl AsdfConfig {
    pub fn init(&self, device: &Device) -> Asdf {
        let input = 3 + self.shape_dim + self.num_joints;
        let skip = self.layers / 2;
        let layers = (0..self.layers.max(1))
            .map(|l| {
                let from = match l {
                    0 => input,
                    l if l == skip => self.hidden + input,
                    _ => self.hidden,
                };
                LinearConfig::new(from, self.hidden).init(device)
            })
            .collect();
        Asdf {
            decoder: AsdfDecoder {
                layers,
                // Near zero, so that tanh starts inside the clamp band: outside it the clamped L1 has no gradient,
                // and a ReLU stack's first outputs easily lie there.
                output: LinearConfig::new(self.hidden, 1)
                    .with_initializer(Initializer::Normal {
                        mean: 0.0,
                        std: 1e-3,
                    })
                    .init(device),
                skip,
                shape_dim: self.shape_dim,
                num_joints: self.num_joints,
            },
            codes: (0..self.num_instances)
                .map(|_| {
                    Param::from_tensor(Tensor::random(
                        [self.shape_dim],
                        Distribution::Normal(0.0, self.code_init_std),
                        device,
                    ))
                })
                .collect(),
            delta: self.delta,
            code_weight: self.code_weight,
        }
    }
}

/// The MLP: [x, z, a] → ReLU layers, the input concatenated again at `skip` → tanh(SDF).
#[derive(Module, Debug)]
pub struct AsdfDecoder {
    layers: Vec<Linear>,
    output: Linear,
    skip: usize,
    shape_dim: usize,
    num_joints: usize,
}

impl AsdfDecoder {
    pub fn shape_dim(&self) -> usize {
        self.shape_dim
    }

    pub fn num_joints(&self) -> usize {
        self.num_joints
    }

    /// # Shapes
    /// `points`: [n, 3]; `shape`: [n, shape_dim]; `articulation`: [n, num_joints]; returns [n].
    pub fn forward(
        &self,
        points: Tensor<2>,
        shape: Tensor<2>,
        articulation: Tensor<2>,
    ) -> Tensor<1> {
        let input = Tensor::cat(vec![points, shape, articulation], 1);
        let mut h = input.clone();
        for (l, layer) in self.layers.iter().enumerate() {
            if l == self.skip && l > 0 {
                h = Tensor::cat(vec![h, input.clone()], 1);
            }
            h = relu(layer.forward(h));
        }
        let n = h.dims()[0];
        tanh(self.output.forward(h)).reshape([n])
    }
}

#[derive(Module, Debug)]
pub struct Asdf {
    pub decoder: AsdfDecoder,
    codes: Vec<Param<Tensor<1>>>,
    delta: f64,
    code_weight: f64,
}

/// A batch of SDF samples from several instances.
#[derive(Debug, Clone)]
pub struct SdfBatch {
    /// [n, 3]
    pub points: Tensor<2>,
    /// [n]
    pub sdf: Tensor<1>,
    /// [n, num_joints]: each sample's pose.
    pub articulation: Tensor<2>,
    /// Per sample, its instance (an index into the shape codes).
    pub instances: Vec<usize>,
}

impl Asdf {
    pub fn num_instances(&self) -> usize {
        self.codes.len()
    }

    /// Instance `i`'s shape code, [shape_dim].
    pub fn code(&self, i: usize) -> Tensor<1> {
        self.codes[i].val()
    }

    /// The training loss with the config's δ and code weight.
    pub fn training_loss(&self, batch: &SdfBatch) -> Tensor<1> {
        self.loss(batch, self.delta, self.code_weight)
    }

    /// Clamped L1 (DeepSDF's δ = `delta`) plus `code_weight` · the mean squared norm of the batch's codes. Only the
    /// codes of `batch.instances` enter the graph.
    pub fn loss(&self, batch: &SdfBatch, delta: f64, code_weight: f64) -> Tensor<1> {
        let mut used: Vec<usize> = batch.instances.clone();
        used.sort_unstable();
        used.dedup();
        let row_of = |i: usize| used.binary_search(&i).unwrap_or(0) as i64;
        let codes = Tensor::stack::<2>(used.iter().map(|&i| self.codes[i].val()).collect(), 0);
        let rows: Vec<i64> = batch.instances.iter().map(|&i| row_of(i)).collect();
        let n = rows.len();
        let device = batch.points.device();
        let shape = codes.clone().select(
            0,
            Tensor::<1, Int>::from_data(TensorData::new(rows, [n]), &device),
        );
        let pred = self
            .decoder
            .forward(batch.points.clone(), shape, batch.articulation.clone());
        clamped_l1(pred, batch.sdf.clone(), delta)
            + codes.powi_scalar(2).sum_dim(1).mean() * code_weight
    }
}

/// mean |clamp(pred, ±δ) − clamp(target, ±δ)|: only the band near the surface matters.
pub fn clamped_l1(pred: Tensor<1>, target: Tensor<1>, delta: f64) -> Tensor<1> {
    (pred.clamp(-delta, delta) - target.clamp(-delta, delta))
        .abs()
        .mean()
}

/// A-SDF's test-time optimisation.
#[derive(Config, Debug)]
pub struct FitConfig {
    /// Iterations per phase; the learning rate is divided by 10 after each. A-SDF: 800.
    #[config(default = 800)]
    pub iterations: usize,
    #[config(default = 2)]
    pub phases: usize,
    #[config(default = 1e-2)]
    pub learning_rate: f64,
    /// Samples drawn per step. A-SDF: 8,000.
    #[config(default = 8000)]
    pub samples_per_step: usize,
    #[config(default = 0.1)]
    pub delta: f64,
    #[config(default = 1e-4)]
    pub code_weight: f64,
    #[config(default = 0)]
    pub seed: u64,
}

/// The codes being fitted.
#[derive(Module, Debug)]
struct Codes {
    shape: Param<Tensor<1>>,
    articulation: Param<Tensor<1>>,
}

/// Fits a shape code and an articulation code to `points` / `sdf` ([n, 3] / [n], on an autodiff device) with the
/// decoder frozen: Adam, starting at the middle of each joint's `limits`, for `phases` × `iterations` steps of
/// `samples_per_step` random samples. The articulation returned is clamped to `limits`, as the paper did.
/// `on_step` is called once per step (a progress bar). Fails when `limits` does not give one range per joint of
/// the decoder, or there are no samples.
pub fn fit_codes(
    decoder: &AsdfDecoder,
    points: &[[f32; 3]],
    sdf: &[f32],
    limits: &[(f64, f64)],
    config: &FitConfig,
    device: &Device,
    mut on_step: impl FnMut(),
) -> Result<(Vec<f32>, Vec<f64>), String> {
    use rand::{RngExt, SeedableRng};
    if limits.len() != decoder.num_joints {
        return Err(format!(
            "{} joint limits for a decoder of {} joints",
            limits.len(),
            decoder.num_joints
        ));
    }
    if sdf.is_empty() || points.len() != sdf.len() {
        return Err(format!(
            "{} points and {} signed distances: need the same number, at least one",
            points.len(),
            sdf.len()
        ));
    }
    let shape_dim = decoder.shape_dim;
    let middle: Vec<f32> = limits
        .iter()
        .map(|&(lo, hi)| ((lo + hi) / 2.0) as f32)
        .collect();
    let mut codes = Codes {
        shape: Param::from_tensor(Tensor::zeros([shape_dim], device)),
        articulation: Param::from_tensor(Tensor::from_data(
            TensorData::new(middle, [limits.len()]),
            device,
        )),
    };
    let decoder = decoder.clone().no_grad();
    let mut optim = AdamConfig::new().init();
    let mut rng = rand::rngs::StdRng::seed_from_u64(config.seed);
    let n = sdf.len();
    let take = config.samples_per_step.clamp(1, n);
    let joints = limits.len();
    for phase in 0..config.phases {
        let lr = config.learning_rate / 10f64.powi(phase as i32);
        for _ in 0..config.iterations {
            let idx: Vec<usize> = (0..take).map(|_| rng.random_range(0..n)).collect();
            let xs: Vec<f32> = idx.iter().flat_map(|&i| points[i]).collect();
            let ds: Vec<f32> = idx.iter().map(|&i| sdf[i]).collect();
            let x = Tensor::<2>::from_data(TensorData::new(xs, [take, 3]), device);
            let d = Tensor::<1>::from_data(TensorData::new(ds, [take]), device);
            let shape = codes
                .shape
                .val()
                .unsqueeze_dim::<2>(0)
                .expand([take, shape_dim]);
            let art = codes
                .articulation
                .val()
                .unsqueeze_dim::<2>(0)
                .expand([take, joints]);
            let pred = decoder.forward(x, shape, art);
            let loss = clamped_l1(pred, d, config.delta)
                + codes.shape.val().powi_scalar(2).sum() * config.code_weight;
            let grads = GradientsParams::from_grads(loss.backward(), &codes);
            codes = optim.step(lr, codes, grads);
            on_step();
        }
    }
    let shape: Vec<f32> = codes
        .shape
        .val()
        .into_data()
        .try_to_vec_as()
        .unwrap_or_default();
    let articulation: Vec<f32> = codes
        .articulation
        .val()
        .into_data()
        .try_to_vec_as()
        .unwrap_or_default();
    let articulation = articulation
        .iter()
        .zip(limits)
        .map(|(&a, &(lo, hi))| (a as f64).clamp(lo.min(hi), hi.max(lo)))
        .collect();
    Ok((shape, articulation))
}
