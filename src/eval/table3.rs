//! The paper's Table 3, measured: for each group of objects with the same movable joints, our GNN at each T and
//! the A-SDF baseline on the same test poses, in the same units, with each method's inference time per object.
//!
//! Ours is trained on the whole category, since it takes any number of joints. A-SDF's articulation code has a
//! fixed length, so it trains on the category's training objects of the group's signature alone. Both are
//! measured on the category's test objects of that signature. Their joint states are drawn by the same
//! `pose_rng` as the GNN's test samples, so that A-SDF fits the very state whose cloud our model saw.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use burn::prelude::*;

use super::asdf::{AsdfEvalConfig, AsdfReport, evaluate_asdf};
use super::metrics::DecompositionMetrics;
use super::prepared::{gnn_for_iterations, prepare};
use crate::asset::{ArticulatedObject, JointKind};
use crate::atomic::{load_module_checked, write_atomic};
use crate::cloud::SurfaceModel;
use crate::decomposer::{Decomposer, PartCloud};
use crate::error::Error;
use crate::graph::{GraphDataset, NameTable};
use crate::model::asdf::Asdf;
use crate::train::asdf::{ASDF_FILE, AsdfDataset, AsdfTrainingConfig, train_asdf};
use crate::train::gnn::{GNN_FILE, PartDataset, PartSample, evaluate_gnn, load_gnn};
use crate::train::run::{
    PartData, RunConfig, ensure_data, ensure_gnn, ensure_gnn_in, ensure_tokenizer, features_of,
    save_run_config,
};

/// Movable joints of each kind. Continuous joints have no range to fit, so an object with one matches no group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct JointSignature {
    pub revolute: usize,
    pub prismatic: usize,
}

impl JointSignature {
    pub fn matches(&self, object: &ArticulatedObject) -> bool {
        object.joint_count(JointKind::Revolute) == self.revolute
            && object.joint_count(JointKind::Prismatic) == self.prismatic
            && object.joint_count(JointKind::Continuous) == 0
    }
}

/// One column of the paper's Table 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Table3Group {
    pub group: &'static str,
    pub category: &'static str,
    pub signature: JointSignature,
}

const fn group(
    group: &'static str,
    category: &'static str,
    rev: usize,
    pris: usize,
) -> Table3Group {
    Table3Group {
        group,
        category,
        signature: JointSignature {
            revolute: rev,
            prismatic: pris,
        },
    }
}

/// The paper's Appendix C groups.
pub const TABLE3: [Table3Group; 6] = [
    group("double revolute", "storage_furniture", 2, 0),
    group("double revolute", "eyeglasses", 2, 0),
    group("single revolute", "door", 1, 0),
    group("single revolute", "laptop", 1, 0),
    group("single prismatic", "trash_can", 0, 1),
    group("single prismatic", "table", 0, 1),
];

#[derive(Config, Debug)]
pub struct Table3Config {
    /// The groups' categories to run; empty runs all six.
    #[config(default = "Vec::new()")]
    pub categories: Vec<String>,
    /// Our GNN's message-passing iterations, a column each.
    #[config(default = "vec![1, 3, 5]")]
    pub iterations: Vec<usize>,
    /// Test objects per group both methods are compared on, the first by id; 0 takes all. A-SDF spends its 1,600
    /// fitting steps on each of their poses.
    #[config(default = 10)]
    pub compared_objects: usize,
    #[config(default = "AsdfTrainingConfig::new()")]
    pub asdf: AsdfTrainingConfig,
    /// A-SDF's optimiser steps at least, its epochs raised to reach them, so that a group of few objects is not
    /// undertrained beside a large one.
    #[config(default = 4000)]
    pub asdf_min_steps: usize,
    /// A-SDF's test-time fitting, `poses` per compared object. Its seed is replaced by the run's data seed, so that
    /// the poses are the GNN's test poses 0, 1, ...
    #[config(default = "AsdfEvalConfig::new().with_poses(1)")]
    pub asdf_eval: AsdfEvalConfig,
}

/// One method on the compared poses of one group.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MethodResult {
    /// `ours` or `A-SDF`.
    pub method: String,
    /// T, for ours.
    pub iterations: Option<usize>,
    pub rev_err_deg: Option<f64>,
    pub pris_err_cm: Option<f64>,
    /// Wall time per object: ours end to end from the labeled cloud, A-SDF's test-time fitting.
    pub ms_per_object: f64,
}

/// Ours at one T on every test pose of the group's objects.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OursOnGroup {
    pub iterations: usize,
    #[serde(flatten)]
    pub metrics: DecompositionMetrics,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table3Row {
    pub group: String,
    pub category: String,
    pub signature: JointSignature,
    /// The category's objects of the signature in the training split (what A-SDF learned from) and in the test split.
    pub train_objects: usize,
    pub test_objects: usize,
    /// All test samples of those objects, and ours on them.
    pub test_poses: usize,
    pub ours_all: Vec<OursOnGroup>,
    /// The poses both methods ran on, and their results: ours per T, then A-SDF.
    pub compared_objects: usize,
    pub compared_poses: usize,
    pub compared: Vec<MethodResult>,
    pub asdf_seconds_per_pose: f64,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn object_ids(data: &GraphDataset) -> BTreeSet<String> {
    data.samples.iter().map(|s| s.object_id.clone()).collect()
}

/// Mean end-to-end decomposition time of `items`' clouds, after one untimed warm-up.
fn seconds_per_object(decomposer: &Decomposer, items: &[PartSample]) -> crate::Result<f64> {
    let clouds: Vec<PartCloud> = items
        .iter()
        .map(|i| {
            let s = &i.sample;
            let mut cloud = PartCloud::default();
            for (p, &l) in s.points.iter().zip(&s.labels) {
                cloud.push(p.map(|v| v * s.scale), l);
            }
            cloud
        })
        .collect();
    let Some(first) = clouds.first() else {
        return Ok(f64::NAN);
    };
    decomposer.decompose(first)?;
    let start = Instant::now();
    for cloud in &clouds {
        decomposer.decompose(cloud)?;
    }
    Ok(start.elapsed().as_secs_f64() / clouds.len() as f64)
}

/// A-SDF of `dir`, trained on `models` unless `asdf.bpk` exists for exactly this config; an interrupted training
/// resumes from its last checkpoint. SDF samples are cached in `<dir>/samples/`.
fn ensure_asdf(
    dir: &Path,
    models: &[SurfaceModel],
    config: &AsdfTrainingConfig,
    seed: u64,
    device: &Device,
) -> crate::Result<Asdf> {
    let cache = dir.join("samples");
    let train = AsdfDataset::build(
        models,
        config.poses_per_instance,
        0,
        &config.samples,
        &cache,
        seed,
    )?;
    // Validation: another pose of each training instance, whose shape code is the one being learned.
    let valid = AsdfDataset::build(
        models,
        1,
        config.poses_per_instance,
        &config.samples,
        &cache,
        seed,
    )?;
    let full = config.for_data(models.len(), train.num_joints());
    let same = std::fs::read_to_string(dir.join("config.json"))
        .is_ok_and(|saved| saved == full.to_string());
    let path = dir.join(ASDF_FILE);
    let autodiff = device.clone().autodiff();
    if same && path.exists() {
        return load_module_checked(full.model.init(&autodiff), &path, "A-SDF");
    }
    // Fits of an earlier model are stale.
    let _ = std::fs::remove_file(dir.join(FIT_FILE));
    train_asdf(dir, &train, &valid, models.len(), config, device, same)
}

/// A-SDF's fits of one group, kept so that a rerun after an interruption does not fit them again.
const FIT_FILE: &str = "fit.json";

#[derive(serde::Serialize, serde::Deserialize)]
struct FitCache {
    /// The fitting config and the objects fitted.
    key: String,
    report: AsdfReport,
}

/// [`evaluate_asdf`], or its result from `<dir>/fit.json` when that was written for the same config and objects.
fn fit_asdf(
    dir: &Path,
    model: &Asdf,
    objects: &[SurfaceModel],
    config: &AsdfEvalConfig,
    device: &Device,
) -> crate::Result<AsdfReport> {
    let ids: Vec<&str> = objects.iter().map(|m| m.object.id()).collect();
    let key = format!("{config}\n{}", ids.join(","));
    let path = dir.join(FIT_FILE);
    let cached = std::fs::read_to_string(&path)
        .ok()
        .and_then(|text| serde_json::from_str::<FitCache>(&text).ok())
        .filter(|c| c.key == key);
    if let Some(cache) = cached {
        println!("A-SDF: reusing the fits in {}", path.display());
        return Ok(cache.report);
    }
    let report = evaluate_asdf(model, objects, config, device)?;
    let cache = FitCache { key, report };
    write_atomic(
        &path,
        serde_json::to_string_pretty(&cache)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(cache.report)
}

/// One group: ours at each T and A-SDF, on the same test poses.
fn measure_group(
    config: &RunConfig,
    group: &Table3Group,
    table3: &Table3Config,
    device: &Device,
) -> crate::Result<Table3Row> {
    let parts = prepare(config, device)?;
    // The run's own GNN first: the decomposer loads it with the rest of the run.
    ensure_gnn(config, &parts, device, false)?;
    let (train_models, test_models) = group_models(config, group, &parts)?;
    let compared_models: Vec<SurfaceModel> = match table3.compared_objects {
        0 => test_models.clone(),
        n => test_models.iter().take(n).cloned().collect(),
    };
    let poses = table3.asdf_eval.poses;
    if poses > config.parts_data.poses_per_instance {
        return Err(Error::Invalid {
            path: config.run_dir().join("config.json"),
            problem: format!(
                "A-SDF is asked for {poses} poses per object, the test split has {}",
                config.parts_data.poses_per_instance
            ),
        });
    }
    let (group_items, compared_items) =
        group_items(config, &parts, &test_models, &compared_models, poses)?;
    let (ours_all, mut compared) = measure_ours(
        config,
        group,
        table3,
        &parts,
        &group_items,
        &compared_items,
        device,
    )?;
    let (asdf, fitted, asdf_seconds_per_pose) = measure_asdf(
        config,
        group,
        table3,
        &train_models,
        &compared_models,
        device,
    )?;
    compared.push(asdf);
    Ok(Table3Row {
        group: group.group.into(),
        category: group.category.into(),
        signature: group.signature,
        train_objects: train_models.len(),
        test_objects: test_models.len(),
        test_poses: group_items.len(),
        ours_all,
        compared_objects: compared_models.len(),
        compared_poses: fitted,
        compared,
        asdf_seconds_per_pose,
    })
}

/// The run's objects of `group`'s category and signature, in its training split and in its test split; an error
/// unless both hold some.
fn group_models(
    config: &RunConfig,
    group: &Table3Group,
    parts: &PartData,
) -> crate::Result<(Vec<SurfaceModel>, Vec<SurfaceModel>)> {
    let (train_ids, test_ids) = (
        object_ids(&parts.splits.train),
        object_ids(&parts.splits.test),
    );
    let (mut train_models, mut test_models) = (Vec::new(), Vec::new());
    for model in config.parts_data.load_models()? {
        if !group.signature.matches(&model.object) {
            continue;
        }
        if train_ids.contains(model.object.id()) {
            train_models.push(model);
        } else if test_ids.contains(model.object.id()) {
            test_models.push(model);
        }
    }
    if train_models.is_empty() || test_models.is_empty() {
        return Err(Error::Invalid {
            path: config.run_dir().join("config.json"),
            problem: format!(
                "{} training and {} test objects of {} with signature {:?}: need some of each",
                train_models.len(),
                test_models.len(),
                group.category,
                group.signature
            ),
        });
    }
    Ok((train_models, test_models))
}

/// The test samples of the group's objects, and of those the compared objects' first `poses` poses.
fn group_items(
    config: &RunConfig,
    parts: &PartData,
    test_models: &[SurfaceModel],
    compared_models: &[SurfaceModel],
    poses: usize,
) -> crate::Result<(Vec<PartSample>, Vec<PartSample>)> {
    let compared_ids: BTreeSet<&str> = compared_models.iter().map(|m| m.object.id()).collect();
    let group_ids: BTreeSet<&str> = test_models.iter().map(|m| m.object.id()).collect();
    let test = PartDataset::new(
        &parts.splits.test,
        &parts.test,
        features_of(config, &config.gnn)?,
    );
    let group_items: Vec<PartSample> = test
        .items
        .into_iter()
        .filter(|i| group_ids.contains(i.sample.object_id.as_str()))
        .collect();
    let compared_items: Vec<PartSample> = group_items
        .iter()
        .filter(|i| compared_ids.contains(i.sample.object_id.as_str()) && i.sample.pose < poses)
        .cloned()
        .collect();
    Ok((group_items, compared_items))
}

/// Ours at each T of `table3`: the metrics on every test pose of the group, and the errors and end-to-end time
/// on the compared poses.
fn measure_ours(
    config: &RunConfig,
    group: &Table3Group,
    table3: &Table3Config,
    parts: &PartData,
    group_items: &[PartSample],
    compared_items: &[PartSample],
    device: &Device,
) -> crate::Result<(Vec<OursOnGroup>, Vec<MethodResult>)> {
    let table = Arc::new(NameTable::load(Path::new(&config.parts_data.name_table))?);
    let (mut ours_all, mut compared) = (Vec::new(), Vec::new());
    for &t in &table3.iterations {
        let (gnn, dir) = gnn_for_iterations(config, t);
        println!("{} T = {t}: {}", group.category, dir.display());
        ensure_gnn_in(config, &gnn, &dir, parts, device, false)?;
        let model = load_gnn(&dir.join(GNN_FILE), &gnn, device)?;
        let on = |items: &[PartSample]| {
            evaluate_gnn(
                &model,
                &PartDataset {
                    items: items.to_vec(),
                },
                table.clone(),
                device,
            )
        };
        ours_all.push(OursOnGroup {
            iterations: t,
            metrics: on(group_items),
        });
        let m = on(compared_items);
        let decomposer =
            Decomposer::load(config.run_dir(), device)?.with_gnn(&gnn, model.mpnn.clone());
        compared.push(MethodResult {
            method: "ours".into(),
            iterations: Some(t),
            rev_err_deg: finite(m.rev_err_deg),
            pris_err_cm: finite(m.pris_err_cm),
            ms_per_object: seconds_per_object(&decomposer, compared_items)? * 1e3,
        });
    }
    Ok((ours_all, compared))
}

/// A-SDF trained on the group's training objects (at least `asdf_min_steps` steps) and fitted to the compared
/// objects' poses: its result, how many poses it fitted, and its seconds per pose.
fn measure_asdf(
    config: &RunConfig,
    group: &Table3Group,
    table3: &Table3Config,
    train_models: &[SurfaceModel],
    compared_models: &[SurfaceModel],
    device: &Device,
) -> crate::Result<(MethodResult, usize, f64)> {
    println!(
        "{}: A-SDF on {} training objects",
        group.category,
        train_models.len()
    );
    let asdf_dir = config.run_dir().join("asdf");
    let steps_per_epoch = (train_models.len() * table3.asdf.poses_per_instance)
        .div_ceil(table3.asdf.batch_size.max(1))
        .max(1);
    let epochs = table3
        .asdf
        .num_epochs
        .max(table3.asdf_min_steps.div_ceil(steps_per_epoch));
    let asdf = ensure_asdf(
        &asdf_dir,
        train_models,
        &table3.asdf.clone().with_num_epochs(epochs),
        config.parts_data.seed,
        device,
    )?;
    let eval = table3
        .asdf_eval
        .clone()
        .with_seed(config.parts_data.seed)
        .with_pose_offset(0);
    let AsdfReport {
        poses: fitted,
        rev_err_deg,
        pris_err_cm,
        seconds_per_pose,
    } = fit_asdf(
        &asdf_dir,
        &asdf,
        compared_models,
        &eval,
        &device.clone().autodiff(),
    )?;
    let result = MethodResult {
        method: "A-SDF".into(),
        iterations: None,
        rev_err_deg,
        pris_err_cm,
        ms_per_object: seconds_per_pose * 1e3,
    };
    Ok((result, fitted, seconds_per_pose))
}

/// The config of one Table 3 category: `base`'s model and training on that category alone in
/// `checkpoints/<category>`, with the tokenizer of `base`'s run (Point-BERT's tokenizer is likewise pretrained
/// once and frozen). Its data is the one the paper's per-category runs were measured on here: 400 instances of
/// the category in `datasets/synthetic`, 2 poses each for the tokenizer and 10 for the GNN, 60 epochs.
pub fn category_config(base: &RunConfig, category: &str) -> RunConfig {
    let mut config = base.clone();
    config.run_dir = format!("checkpoints/{category}");
    config.generate.instances = 400;
    for (data, poses) in [
        (&mut config.tokenizer_data, 2),
        (&mut config.parts_data, 10),
    ] {
        data.root = "datasets/synthetic".into();
        data.categories = vec![category.to_string()];
        data.poses_per_instance = poses;
        data.sources = None;
    }
    config.gnn.num_epochs = 60;
    config.tokenizer_run = Some(base.run_dir.clone());
    config
}

/// The paper's Table 3: per group, the category's run (`configs/<category>.json` when present, else
/// [`category_config`] of `base`) and A-SDF in its `asdf/` folder, each trained unless already there, then both
/// measured on the group's test objects.
pub fn ablation_categories(
    base: &RunConfig,
    configs_dir: &Path,
    table3: &Table3Config,
    device: &Device,
) -> crate::Result<Vec<Table3Row>> {
    // The shared tokenizer first.
    save_run_config(base)?;
    ensure_data(&base.tokenizer_data, &base.generate)?;
    ensure_tokenizer(base, device, false)?;
    let mut rows = Vec::new();
    let wanted = |g: &&Table3Group| {
        table3.categories.is_empty() || table3.categories.iter().any(|c| c == g.category)
    };
    for group in TABLE3.iter().filter(wanted) {
        let path = configs_dir.join(format!("{}.json", group.category));
        let config = if path.exists() {
            RunConfig::load(&path)?
        } else {
            category_config(base, group.category)
        };
        println!("{}: {}", group.category, config.run_dir);
        rows.push(measure_group(&config, group, table3, device)?);
    }
    Ok(rows)
}

/// An error cell in the group's unit: cm for prismatic groups, degrees otherwise.
fn error_cell(signature: &JointSignature, rev: Option<f64>, pris: Option<f64>) -> String {
    match (signature.prismatic > 0, rev, pris) {
        (true, _, Some(cm)) => format!("{cm:.1} cm"),
        (false, Some(deg), _) => format!("{deg:.1}°"),
        _ => "–".into(),
    }
}

fn time_cell(ms: f64) -> String {
    if !ms.is_finite() {
        "–".into()
    } else if ms >= 1000.0 {
        format!("{:.1} s", ms / 1e3)
    } else {
        format!("{ms:.1} ms")
    }
}

/// Two tables: both methods on the same poses, with times; then ours on every test pose of each group.
pub fn table3_markdown(rows: &[Table3Row]) -> String {
    let ts: Vec<usize> = rows
        .first()
        .map(|r| r.ours_all.iter().map(|o| o.iterations).collect())
        .unwrap_or_default();
    let ours_heads: String = ts.iter().map(|t| format!(" ours T={t} |")).collect();
    let ours_times: String = ts.iter().map(|t| format!(" T={t} |")).collect();
    let mut out = format!(
        "Joint-state error on the same test poses (objects × poses), and time per object:\n\n\
         | group | category | compared |{ours_heads} A-SDF | ours time:{ours_times} A-SDF time | A-SDF / slowest ours |\n"
    );
    out.push_str(&format!("|{}\n", "---|".repeat(6 + 2 * ts.len())));
    for r in rows {
        let asdf = r.compared.iter().find(|m| m.iterations.is_none());
        let ours: Vec<&MethodResult> = r
            .compared
            .iter()
            .filter(|m| m.iterations.is_some())
            .collect();
        let errors: String = ours
            .iter()
            .map(|m| {
                format!(
                    " {} |",
                    error_cell(&r.signature, m.rev_err_deg, m.pris_err_cm)
                )
            })
            .collect();
        let times: String = ours
            .iter()
            .map(|m| format!(" {} |", time_cell(m.ms_per_object)))
            .collect();
        let slowest = ours
            .iter()
            .map(|m| m.ms_per_object)
            .fold(f64::NAN, f64::max);
        let (asdf_err, asdf_time, ratio) = match asdf {
            Some(a) => (
                error_cell(&r.signature, a.rev_err_deg, a.pris_err_cm),
                time_cell(a.ms_per_object),
                format!("{:.0}×", a.ms_per_object / slowest),
            ),
            None => ("–".into(), "–".into(), "–".into()),
        };
        out.push_str(&format!(
            "| {} | {} | {} × {} |{errors} {asdf_err} |{times} {asdf_time} | {ratio} |\n",
            r.group,
            r.category,
            r.compared_objects,
            r.compared_poses / r.compared_objects.max(1),
        ));
    }
    let errors: String = ts.iter().map(|t| format!(" error T={t} |")).collect();
    let trees: String = ts.iter().map(|t| format!(" tree acc T={t} |")).collect();
    out.push_str(&format!(
        "\nOurs on every test pose of the group's objects:\n\n\
         | group | category | objects | poses |{errors}{trees}\n|{}\n",
        "---|".repeat(4 + 2 * ts.len())
    ));
    for r in rows {
        let errors: String = r
            .ours_all
            .iter()
            .map(|o| {
                let m = &o.metrics;
                format!(
                    " {} |",
                    error_cell(&r.signature, finite(m.rev_err_deg), finite(m.pris_err_cm))
                )
            })
            .collect();
        let trees: String = r
            .ours_all
            .iter()
            .map(|o| match finite(o.metrics.tree_acc) {
                Some(v) => format!(" {v:.3} |"),
                None => " – |".into(),
            })
            .collect();
        out.push_str(&format!(
            "| {} | {} | {} | {} |{errors}{trees}\n",
            r.group, r.category, r.test_objects, r.test_poses
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn method(iterations: Option<usize>, deg: f64, ms: f64) -> MethodResult {
        MethodResult {
            method: if iterations.is_some() {
                "ours"
            } else {
                "A-SDF"
            }
            .into(),
            iterations,
            rev_err_deg: Some(deg),
            pris_err_cm: None,
            ms_per_object: ms,
        }
    }

    #[test]
    fn the_table_gives_each_group_its_unit_and_the_speed_ratio() {
        let metrics = DecompositionMetrics {
            lang_acc: 1.0,
            conf_acc: 1.0,
            type_acc: 1.0,
            rev_err_deg: 6.04,
            pris_err_cm: f64::NAN,
            edge_f1: 1.0,
            tree_acc: 0.95,
            axis_err_deg: None,
            pivot_err_cm: None,
        };
        let row = Table3Row {
            group: "single revolute".into(),
            category: "laptop".into(),
            signature: TABLE3[3].signature,
            train_objects: 280,
            test_objects: 80,
            test_poses: 800,
            ours_all: vec![OursOnGroup {
                iterations: 3,
                metrics,
            }],
            compared_objects: 10,
            compared_poses: 20,
            compared: vec![method(Some(3), 5.96, 8.0), method(None, 18.26, 40_000.0)],
            asdf_seconds_per_pose: 40.0,
        };
        let md = table3_markdown(std::slice::from_ref(&row));
        assert!(
            md.contains(
                "| single revolute | laptop | 10 × 2 | 6.0° | 18.3° | 8.0 ms | 40.0 s | 5000× |"
            ),
            "{md}"
        );
        assert!(
            md.contains("| single revolute | laptop | 80 | 800 | 6.0° | 0.950 |"),
            "{md}"
        );
        let json: serde_json::Value = serde_json::to_value(&row).unwrap();
        assert_eq!(json["ours_all"][0]["rev_err_deg"], 6.04);
        assert!(json["compared"][1]["pris_err_cm"].is_null());
    }
}
