//! Pretraining the tokenizer with Burn's Learner, and measuring it.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use burn::data::dataloader::DataLoaderBuilder;
use burn::optim::AdamConfig;
use burn::prelude::*;
use burn::train::metric::{Adaptor, ItemLazy, LossInput, LossMetric};
use burn::train::{InferenceStep, Learner, SupervisedTraining, TrainOutput, TrainStep};

use super::learner::{latest_checkpoint, on_devices, resume_and_render, trained};
use super::loader::shuffled_loader;
use super::metrics::{CdL1Input, KlInput, ScalarMetric, TokensInput, TokensUsedMetric};
use super::tokens::{
    GroupedCloud, GroupedDataset, Schedule, TokenizerBatch, TokenizerBatcher, grouped_tensors,
};
use crate::atomic::{load_module_checked, save_module_atomic, write_atomic};
use crate::error::Error;
use crate::graph::GraphDataset;
use crate::model::chamfer::chamfer_l1;
use crate::model::dvae::{DiscreteVae, DvaeConfig};

#[derive(Config, Debug)]
pub struct TokenizerTrainingConfig {
    #[config(default = "DvaeConfig::new()")]
    pub model: DvaeConfig,
    #[config(default = "AdamConfig::new()")]
    pub optimizer: AdamConfig,
    #[config(default = 8)]
    pub num_epochs: usize,
    #[config(default = 8)]
    pub batch_size: usize,
    #[config(default = 2e-3)]
    pub learning_rate: f64,
    /// Gumbel temperature, cosine from the first to the second over training (Point-BERT: 1 → 0.0625).
    #[config(default = "(1.0, 0.0625)")]
    pub temperature: (f64, f64),
    /// The KL weight's final value, warmed up from 0 on a cosine (Point-BERT: 0.1).
    #[config(default = 0.1)]
    pub kl_weight: f64,
    /// The weight of each group's token entropy in the loss, which keeps the distributions peaked while the KL
    /// term spreads their mean over the codebook (without it the default used 15 of 256 tokens, with 0.01 177);
    /// `null` is Point-BERT's loss.
    #[config(default = "Some(0.01)")]
    pub entropy_weight: Option<f64>,
    /// Train on hard one-hot samples with straight-through gradients, as inference uses them, instead of
    /// Point-BERT's soft samples.
    #[config(default = false)]
    pub straight_through: bool,
    #[config(default = 0)]
    pub seed: u64,
    /// The devices to train on with Burn's multi-device strategy (data-parallel: each device takes a slice of
    /// every epoch, and their gradients are summed into one optimiser step on the first); `None` or one device
    /// trains where the run's `--device` is. `train --devices` sets it.
    pub devices: Option<Vec<crate::device::DeviceChoice>>,
}

/// One tokenizer step's results, for the loss and the metrics.
pub struct TokenizerStepOutput {
    pub loss: Tensor<1>,
    pub cd_l1: Tensor<1>,
    pub kl: Tensor<1>,
    pub tokens: Tensor<1, Int>,
    pub clouds: usize,
}

impl ItemLazy for TokenizerStepOutput {
    fn sync(self) -> Result<Self, burn::tensor::ExecutionError> {
        self.loss.device().flush()?;
        Ok(Self {
            loss: self.loss.without_autodiff(),
            cd_l1: self.cd_l1.without_autodiff(),
            kl: self.kl.without_autodiff(),
            tokens: self.tokens,
            clouds: self.clouds,
        })
    }
}

impl Adaptor<LossInput> for TokenizerStepOutput {
    fn adapt(&self) -> LossInput {
        LossInput::new(self.loss.clone())
    }
}

impl Adaptor<CdL1Input> for TokenizerStepOutput {
    fn adapt(&self) -> CdL1Input {
        CdL1Input {
            value: self.cd_l1.clone(),
            count: self.clouds,
        }
    }
}

impl Adaptor<KlInput> for TokenizerStepOutput {
    fn adapt(&self) -> KlInput {
        KlInput {
            value: self.kl.clone(),
            count: self.clouds,
        }
    }
}

impl Adaptor<TokensInput> for TokenizerStepOutput {
    fn adapt(&self) -> TokensInput {
        TokensInput {
            tokens: self.tokens.clone(),
        }
    }
}

impl DiscreteVae {
    fn step_output(&self, batch: &TokenizerBatch, train: bool) -> TokenizerStepOutput {
        if let Some(seed) = batch.noise_seed {
            batch.input.neighbourhoods.device().seed(seed);
        }
        let output = if train {
            self.forward(&batch.input, batch.temperature, batch.hard)
        } else {
            self.reconstruct(&batch.input)
        };
        let loss = self.loss(&batch.input, &output, batch.kl_weight, batch.entropy_weight);
        let [b, g, _] = output.logits.dims();
        TokenizerStepOutput {
            loss: loss.total,
            cd_l1: loss.cd_l1_fine,
            kl: loss.kl,
            tokens: output.logits.detach().argmax(2).reshape([b * g]),
            clouds: b,
        }
    }
}

impl TrainStep for DiscreteVae {
    type Input = TokenizerBatch;
    type Output = TokenizerStepOutput;

    fn step(&self, batch: TokenizerBatch) -> TrainOutput<TokenizerStepOutput> {
        let output = self.step_output(&batch, true);
        TrainOutput::new(self, output.loss.backward(), output)
    }
}

impl InferenceStep for DiscreteVae {
    type Input = TokenizerBatch;
    type Output = TokenizerStepOutput;

    fn step(&self, batch: TokenizerBatch) -> TokenizerStepOutput {
        self.step_output(&batch, false)
    }
}

/// What pretraining measured on the validation clouds; written as `metrics.json` in the tokenizer folder.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TokenizerReport {
    /// Chamfer-L1 of the fine reconstruction with hard tokens, in units of 10⁻³.
    pub cd_l1: f64,
    /// The same for a decoder that puts every point of a group at its centre, in units of 10⁻³.
    pub cd_l1_centroid: f64,
    /// The same for the M/4 coarse points, which the fine ones fold out of: where the two are close, the
    /// decoder knows little of the groups' shapes and the folding cannot help. Absent in older reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cd_l1_coarse: Option<f64>,
    /// The Chamfer floor of the validation objects (10⁻³): a second, independent capture of the same surfaces
    /// scored against the first's groups, as `dataset chamfer-floor` computes it. What a decoder that knew each
    /// surface exactly would score, so `cd_l1` is measured against it. Absent in older reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cd_l1_floor: Option<f64>,
    pub kl: f64,
    /// Distinct tokens chosen over the validation clouds, of `num_tokens`.
    pub tokens_used: usize,
    pub num_tokens: usize,
    pub train_clouds: usize,
    pub valid_clouds: usize,
    pub epochs: usize,
    pub wall_time_s: f64,
}

pub const TOKENIZER_FILE: &str = "tokenizer.bpk";
pub const REPORT_FILE: &str = "metrics.json";

/// Groups every sample's cloud once.
pub fn group_dataset(data: &GraphDataset, model: &DvaeConfig, seed: u64) -> GroupedDataset {
    let items = data
        .samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            GroupedCloud::new(
                s.points.clone(),
                s.labels.clone(),
                &model.grouping,
                model.neighbours(),
                seed ^ i as u64,
            )
        })
        .collect();
    GroupedDataset { items }
}

/// Loads a tokenizer written by [`pretrain_tokenizer`]; a file from another config is an error naming it.
pub fn load_tokenizer(
    path: &Path,
    config: &DvaeConfig,
    device: &Device,
) -> crate::Result<DiscreteVae> {
    load_module_checked(config.init(device), path, "tokenizer")
}

/// Pretrains the tokenizer in `dir` (its own run folder: `config.json`, Learner checkpoints and logs,
/// `tokenizer.bpk`, `metrics.json`). With `resume`, training continues from the last checkpoint.
pub fn pretrain_tokenizer(
    dir: &Path,
    train: &GroupedDataset,
    valid: &GroupedDataset,
    config: &TokenizerTrainingConfig,
    device: &Device,
    resume: bool,
) -> crate::Result<(DiscreteVae, TokenizerReport)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    if train.items.is_empty() || valid.items.is_empty() {
        return Err(Error::Invalid {
            path: dir.to_path_buf(),
            problem: format!(
                "the tokenizer needs training and validation clouds (got {} and {})",
                train.items.len(),
                valid.items.len()
            ),
        });
    }
    let config_path = dir.join("config.json");
    write_atomic(&config_path, config.to_string().as_bytes())?;
    let start = Instant::now();

    let steps_per_epoch = train.items.len().div_ceil(config.batch_size);
    let checkpoint = if resume { latest_checkpoint(dir) } else { None };
    let done_steps = checkpoint.unwrap_or(0) * steps_per_epoch;
    let schedule = Arc::new(Schedule::new(
        steps_per_epoch * config.num_epochs,
        config.temperature,
        config.kl_weight,
        done_steps,
    ));
    device.seed(config.seed);
    let loader_train = shuffled_loader(
        TokenizerBatcher::train(schedule.clone(), config.straight_through, config.seed)
            .with_entropy_weight(config.entropy_weight),
        config.batch_size,
        config.seed,
        checkpoint.unwrap_or(0),
        train.clone(),
    );
    let loader_valid = DataLoaderBuilder::new(
        TokenizerBatcher::valid(schedule).with_entropy_weight(config.entropy_weight),
    )
    .batch_size(config.batch_size)
    .num_workers(1)
    .build(valid.clone());

    let training = SupervisedTraining::new(dir, loader_train, loader_valid)
        .metrics((
            LossMetric::new(),
            ScalarMetric::<CdL1Input>::new("CD-L1 (1e-3)", 1e3, false),
            ScalarMetric::<KlInput>::new("KL", 1.0, false),
        ))
        .metric_valid_numeric(TokensUsedMetric::default())
        .num_epochs(config.num_epochs)
        .summary();
    let training = on_devices(
        resume_and_render(training, dir, checkpoint)?,
        config.devices.as_deref(),
    );
    let model = config.model.init(&device.clone().autodiff());
    let result = training.launch(Learner::new(
        model,
        crate::ops::adam_optimizer(&config.optimizer),
        config.learning_rate,
    ));

    let path = dir.join(TOKENIZER_FILE);
    save_module_atomic(trained(result, dir)?, &path)?;

    let model = load_tokenizer(&path, &config.model, device)?;
    let mut report = evaluate_tokenizer(&model, valid, config.batch_size, device);
    report.train_clouds = train.items.len();
    report.epochs = config.num_epochs;
    report.wall_time_s = start.elapsed().as_secs_f64();
    let json = serde_json::to_string_pretty(&report).unwrap_or_default();
    write_atomic(&dir.join(REPORT_FILE), json.as_bytes())?;
    Ok((model, report))
}

/// Chamfer-L1 with hard tokens, the centroid baseline, KL and tokens used, over `data`.
pub fn evaluate_tokenizer(
    model: &DiscreteVae,
    data: &GroupedDataset,
    batch_size: usize,
    device: &Device,
) -> TokenizerReport {
    let (mut cd, mut coarse, mut centroid, mut kl, mut n) = (0.0, 0.0, 0.0, 0.0, 0usize);
    let mut used = std::collections::HashSet::new();
    for chunk in data.items.chunks(batch_size.max(1)) {
        let input = grouped_tensors(chunk, device);
        let output = model.reconstruct(&input);
        let loss = model.loss(&input, &output, 0.0, None);
        let [rows, _, _] = input.neighbourhoods.dims();
        let centres = Tensor::<3>::zeros([rows, 1, 3], device);
        let base = chamfer_l1(centres, input.neighbourhoods.clone()).mean();
        let b = chunk.len() as f64;
        cd += loss.cd_l1_fine.into_scalar::<f64>() * b;
        coarse += loss.cd_l1_coarse.into_scalar::<f64>() * b;
        kl += loss.kl.into_scalar::<f64>() * b;
        centroid += base.into_scalar::<f64>() * b;
        n += chunk.len();
        let tokens: Vec<i64> = output
            .logits
            .argmax(2)
            .into_data()
            .try_to_vec_as()
            .unwrap_or_default();
        used.extend(tokens);
    }
    let n = n.max(1) as f64;
    TokenizerReport {
        cd_l1: cd / n * 1e3,
        cd_l1_centroid: centroid / n * 1e3,
        cd_l1_coarse: Some(coarse / n * 1e3),
        cd_l1_floor: None,
        kl: kl / n,
        tokens_used: used.len(),
        num_tokens: model.num_tokens(),
        train_clouds: 0,
        valid_clouds: data.items.len(),
        epochs: 0,
        wall_time_s: 0.0,
    }
}

/// `<run>/tokenizer`.
pub fn tokenizer_dir(run: &Path) -> PathBuf {
    run.join("tokenizer")
}
