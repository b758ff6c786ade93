//! Training the A-SDF baseline with Burn's Learner: SDF samples of every training instance's poses, computed once
//! and cached, and per step a random subset of each pose's samples.
//!
//! The articulation code is each movable joint's state scaled into its range, θ' = (q − lower) / (upper − lower),
//! the same quantity the GNN predicts, so that both methods' errors convert to degrees or cm the same way.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use burn::data::dataloader::DataLoaderBuilder;
use burn::data::dataloader::batcher::Batcher;
use burn::data::dataset::{Dataset, DatasetError};
use burn::optim::AdamConfig;
use burn::prelude::*;
use burn::train::metric::{Adaptor, ItemLazy, LossInput, LossMetric};
use burn::train::{InferenceStep, Learner, SupervisedTraining, TrainOutput, TrainStep};
use rand::{RngExt, SeedableRng};

use super::learner::{latest_checkpoint, resume_and_render, trained};
use super::loader::shuffled_loader;
use crate::atomic::{save_module_atomic, write_atomic};
use crate::cloud::{SurfaceModel, sample_state};
use crate::error::Error;
use crate::graph::{pose_rng, stable_hash};
use crate::model::asdf::{Asdf, AsdfConfig, SdfBatch};
use crate::sdf::{PosedMesh, SdfSamples, SdfSamplesConfig};

#[derive(Config, Debug)]
pub struct AsdfTrainingConfig {
    #[config(default = "AsdfConfig::new()")]
    pub model: AsdfConfig,
    #[config(default = "SdfSamplesConfig::new()")]
    pub samples: SdfSamplesConfig,
    #[config(default = 8)]
    pub poses_per_instance: usize,
    #[config(default = 20)]
    pub num_epochs: usize,
    /// Poses per step.
    #[config(default = 8)]
    pub batch_size: usize,
    /// Samples drawn from each pose per step.
    #[config(default = 2048)]
    pub samples_per_pose: usize,
    #[config(default = "AdamConfig::new()")]
    pub optimizer: AdamConfig,
    #[config(default = 5e-4)]
    pub learning_rate: f64,
    #[config(default = 0)]
    pub seed: u64,
}

impl AsdfTrainingConfig {
    /// The config as trained and saved: the model's instance and joint counts set from the data.
    pub fn for_data(&self, num_instances: usize, num_joints: usize) -> Self {
        Self {
            model: self
                .model
                .clone()
                .with_num_instances(num_instances)
                .with_num_joints(num_joints),
            ..self.clone()
        }
    }
}

/// Each movable joint's state scaled into its range; `None` when a movable joint has no finite range (a
/// continuous joint), which A-SDF's fixed-length code cannot hold.
pub fn articulation_code(model: &SurfaceModel, q: &[f64]) -> Option<Vec<f32>> {
    model
        .object
        .joints()
        .iter()
        .zip(q)
        .filter(|(j, _)| j.kind.is_movable())
        .map(|(j, &q)| Some(j.finite_range()?.fraction(q) as f32))
        .collect()
}

/// One pose of one training instance.
#[derive(Debug, Clone)]
pub struct AsdfItem {
    pub instance: usize,
    pub articulation: Vec<f32>,
    pub samples: Arc<SdfSamples>,
}

#[derive(Debug, Clone, Default)]
pub struct AsdfDataset {
    pub items: Vec<AsdfItem>,
}

impl Dataset<AsdfItem> for AsdfDataset {
    fn get(&self, index: usize) -> Result<AsdfItem, DatasetError> {
        crate::graph::item_at(&self.items, index)
    }

    fn len(&self) -> usize {
        self.items.len()
    }
}

impl AsdfDataset {
    /// `poses` joint states of every instance (instance i is `models[i]`), with their SDF samples, cached in
    /// `cache` as `<object>-<pose>.sdf`. Every instance must have the same number of movable joints, each with a
    /// finite range; an instance that does not is an error naming it. `pose_offset` keeps validation poses apart
    /// from training ones. Poses are sampled on every core, each from its own `pose_rng`.
    pub fn build(
        models: &[SurfaceModel],
        poses: usize,
        pose_offset: usize,
        config: &SdfSamplesConfig,
        cache: &Path,
        seed: u64,
    ) -> crate::Result<Self> {
        std::fs::create_dir_all(cache).map_err(|e| Error::io(cache, e))?;
        let jobs: Vec<(usize, usize)> = (0..models.len())
            .flat_map(|m| (pose_offset..pose_offset + poses).map(move |p| (m, p)))
            .collect();
        let progress = crate::progress::bar(jobs.len() as u64, "SDF samples");
        let one = |&(instance, pose): &(usize, usize)| -> crate::Result<AsdfItem> {
            let model = &models[instance];
            let id = model.object.id();
            let mut rng = pose_rng(seed, id, pose);
            let q = sample_state(&model.object, &mut rng);
            let articulation = articulation_code(model, &q).ok_or_else(|| Error::Invalid {
                path: model.object.source().to_path_buf(),
                problem:
                    "a movable joint has no finite range, which an articulation code cannot hold"
                        .into(),
            })?;
            let path = cache.join(format!("{id}-{pose}.sdf"));
            let samples = SdfSamples::cached(&path, || {
                PosedMesh::new(model, &q).samples(config, &mut rng)
            })?;
            progress.inc(1);
            Ok(AsdfItem {
                instance,
                articulation,
                samples: Arc::new(samples),
            })
        };
        let items = crate::parallel::try_map(&jobs, one)?;
        if let Some(first) = items.first() {
            let joints = first.articulation.len();
            if let Some(other) = items.iter().find(|i| i.articulation.len() != joints) {
                return Err(Error::Invalid {
                    path: models[other.instance].object.source().to_path_buf(),
                    problem: format!(
                        "{} movable joints where the group's other objects have {joints}",
                        other.articulation.len()
                    ),
                });
            }
        }
        progress.finish_and_clear();
        Ok(Self { items })
    }

    /// Movable joints per object (0 for an empty dataset).
    pub fn num_joints(&self) -> usize {
        self.items.first().map_or(0, |i| i.articulation.len())
    }
}

/// Draws `samples_per_pose` random samples of each pose; a counter varies the draw from batch to batch.
#[derive(Debug, Clone)]
pub struct AsdfBatcher {
    samples_per_pose: usize,
    seed: u64,
    draws: Arc<AtomicU64>,
}

impl AsdfBatcher {
    pub fn new(samples_per_pose: usize, seed: u64) -> Self {
        Self {
            samples_per_pose,
            seed,
            draws: Arc::new(AtomicU64::new(0)),
        }
    }

    /// The same batcher after `draws` batches, where a resumed run's next batch is drawn.
    pub fn after(self, draws: usize) -> Self {
        self.draws.store(draws as u64, Ordering::Relaxed);
        self
    }
}

impl Batcher<AsdfItem, SdfBatch> for AsdfBatcher {
    fn batch(&self, items: Vec<AsdfItem>, device: &Device) -> SdfBatch {
        let draw = self.draws.fetch_add(1, Ordering::Relaxed);
        let mut rng = rand::rngs::StdRng::seed_from_u64(stable_hash(&[
            &self.seed.to_le_bytes(),
            &draw.to_le_bytes(),
        ]));
        let joints = items.first().map_or(0, |i| i.articulation.len());
        let (mut xs, mut ds, mut arts, mut instances): (Vec<f32>, Vec<f32>, Vec<f32>, Vec<usize>) =
            (vec![], vec![], vec![], vec![]);
        for item in &items {
            let n = item.samples.sdf.len();
            if n == 0 {
                continue;
            }
            for _ in 0..self.samples_per_pose {
                let s = rng.random_range(0..n);
                xs.extend(item.samples.points[s]);
                ds.push(item.samples.sdf[s]);
                arts.extend(&item.articulation);
                instances.push(item.instance);
            }
        }
        let n = ds.len();
        SdfBatch {
            points: Tensor::from_data(TensorData::new(xs, [n, 3]), device),
            sdf: Tensor::from_data(TensorData::new(ds, [n]), device),
            articulation: Tensor::from_data(TensorData::new(arts, [n, joints]), device),
            instances,
        }
    }
}

/// One step's loss, for the Learner's loss metric.
pub struct AsdfStepOutput {
    pub loss: Tensor<1>,
}

impl ItemLazy for AsdfStepOutput {
    fn sync(self) -> Result<Self, burn::tensor::ExecutionError> {
        self.loss.device().flush()?;
        Ok(Self {
            loss: self.loss.without_autodiff(),
        })
    }
}

impl Adaptor<LossInput> for AsdfStepOutput {
    fn adapt(&self) -> LossInput {
        LossInput::new(self.loss.clone())
    }
}

impl TrainStep for Asdf {
    type Input = SdfBatch;
    type Output = AsdfStepOutput;

    fn step(&self, batch: SdfBatch) -> TrainOutput<AsdfStepOutput> {
        let loss = self.training_loss(&batch);
        TrainOutput::new(self, loss.backward(), AsdfStepOutput { loss })
    }
}

impl InferenceStep for Asdf {
    type Input = SdfBatch;
    type Output = AsdfStepOutput;

    fn step(&self, batch: SdfBatch) -> AsdfStepOutput {
        AsdfStepOutput {
            loss: self.training_loss(&batch),
        }
    }
}

pub const ASDF_FILE: &str = "asdf.bpk";

/// Trains A-SDF in `dir` (`config.json`, the Learner's checkpoints and logs, `asdf.bpk`). `valid` holds other
/// poses of the same instances: their shape codes are the ones being learned. With `resume`, training continues
/// from the last checkpoint.
pub fn train_asdf(
    dir: &Path,
    train: &AsdfDataset,
    valid: &AsdfDataset,
    num_instances: usize,
    config: &AsdfTrainingConfig,
    device: &Device,
    resume: bool,
) -> crate::Result<Asdf> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    if train.items.is_empty() || valid.items.is_empty() {
        return Err(Error::Invalid {
            path: dir.to_path_buf(),
            problem: format!(
                "A-SDF needs training and validation poses (got {} and {})",
                train.items.len(),
                valid.items.len()
            ),
        });
    }
    let config = config.for_data(num_instances, train.num_joints());
    write_atomic(&dir.join("config.json"), config.to_string().as_bytes())?;
    device.seed(config.seed);
    let checkpoint = if resume { latest_checkpoint(dir) } else { None };
    let done = checkpoint.unwrap_or(0);
    let steps = |data: &AsdfDataset| data.items.len().div_ceil(config.batch_size.max(1));
    let loader_train = shuffled_loader(
        AsdfBatcher::new(config.samples_per_pose, config.seed).after(done * steps(train)),
        config.batch_size,
        config.seed,
        done,
        train.clone(),
    );
    let loader_valid = DataLoaderBuilder::new(
        AsdfBatcher::new(config.samples_per_pose, config.seed + 1).after(done * steps(valid)),
    )
    .batch_size(config.batch_size)
    .num_workers(1)
    .build(valid.clone());
    let training = SupervisedTraining::new(dir, loader_train, loader_valid)
        .metrics((LossMetric::new(),))
        .num_epochs(config.num_epochs)
        .summary();
    let training = resume_and_render(training, dir, checkpoint)?;
    let model = config.model.init(&device.clone().autodiff());
    let result = training.launch(Learner::new(
        model,
        crate::ops::adam_optimizer(&config.optimizer),
        config.learning_rate,
    ));
    let model = trained(result, dir)?;
    save_module_atomic(model.clone(), &dir.join(ASDF_FILE))?;
    Ok(model)
}
