//! `eval`: a trained run on its test split or on another data folder, and the paper's two ablations.

use std::path::Path;
use std::sync::Arc;

use burn::prelude::*;

use super::metrics::NameConfusion;
use super::prepared::{gnn_for_iterations, prepare};
use super::report::ReportRow;
use super::turns::{read_as_trained, turn_angles, turned_dataset};
use crate::asset::object_dirs;
use crate::error::Error;
use crate::graph::{DataSource, GraphDataset, distinct_objects};
use crate::model::dvae::DiscreteVae;
use crate::train::dvae::group_dataset;
use crate::train::embeddings::encode_parts;
use crate::train::gnn::{PartDataset, accumulate_turned};
use crate::train::run::{
    HeldOut, RunConfig, TrainedRun, category_metrics, ensure_gnn_in, ensure_part_embeddings_with,
    features_of,
};

pub use crate::graph::SkippedObject;

/// A run evaluated on a data folder.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DataEvaluation {
    /// All objects together, then one row per category.
    pub rows: Vec<ReportRow>,
    pub skipped: Vec<SkippedObject>,
    /// All objects' misread part names, the most frequent first.
    pub confusions: Vec<NameConfusion>,
}

/// The run's test-split metrics (what `train` wrote to `metrics.json`), recomputed from its checkpoints.
pub fn evaluate_run(run_dir: &Path, device: &Device) -> crate::Result<ReportRow> {
    Ok(evaluate_run_split(run_dir, HeldOut::Test, false, device)?
        .rows
        .remove(0))
}

/// [`evaluate_run`]'s row for `split`, then with `by_category` one row per category (on the test split, what
/// `train` wrote to `metrics_by_category.json`), and the split's misread part names, the most frequent first.
pub fn evaluate_run_split(
    run_dir: &Path,
    split: HeldOut,
    by_category: bool,
    device: &Device,
) -> crate::Result<DataEvaluation> {
    let run = TrainedRun::load(run_dir, device)?;
    let config = &run.config;
    let valid = split == HeldOut::Valid;
    let parts = ensure_part_embeddings_with(config, &run.tokenizer, device, valid)?;
    let features = features_of(config, &config.gnn)?;
    let views = parts.views(split, features);
    let table = Arc::new(run.names);
    let acc = accumulate_turned(&run.gnn, &views, table.clone(), device);
    let mut rows = vec![ReportRow {
        label: format!("{} ({} split)", run_dir.display(), split.name()),
        group: None,
        objects: count_objects(parts.held_out(split)),
        samples: views[0].1.items.len(),
        metrics: acc.summary(),
    }];
    let confusions = acc.name_confusions(&table);
    if by_category {
        rows.extend(
            category_metrics(&run.gnn, &views, table, device)
                .into_iter()
                .map(ReportRow::from),
        );
    }
    Ok(DataEvaluation {
        rows,
        skipped: Vec::new(),
        confusions,
    })
}

/// [`evaluate_run`] with every test cloud at the objects' own heading (`turned` false) or turned by a random
/// heading about z (drawn per cloud after its pose and labels, so that the objects, states and labels are the
/// same either way), whatever the run trained on, then read as the run reads a scan. The split is captured
/// afresh in memory; the run's cached embeddings are left as they are.
pub fn evaluate_run_heading(
    run_dir: &Path,
    turned: bool,
    device: &Device,
) -> crate::Result<ReportRow> {
    let run = TrainedRun::load(run_dir, device)?;
    let config = &run.config;
    let mut data = config.parts_data.clone();
    data.capture.random_yaw = Some(turned);
    let test = read_as_trained(&config.parts_data.capture, data.build()?.test);
    let views = turned_views(config, &run.tokenizer, &test, device)?;
    let metrics = accumulate_turned(&run.gnn, &views, Arc::new(run.names), device).summary();
    Ok(ReportRow {
        label: format!(
            "{} (test split, {} headings)",
            run_dir.display(),
            if turned { "random" } else { "canonical" }
        ),
        group: None,
        objects: count_objects(&test),
        samples: views[0].1.items.len(),
        metrics,
    })
}

/// `samples` read at each of the run's turns ([`crate::eval::turns`]), each view encoded in memory.
fn turned_views(
    config: &RunConfig,
    tokenizer: &DiscreteVae,
    samples: &GraphDataset,
    device: &Device,
) -> crate::Result<Vec<(f64, PartDataset)>> {
    turn_angles(config.gnn.model.turns.unwrap_or(1))
        .into_iter()
        .map(|angle| {
            let view = encoded(config, tokenizer, &turned_dataset(samples, angle), device)?;
            Ok((angle, view))
        })
        .collect()
}

/// `samples` with their ψ encoded by the run's tokenizer in memory, not cached, and the model's other inputs.
fn encoded(
    config: &RunConfig,
    tokenizer: &DiscreteVae,
    samples: &GraphDataset,
    device: &Device,
) -> crate::Result<PartDataset> {
    let features = features_of(config, &config.gnn)?;
    let grouped = group_dataset(samples, &config.tokenizer.model, config.tokenizer.seed).items;
    let pooling = config.pooling.init();
    let psi = encode_parts(tokenizer, &pooling, &grouped, 16, device, String::new());
    Ok(PartDataset::new(samples, &psi, features))
}

fn count_objects(data: &GraphDataset) -> usize {
    distinct_objects(data.samples.iter())
}

/// Evaluates a run on every object of `data` (any category), `poses` joint states each, each cloud turned by a
/// random heading when `turned`. Objects that cannot be loaded or sampled, or whose part names the run's name
/// table lacks, are skipped and listed with the reason.
pub fn evaluate_data(
    run_dir: &Path,
    data: &Path,
    poses: usize,
    turned: bool,
    device: &Device,
) -> crate::Result<DataEvaluation> {
    let TrainedRun {
        config,
        tokenizer,
        gnn,
        names: table,
    } = TrainedRun::load(run_dir, device)?;
    if object_dirs(data)?.is_empty() {
        return Err(Error::Invalid {
            path: data.to_path_buf(),
            problem: "no object folders (each needs a mobility.urdf)".into(),
        });
    }
    let mut capture = config.parts_data.capture.clone();
    capture.random_yaw = Some(turned);
    let (kept, skipped) = DataSource::new(data.display().to_string())
        .load(poses)?
        .sample(&capture, config.parts_data.seed, &table);
    let samples = read_as_trained(
        &config.parts_data.capture,
        GraphDataset {
            samples: kept.into_iter().flat_map(|o| o.samples).collect(),
        },
    );
    let views = turned_views(&config, &tokenizer, &samples, device)?;
    let table = Arc::new(table);
    let acc = accumulate_turned(&gnn, &views, table.clone(), device);
    let confusions = acc.name_confusions(&table);
    let mut rows = vec![ReportRow {
        label: format!("all ({})", data.display()),
        group: None,
        objects: count_objects(&samples),
        samples: views[0].1.items.len(),
        metrics: acc.summary(),
    }];
    rows.extend(
        category_metrics(&gnn, &views, table, device)
            .into_iter()
            .map(ReportRow::from),
    );
    Ok(DataEvaluation {
        rows,
        skipped,
        confusions,
    })
}

/// The paper's Table 1: the GNN with T = each of `iterations`, all on the run's one tokenizer and cached ψ. A
/// GNN already trained (the run's own, for its T, or `<run>/ablation/iterations/T<t>/`) is reused.
pub fn ablation_iterations(
    config: &RunConfig,
    iterations: &[usize],
    device: &Device,
) -> crate::Result<Vec<ReportRow>> {
    let parts = prepare(config, device)?;
    let objects = count_objects(&parts.splits.test);
    let mut rows = Vec::new();
    for &t in iterations {
        let (gnn, dir) = gnn_for_iterations(config, t);
        println!("T = {t}: {}", dir.display());
        let metrics = ensure_gnn_in(config, &gnn, &dir, &parts, device, false)?;
        rows.push(ReportRow {
            label: format!("T = {t}"),
            group: None,
            objects,
            samples: parts.test.len(),
            metrics,
        });
    }
    Ok(rows)
}
