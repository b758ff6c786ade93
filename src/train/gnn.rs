//! Training the message-passing network on cached part embeddings with Burn's Learner, and its test metrics.

use std::path::Path;
use std::sync::Arc;

use burn::data::dataloader::DataLoaderBuilder;
use burn::data::dataloader::batcher::Batcher;
use burn::data::dataset::{Dataset, DatasetError};
use burn::optim::AdamConfig;
use burn::optim::lr_scheduler::cosine::CosineAnnealingLrSchedulerConfig;
use burn::optim::lr_scheduler::module_lr_scheduler::ModuleLrScheduler;
use burn::prelude::*;
use burn::train::metric::{Adaptor, ItemLazy, LossInput, LossMetric};
use burn::train::{InferenceStep, Learner, SupervisedTraining, TrainOutput, TrainStep};

use super::embeddings::PartEmbeddings;
use super::learner::{latest_checkpoint, on_devices, resume_and_render, steps_per_epoch, trained};
use super::loader::shuffled_loader;
use super::metrics::{ScalarInput, ScalarMetric, scalar_input};
use crate::atomic::{load_module_checked, save_module_atomic, write_atomic};
use crate::cloud::{
    PAIR_GEOMETRY_DIM, PART_DIRECTION_DIM, PART_GEOMETRY_DIM, pair_geometry_with,
    part_direction_features, part_geometry,
};
use crate::error::Error;
use crate::eval::batch_metrics::{BatchFigures, batch_figures};
use crate::eval::metrics::{
    DecompositionMetrics, MetricsAccumulator, ObjectPrediction, snap_hinge_pivots, snap_joint_axes,
};
use crate::eval::turns::average_turned;
use crate::graph::{GraphBatch, GraphBatcher, GraphDataset, GraphSample, NameTable};
use crate::model::edge_update::JOINT_VECTOR_DIM;
use crate::model::joint_axis::JOINT_AXIS_DIM;
use crate::model::loss::{
    AxisTargets, DecompositionLoss, LossTargets, LossWeights, NAME_TEMPERATURE, NameTargets,
    decomposition_loss,
};
use crate::model::mpnn::{Mpnn, MpnnConfig, mean_output};

#[derive(Config, Debug)]
pub struct GnnTrainingConfig {
    #[config(default = "MpnnConfig::new()")]
    pub model: MpnnConfig,
    #[config(default = "AdamConfig::new()")]
    pub optimizer: AdamConfig,
    #[config(default = "LossWeights::new()")]
    pub weights: LossWeights,
    #[config(default = 60)]
    pub num_epochs: usize,
    #[config(default = 32)]
    pub batch_size: usize,
    #[config(default = 1e-3)]
    pub learning_rate: f64,
    /// Anneal the learning rate to zero along a cosine over the whole run, rather than hold it: the last
    /// epochs then settle instead of jumping between minima.
    #[config(default = true)]
    pub cosine_decay: bool,
    #[config(default = 0)]
    pub seed: u64,
    /// The devices to train on with Burn's multi-device strategy (data-parallel: each device takes a slice of
    /// every epoch, and their gradients are summed into one optimiser step on the first); `None` or one device
    /// trains where the run's `--device` is. `train --devices` sets it.
    pub devices: Option<Vec<crate::device::DeviceChoice>>,
}

/// Which geometric inputs a model takes beside ψ, read from its config.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Features {
    /// The part geometry after ψ in every node's features.
    pub part: bool,
    /// The parts' principal directions after the part geometry ([`crate::cloud::part_direction_features`]).
    pub directions: bool,
    /// The pair geometry g_ij in every edge update.
    pub pairs: bool,
}

impl Features {
    /// From `gnn.model.geometry_dim` (0, the part geometry's size, or that with the principal directions) and
    /// `gnn.model.pair_geometry_dim` (0 or its one size).
    pub fn of(model: &MpnnConfig) -> std::result::Result<Self, String> {
        let with_directions = PART_GEOMETRY_DIM + PART_DIRECTION_DIM;
        if model.geometry_dim == with_directions {
            return Ok(Self {
                directions: true,
                ..Self::of(&MpnnConfig {
                    geometry_dim: PART_GEOMETRY_DIM,
                    ..model.clone()
                })?
            });
        }
        let flag = |name: &str, value: usize, size: usize| match value {
            0 => Ok(false),
            v if v == size => Ok(true),
            other => Err(format!(
                "gnn.model.{name} is {other}; it must be 0 or {size}"
            )),
        };
        Ok(Self {
            part: flag("geometry_dim", model.geometry_dim, PART_GEOMETRY_DIM).map_err(|e| {
                format!("{e} (or {with_directions}, with the principal directions)")
            })?,
            directions: false,
            pairs: flag(
                "pair_geometry_dim",
                model.pair_geometry_dim,
                PAIR_GEOMETRY_DIM,
            )?,
        })
    }
}

/// A graph sample with its model inputs.
#[derive(Debug, Clone)]
pub struct PartSample {
    pub sample: GraphSample,
    /// [num_nodes, dim]: ψ, then the part geometry when the model takes it.
    pub psi: Vec<f32>,
    /// [num_edges, PAIR_GEOMETRY_DIM] in the sample's pair order, or empty when the model takes none.
    pub pairs: Vec<f32>,
}

impl PartSample {
    /// The inputs `features` asks for, from a sample and its cached ψ.
    pub fn new(sample: GraphSample, psi: &[f32], features: Features) -> Self {
        let (psi, pairs) = cloud_features(
            &sample.points,
            &sample.labels,
            sample.num_nodes,
            psi,
            features,
        );
        Self { sample, psi, pairs }
    }
}

/// Node features and pair geometry of a cloud (unit sphere, labels in 0..num_nodes) with ψ ([num_nodes, dim]).
pub fn cloud_features(
    points: &[[f32; 3]],
    labels: &[u32],
    num_nodes: usize,
    psi: &[f32],
    features: Features,
) -> (Vec<f32>, Vec<f32>) {
    if !features.part && !features.pairs {
        return (psi.to_vec(), Vec::new());
    }
    // One part geometry serves both: the node features and the pairs' centroid offsets.
    let geo = part_geometry(points, labels, num_nodes);
    let pairs = if features.pairs {
        pair_geometry_with(points, labels, &geo)
    } else {
        Vec::new()
    };
    if !features.part {
        return (psi.to_vec(), pairs);
    }
    let dim = psi.len() / num_nodes.max(1);
    let directions = if features.directions {
        part_direction_features(points, labels, num_nodes)
    } else {
        Vec::new()
    };
    let width = directions.len() / num_nodes.max(1);
    let nodes = (0..num_nodes)
        .flat_map(|k| {
            psi[k * dim..(k + 1) * dim]
                .iter()
                .chain(&geo[k * PART_GEOMETRY_DIM..(k + 1) * PART_GEOMETRY_DIM])
                .chain(&directions[k * width..(k + 1) * width])
                .copied()
        })
        .collect();
    (nodes, pairs)
}

#[derive(Debug, Clone, Default)]
pub struct PartDataset {
    pub items: Vec<PartSample>,
}

impl PartDataset {
    pub fn new(data: &GraphDataset, psi: &PartEmbeddings, features: Features) -> Self {
        let items = data
            .samples
            .iter()
            .enumerate()
            .map(|(i, s)| PartSample::new(s.clone(), psi.sample(i), features))
            .collect();
        Self { items }
    }
}

impl Dataset<PartSample> for PartDataset {
    fn get(&self, index: usize) -> Result<PartSample, DatasetError> {
        crate::graph::item_at(&self.items, index)
    }
    fn len(&self) -> usize {
        self.items.len()
    }
}

#[derive(Debug, Clone)]
pub struct DecomposerBatch {
    pub graph: GraphBatch,
    /// [num_nodes, dim].
    pub psi: Tensor<2>,
    /// [num_edges, PAIR_GEOMETRY_DIM], when the samples carry it.
    pub pairs: Option<Tensor<2>>,
}

#[derive(Debug, Clone)]
pub struct DecomposerBatcher {
    graphs: GraphBatcher,
    dim: usize,
}

impl DecomposerBatcher {
    pub fn new(table: Arc<NameTable>, dim: usize) -> Self {
        Self {
            graphs: GraphBatcher::new(table),
            dim,
        }
    }
}

impl Batcher<PartSample, DecomposerBatch> for DecomposerBatcher {
    fn batch(&self, items: Vec<PartSample>, device: &Device) -> DecomposerBatch {
        let nodes: usize = items.iter().map(|i| i.sample.num_nodes).sum();
        let psi: Vec<f32> = items.iter().flat_map(|i| i.psi.iter().copied()).collect();
        let pairs: Vec<f32> = items.iter().flat_map(|i| i.pairs.iter().copied()).collect();
        let graph = self
            .graphs
            .batch(items.into_iter().map(|i| i.sample).collect(), device);
        let edges = graph.edge_index.dims()[1];
        let pairs = (!pairs.is_empty())
            .then(|| Tensor::from_data(TensorData::new(pairs, [edges, PAIR_GEOMETRY_DIM]), device));
        DecomposerBatch {
            graph,
            psi: Tensor::from_data(TensorData::new(psi, [nodes, self.dim]), device),
            pairs,
        }
    }
}

scalar_input!(
    /// L_lang of a batch.
    LangLoss
);
scalar_input!(
    /// lang acc of a batch, over its parts.
    LangAcc
);
scalar_input!(
    /// conf acc of a batch, over its pairs.
    ConfAcc
);
scalar_input!(
    /// type acc of a batch, over its typed joints.
    TypeAcc
);
scalar_input!(
    /// rev err (°) of a batch, over its revolute joints with a range.
    RevErr
);
scalar_input!(
    /// pris err (cm) of a batch, over its prismatic joints with a range.
    PrisErr
);
scalar_input!(
    /// L_conf of a batch.
    ConfLoss
);
scalar_input!(
    /// L_type of a batch.
    TypeLoss
);
scalar_input!(
    /// L_state of a batch.
    StateLoss
);
scalar_input!(
    /// The joint axis head's 1 − |cos| of a batch (0 without the head).
    AxisLoss
);
scalar_input!(
    /// The joint axis head's pivot-to-axis distance of a batch, in cloud units (0 without the head).
    PivotLoss
);
scalar_input!(
    /// The name term of a batch (0 when it is left out).
    NamesLoss
);

pub struct GnnStepOutput {
    pub loss: Tensor<1>,
    pub lang: Tensor<1>,
    pub conf: Tensor<1>,
    pub joint_type: Tensor<1>,
    pub state: Tensor<1>,
    pub axis: Tensor<1>,
    pub pivot: Tensor<1>,
    pub names: Tensor<1>,
    pub graphs: usize,
    pub figures: BatchFigures,
}

impl ItemLazy for GnnStepOutput {
    fn sync(self) -> Result<Self, burn::tensor::ExecutionError> {
        self.loss.device().flush()?;
        Ok(Self {
            loss: self.loss.without_autodiff(),
            lang: self.lang.without_autodiff(),
            conf: self.conf.without_autodiff(),
            joint_type: self.joint_type.without_autodiff(),
            state: self.state.without_autodiff(),
            axis: self.axis.without_autodiff(),
            pivot: self.pivot.without_autodiff(),
            names: self.names.without_autodiff(),
            graphs: self.graphs,
            figures: BatchFigures {
                lang_acc: plain(self.figures.lang_acc),
                conf_acc: plain(self.figures.conf_acc),
                type_acc: plain(self.figures.type_acc),
                rev_err_deg: plain(self.figures.rev_err_deg),
                pris_err_cm: plain(self.figures.pris_err_cm),
            },
        })
    }
}

impl Adaptor<LossInput> for GnnStepOutput {
    fn adapt(&self) -> LossInput {
        LossInput::new(self.loss.clone())
    }
}

macro_rules! adapt_term {
    ($ty:ident, $field:ident) => {
        impl Adaptor<$ty> for GnnStepOutput {
            fn adapt(&self) -> $ty {
                $ty {
                    value: self.$field.clone(),
                    count: self.graphs,
                }
            }
        }
    };
}
fn plain((value, count): (Tensor<1>, usize)) -> (Tensor<1>, usize) {
    (value.without_autodiff(), count)
}

macro_rules! adapt_figure {
    ($ty:ident, $field:ident) => {
        impl Adaptor<$ty> for GnnStepOutput {
            fn adapt(&self) -> $ty {
                $ty {
                    value: self.figures.$field.0.clone(),
                    count: self.figures.$field.1,
                }
            }
        }
    };
}
adapt_figure!(LangAcc, lang_acc);
adapt_figure!(ConfAcc, conf_acc);
adapt_figure!(TypeAcc, type_acc);
adapt_figure!(RevErr, rev_err_deg);
adapt_figure!(PrisErr, pris_err_cm);
adapt_term!(LangLoss, lang);
adapt_term!(ConfLoss, conf);
adapt_term!(TypeLoss, joint_type);
adapt_term!(StateLoss, state);
adapt_term!(AxisLoss, axis);
adapt_term!(PivotLoss, pivot);
adapt_term!(NamesLoss, names);

/// The loss's targets from a batch.
pub fn loss_targets(batch: &GraphBatch) -> LossTargets {
    LossTargets {
        lang: batch.lang_target.clone(),
        conf: batch.conf_target.clone(),
        joint_type: batch.type_target.clone(),
        type_mask: batch.type_mask.clone(),
        state: batch.state_target.clone(),
        state_mask: batch.state_mask.clone(),
        joint_axis: Some(AxisTargets {
            axis: batch.axis_target.clone(),
            pivot: batch.pivot_target.clone(),
            pivot_mask: batch.pivot_mask.clone(),
            span: batch.span_target.clone(),
        }),
        names: Some(NameTargets {
            graph: batch.batch.clone(),
            name: batch.name_index.clone(),
        }),
    }
}

/// The loss weights travel with the model so that a train step, which sees only its batch, can read them.
#[derive(Module, Debug)]
pub struct GnnModel {
    pub mpnn: Mpnn,
    weights: [f64; 4],
    /// The axis, pivot and span weights; skipped, so records written before the head still load.
    #[module(skip)]
    axis_weights: [f64; 3],
    /// The name term's weight (0: left out) and temperature.
    #[module(skip)]
    name_weights: [f64; 2],
}

impl GnnModel {
    pub fn new(mpnn: Mpnn, weights: &LossWeights) -> Self {
        Self {
            mpnn,
            weights: [
                weights.lang,
                weights.conf,
                weights.joint_type,
                weights.state,
            ],
            axis_weights: weights.axis_terms(),
            name_weights: [
                weights.names.unwrap_or(0.0),
                weights.name_temperature.unwrap_or(NAME_TEMPERATURE),
            ],
        }
    }

    fn step_output(&self, batch: &DecomposerBatch) -> GnnStepOutput {
        // Each member of an ensemble is trained on its own answer; the figures are the ensemble's.
        let outputs = self.mpnn.forward_members(
            batch.psi.clone(),
            batch.graph.edge_index.clone(),
            batch.pairs.clone(),
        );
        let [lang, conf, joint_type, state] = self.weights;
        let [axis, pivot, span] = self.axis_weights;
        let [names, name_temperature] = self.name_weights;
        let weights = LossWeights::new()
            .with_lang(lang)
            .with_conf(conf)
            .with_joint_type(joint_type)
            .with_state(state)
            .with_axis(Some(axis))
            .with_pivot(Some(pivot))
            .with_span(Some(span))
            .with_names(Some(names))
            .with_name_temperature(Some(name_temperature));
        let targets = loss_targets(&batch.graph);
        let loss = DecompositionLoss::mean(
            outputs
                .iter()
                .map(|out| {
                    decomposition_loss(
                        out.lang.clone(),
                        out.chi.clone(),
                        out.joint_axis.clone(),
                        &targets,
                        &weights,
                    )
                })
                .collect(),
        );
        let out = mean_output(outputs);
        let figures = batch_figures(out.lang, out.chi, &batch.graph);
        GnnStepOutput {
            loss: loss.total,
            lang: loss.lang,
            conf: loss.conf,
            joint_type: loss.joint_type,
            state: loss.state,
            axis: loss.axis,
            pivot: loss.pivot,
            names: loss.names,
            graphs: batch.graph.num_graphs,
            figures,
        }
    }
}

impl TrainStep for GnnModel {
    type Input = DecomposerBatch;
    type Output = GnnStepOutput;
    fn step(&self, batch: DecomposerBatch) -> TrainOutput<GnnStepOutput> {
        let output = self.step_output(&batch);
        TrainOutput::new(self, output.loss.backward(), output)
    }
}

impl InferenceStep for GnnModel {
    type Input = DecomposerBatch;
    type Output = GnnStepOutput;
    fn step(&self, batch: DecomposerBatch) -> GnnStepOutput {
        self.step_output(&batch)
    }
}

pub const GNN_FILE: &str = "gnn.bpk";

/// Trains in `dir` (config, Learner checkpoints and logs, `gnn.bpk`); `resume` continues from the last epoch.
pub fn train_gnn(
    dir: &Path,
    train: &PartDataset,
    valid: &PartDataset,
    table: Arc<NameTable>,
    config: &GnnTrainingConfig,
    device: &Device,
    resume: bool,
) -> crate::Result<GnnModel> {
    if config.model.axis_hidden.is_none() && config.weights.axis_terms().iter().any(|&w| w != 0.0) {
        return Err(Error::Invalid {
            path: dir.join("config.json"),
            problem: "gnn.weights.axis, pivot or span is set, but gnn.model.axis_hidden is null: the model \
                      has no joint axis head to train"
                .into(),
        });
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_atomic(&dir.join("config.json"), config.to_string().as_bytes())?;
    device.seed(config.seed);
    let checkpoint = if resume { latest_checkpoint(dir) } else { None };
    let batcher = DecomposerBatcher::new(table, config.model.input_dim + config.model.geometry_dim);
    let loader_train = shuffled_loader(
        batcher.clone(),
        config.batch_size,
        config.seed,
        checkpoint.unwrap_or(0),
        train.clone(),
    );
    let loader_valid = DataLoaderBuilder::new(batcher)
        .batch_size(config.batch_size)
        .num_workers(1)
        .build(valid.clone());
    let training = SupervisedTraining::new(dir, loader_train, loader_valid)
        .metrics((
            LossMetric::new(),
            ScalarMetric::<LangLoss>::new("L_lang", 1.0, false),
            ScalarMetric::<ConfLoss>::new("L_conf", 1.0, false),
            ScalarMetric::<TypeLoss>::new("L_type", 1.0, false),
            ScalarMetric::<StateLoss>::new("L_state", 1.0, false),
        ))
        .metrics((
            ScalarMetric::<LangAcc>::new("lang acc", 1.0, true),
            ScalarMetric::<ConfAcc>::new("conf acc", 1.0, true),
            ScalarMetric::<TypeAcc>::new("type acc", 1.0, true),
            ScalarMetric::<RevErr>::new("rev err (°)", 1.0, false),
            ScalarMetric::<PrisErr>::new("pris err (cm)", 1.0, false),
        ))
        .metrics((
            ScalarMetric::<AxisLoss>::new("L_axis", 1.0, false),
            ScalarMetric::<PivotLoss>::new("L_pivot", 1.0, false),
            ScalarMetric::<NamesLoss>::new("L_names", 1.0, false),
        ))
        .num_epochs(config.num_epochs)
        .summary();
    let training = on_devices(
        resume_and_render(training, dir, checkpoint)?,
        config.devices.as_deref(),
    );
    let model = GnnModel::new(
        config.model.init(&device.clone().autodiff()),
        &config.weights,
    );
    let devices = config.devices.as_deref();
    let steps = config.num_epochs
        * steps_per_epoch(
            train.items.len(),
            config.batch_size,
            devices.map_or(1, <[_]>::len),
        );
    let scheduler: ModuleLrScheduler = if config.cosine_decay {
        CosineAnnealingLrSchedulerConfig::new(config.learning_rate, steps.max(1))
            .init()
            .map_err(|problem| Error::Invalid {
                path: dir.join("config.json"),
                problem: format!("learning-rate schedule: {problem}"),
            })?
    } else {
        config.learning_rate.into()
    };
    let result = training.launch(Learner::new(
        model,
        crate::ops::adam_optimizer(&config.optimizer),
        scheduler,
    ));
    let path = dir.join(GNN_FILE);
    save_module_atomic(trained(result, dir)?, &path)?;
    load_gnn(&path, config, device)
}

/// Loads `gnn.bpk`; a file from another config is an error naming it.
pub fn load_gnn(
    path: &Path,
    config: &GnnTrainingConfig,
    device: &Device,
) -> crate::Result<GnnModel> {
    load_module_checked(
        GnnModel::new(config.model.init(device), &config.weights),
        path,
        "GNN",
    )
}

/// The paper's metrics of `model` on `data`.
pub fn evaluate_gnn(
    model: &GnnModel,
    data: &PartDataset,
    table: Arc<NameTable>,
    device: &Device,
) -> DecompositionMetrics {
    accumulate_gnn(model, data, table, device).summary()
}

/// [`evaluate_gnn`]'s counts, before they become figures: what [`MetricsAccumulator::name_confusions`] reads.
pub fn accumulate_gnn(
    model: &GnnModel,
    data: &PartDataset,
    table: Arc<NameTable>,
    device: &Device,
) -> MetricsAccumulator {
    let predictions = predict_gnn(model, data, table.clone(), device);
    count_predictions(model, data, predictions, &table)
}

/// [`accumulate_gnn`] over readings of the same samples at several turns about z ([`crate::eval::turns`]):
/// `views[0]` is the samples as they stand, each other view the same samples turned by its angle. The answers
/// are averaged in the samples' own frame before they are counted against `views[0]`.
pub fn accumulate_turned(
    model: &GnnModel,
    views: &[(f64, PartDataset)],
    table: Arc<NameTable>,
    device: &Device,
) -> MetricsAccumulator {
    match views {
        [] => MetricsAccumulator::default(),
        [(_, own)] => accumulate_gnn(model, own, table, device),
        [(_, own), ..] => {
            let mut readings = vec![Vec::with_capacity(views.len()); own.items.len()];
            for (angle, view) in views {
                let answers = predict_gnn(model, view, table.clone(), device);
                for (r, p) in readings.iter_mut().zip(answers) {
                    r.push((*angle, p));
                }
            }
            let predictions = readings.iter().map(|r| average_turned(r)).collect();
            count_predictions(model, own, predictions, &table)
        }
    }
}

/// Snaps each prediction's axes and pivots as `model` is configured to, then counts it against its sample.
pub fn count_predictions(
    model: &GnnModel,
    data: &PartDataset,
    predictions: Vec<ObjectPrediction>,
    table: &NameTable,
) -> MetricsAccumulator {
    let mut acc = MetricsAccumulator::default();
    for (item, mut prediction) in data.items.iter().zip(predictions) {
        let s = &item.sample;
        if model.mpnn.snaps_axes() {
            snap_joint_axes(
                &mut prediction.joint_axis,
                &s.edge_index,
                &s.points,
                &s.labels,
                s.num_nodes,
            );
        }
        if model.mpnn.snaps_pivots() {
            snap_hinge_pivots(
                &mut prediction.joint_axis,
                &s.edge_index,
                &s.points,
                &s.labels,
                s.num_nodes,
            );
        }
        acc.add(s, &prediction, table);
    }
    acc
}

/// The model's raw answer for every item of `data`, in order: no axis or pivot read off the parts yet.
pub fn predict_gnn(
    model: &GnnModel,
    data: &PartDataset,
    table: Arc<NameTable>,
    device: &Device,
) -> Vec<ObjectPrediction> {
    let name_dim = table.dim();
    let batcher = DecomposerBatcher::new(table, model_input_dim(data));
    let mut predictions = Vec::with_capacity(data.items.len());
    for chunk in data.items.chunks(32) {
        let batch = batcher.batch(chunk.to_vec(), device);
        let out =
            model
                .mpnn
                .forward_with_pairs(batch.psi, batch.graph.edge_index.clone(), batch.pairs);
        let lang: Vec<f32> = out.lang.into_data().try_to_vec_as().unwrap_or_default();
        let chi: Vec<f32> = out.chi.into_data().try_to_vec_as().unwrap_or_default();
        let axis: Vec<f32> = out
            .joint_axis
            .map(|t| t.into_data().try_to_vec_as().unwrap_or_default())
            .unwrap_or_default();
        let (mut node, mut edge) = (0usize, 0usize);
        for item in chunk {
            let s = &item.sample;
            let e = s.num_edges();
            predictions.push(ObjectPrediction::from_rows(
                lang[node * name_dim..(node + s.num_nodes) * name_dim].to_vec(),
                &chi[edge * JOINT_VECTOR_DIM..(edge + e) * JOINT_VECTOR_DIM],
                axis.get(edge * JOINT_AXIS_DIM..(edge + e) * JOINT_AXIS_DIM)
                    .unwrap_or_default(),
            ));
            node += s.num_nodes;
            edge += e;
        }
    }
    predictions
}

fn model_input_dim(data: &PartDataset) -> usize {
    data.items
        .first()
        .map_or(0, |i| i.psi.len() / i.sample.num_nodes.max(1))
}
