//! Clouds grouped once on the host, and batched for the tokenizer with the schedule's temperature and KL weight.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use burn::data::dataloader::batcher::Batcher;
use burn::data::dataset::{Dataset, DatasetError};
use burn::prelude::*;

use super::loader::step_seed;
use crate::cloud::{Grouping, GroupingConfig, knn};
use crate::graph::stable_hash;
use crate::model::dvae::{GroupedClouds, cosine_schedule};

/// One cloud, grouped: FPS and kNN run once per cloud, not once per epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupedCloud {
    /// [N, 3] and [N]: the cloud and its part labels.
    pub points: Vec<[f32; 3]>,
    pub labels: Vec<u32>,
    pub grouping: Grouping,
    /// [G · M · 3]: group points relative to their centres.
    pub neighbourhoods: Vec<f32>,
    /// [G · k]: each centre's k nearest centres (itself first).
    pub centre_knn: Vec<u32>,
}

impl GroupedCloud {
    /// Groups `points`; the FPS start is drawn from `seed`, so it is the same on every run.
    pub fn new(
        points: Vec<[f32; 3]>,
        labels: Vec<u32>,
        config: &GroupingConfig,
        k: usize,
        seed: u64,
    ) -> Self {
        let start = (stable_hash(&[&seed.to_le_bytes()]) % points.len().max(1) as u64) as usize;
        let grouping = Grouping::new(&points, config, start);
        let neighbourhoods = grouping.neighbourhoods(&points);
        let centre_knn = knn(&grouping.centres, &grouping.centres, k);
        Self {
            points,
            labels,
            grouping,
            neighbourhoods,
            centre_knn,
        }
    }

    pub fn num_groups(&self) -> usize {
        self.grouping.num_groups()
    }
}

/// Turns a list of grouped clouds into the tokenizer's tensors.
pub fn grouped_tensors(items: &[GroupedCloud], device: &Device) -> GroupedClouds {
    let g = items.first().map_or(0, |c| c.num_groups());
    let m = items.first().map_or(0, |c| c.grouping.group_size);
    let k = items.first().map_or(0, |c| c.centre_knn.len() / g.max(1));
    let b = items.len();
    let mut hood = Vec::with_capacity(b * g * m * 3);
    let mut centres: Vec<f32> = Vec::with_capacity(b * g * 3);
    let mut neighbours = Vec::with_capacity(b * g * k);
    for (i, c) in items.iter().enumerate() {
        hood.extend_from_slice(&c.neighbourhoods);
        centres.extend(c.grouping.centres.iter().flatten());
        neighbours.extend(c.centre_knn.iter().map(|&j| (i * g + j as usize) as i64));
    }
    GroupedClouds {
        neighbourhoods: Tensor::from_data(TensorData::new(hood, [b * g, m, 3]), device),
        centres: Tensor::from_data(TensorData::new(centres, [b, g, 3]), device),
        centre_knn: Tensor::from_data(TensorData::new(neighbours, [b * g * k]), device),
    }
}

#[derive(Debug, Clone, Default)]
pub struct GroupedDataset {
    pub items: Vec<GroupedCloud>,
}

impl Dataset<GroupedCloud> for GroupedDataset {
    fn get(&self, index: usize) -> Result<GroupedCloud, DatasetError> {
        crate::graph::item_at(&self.items, index)
    }

    fn len(&self) -> usize {
        self.items.len()
    }
}

/// The Gumbel temperature falls from 1 to 0.0625 and the KL weight rises from 0, both on Point-BERT's cosine
/// schedule over all training steps. The step count lives here because a Burn train step sees only its batch.
#[derive(Debug)]
pub struct Schedule {
    pub total_steps: usize,
    pub temperature: (f64, f64),
    pub kl_weight_max: f64,
    step: AtomicUsize,
}

impl Schedule {
    pub fn new(
        total_steps: usize,
        temperature: (f64, f64),
        kl_weight_max: f64,
        start_step: usize,
    ) -> Self {
        Self {
            total_steps: total_steps.max(1),
            temperature,
            kl_weight_max,
            step: AtomicUsize::new(start_step),
        }
    }

    /// (temperature, KL weight) at `step`.
    pub fn at(&self, step: usize) -> (f64, f64) {
        let p = step as f64 / self.total_steps as f64;
        (
            cosine_schedule(self.temperature.0, self.temperature.1, p),
            cosine_schedule(0.0, self.kl_weight_max, p),
        )
    }

    /// The next batch's step, advancing the count.
    pub fn advance(&self) -> usize {
        self.step.fetch_add(1, Ordering::Relaxed)
    }

    /// The values at the end of training, used for validation.
    pub fn end(&self) -> (f64, f64) {
        self.at(self.total_steps)
    }
}

#[derive(Debug, Clone)]
pub struct TokenizerBatch {
    pub input: GroupedClouds,
    pub temperature: f64,
    pub kl_weight: f64,
    pub entropy_weight: Option<f64>,
    /// One-hot samples with straight-through gradients.
    pub hard: bool,
    /// The seed the step's Gumbel noise is drawn from, a function of the run's seed and the step (training
    /// batches only), so that a resumed run draws the noise an uninterrupted one would.
    pub noise_seed: Option<u64>,
}

/// Batches grouped clouds; training batchers advance the schedule, validation ones hold it at its end.
#[derive(Debug, Clone)]
pub struct TokenizerBatcher {
    schedule: Arc<Schedule>,
    /// The run's seed on training batchers, which advance the schedule; `None` on validation ones.
    seed: Option<u64>,
    hard: bool,
    entropy_weight: Option<f64>,
}

impl TokenizerBatcher {
    pub fn train(schedule: Arc<Schedule>, hard: bool, seed: u64) -> Self {
        Self {
            schedule,
            seed: Some(seed),
            hard,
            entropy_weight: None,
        }
    }

    pub fn valid(schedule: Arc<Schedule>) -> Self {
        Self {
            schedule,
            seed: None,
            hard: true,
            entropy_weight: None,
        }
    }

    /// The same batcher, with each group's token entropy weighted by `weight` in the loss.
    pub fn with_entropy_weight(self, weight: Option<f64>) -> Self {
        Self {
            entropy_weight: weight,
            ..self
        }
    }
}

impl Batcher<GroupedCloud, TokenizerBatch> for TokenizerBatcher {
    fn batch(&self, items: Vec<GroupedCloud>, device: &Device) -> TokenizerBatch {
        let step = self.seed.map(|seed| (self.schedule.advance(), seed));
        let (temperature, kl_weight) = match step {
            Some((step, _)) => self.schedule.at(step),
            None => self.schedule.end(),
        };
        TokenizerBatch {
            input: grouped_tensors(&items, device),
            temperature,
            kl_weight,
            entropy_weight: self.entropy_weight,
            hard: self.hard,
            noise_seed: step.map(|(step, seed)| step_seed(seed, step)),
        }
    }
}
