//! A whole run from one config: data, then the tokenizer, then the cached part embeddings.

use std::path::{Path, PathBuf};

use burn::prelude::*;

use super::dvae::{
    REPORT_FILE, TOKENIZER_FILE, TokenizerReport, TokenizerTrainingConfig, group_dataset,
    load_tokenizer, pretrain_tokenizer, tokenizer_dir,
};
use super::embeddings::{PartEmbeddings, cache_key, cached_part_embeddings};
use super::gnn::{
    Features, GNN_FILE, GnnModel, GnnTrainingConfig, PartDataset, accumulate_turned, load_gnn,
    train_gnn,
};
use super::learner::finished;
use super::timings::{StageClock, record};
use crate::asset::synthetic::{Category, is_generated, write_dataset};
use crate::asset::{load_object, object_dirs};
use crate::atomic::write_atomic;
use crate::cloud::{ChamferFloor, chamfer_floor};
use crate::error::Error;
use crate::eval::metrics::DecompositionMetrics;
use crate::eval::turns::{read_as_trained, turn_angles, turned_dataset};
use crate::graph::NameTable;
use crate::graph::{DataSource, DatasetConfig, category_key, distinct_objects};
use crate::graph::{GraphDataset, SplitDatasets};
use crate::model::dvae::{DiscreteVae, DvaeConfig};
use crate::model::pooling::PoolingConfig;
use rand::SeedableRng;
use rand::rngs::StdRng;
use std::sync::Arc;

/// The run's copy of its name table.
pub const NAMES_FILE: &str = "names.json";

/// The configuration `train` runs with no arguments; the same text is `configs/default.json`.
pub const DEFAULT_CONFIG: &str = include_str!("../../configs/default.json");

/// The default run's folder of synthetic objects. Its own, because a source reads every object of its categories
/// in its root, and the per-category configs write 400 of one category into `datasets/synthetic`.
pub const DEFAULT_DATA_ROOT: &str = "datasets/default";

/// The default run's GNN epochs: its data has 27 categories, and 40 epochs keep the run within 15 minutes on 2
/// cores.
const DEFAULT_GNN_EPOCHS: usize = 40;

/// Poses per object of the default run's part data: the paper's category, StorageFurniture, at 10, every other
/// category at 4.
const DEFAULT_CABINET_POSES: usize = 10;
const DEFAULT_OTHER_POSES: usize = 4;

/// The default run's tokenizer data: one pose of every object of every generator category.
fn default_tokenizer_data() -> DatasetConfig {
    DatasetConfig::new()
        .with_root(DEFAULT_DATA_ROOT.into())
        .with_categories(Vec::new())
        .with_poses_per_instance(1)
        .with_sources(Some(vec![
            DataSource::new(DEFAULT_DATA_ROOT)
                .with_categories(Category::ALL.iter().map(|c| c.name().into()).collect())
                .with_synthetic(true),
        ]))
}

/// The default run's part data: the generator's StorageFurniture at 10 poses beside its other 26 categories at 4,
/// so that the paper's category keeps its weight and the model meets the shapes and trees of real objects.
fn default_parts_data() -> DatasetConfig {
    let cabinets = Category::StorageFurniture;
    let others = Category::ALL.into_iter().filter(|&c| c != cabinets);
    DatasetConfig::new()
        .with_root(DEFAULT_DATA_ROOT.into())
        .with_categories(Vec::new())
        .with_poses_per_instance(DEFAULT_OTHER_POSES)
        .with_sources(Some(vec![
            DataSource::new(DEFAULT_DATA_ROOT)
                .with_categories(vec![cabinets.name().into()])
                .with_poses_per_instance(DEFAULT_CABINET_POSES)
                .with_synthetic(true),
            DataSource::new(DEFAULT_DATA_ROOT)
                .with_categories(others.map(|c| c.name().into()).collect())
                .with_synthetic(true),
        ]))
}

#[derive(Config, Debug)]
pub struct GenerateConfig {
    /// Synthetic instances per category written into the data root (missing ones only).
    #[config(default = 60)]
    pub instances: usize,
    #[config(default = 0)]
    pub seed: u64,
}

#[derive(Config, Debug)]
pub struct RunConfig {
    /// The run folder: `config.json`, `tokenizer/`, `embeddings/`.
    #[config(default = "String::from(\"checkpoints/default\")")]
    pub run_dir: String,
    #[config(default = "GenerateConfig::new()")]
    pub generate: GenerateConfig,
    /// The tokenizer's clouds: K poses per training instance (the paper: 10; the default's 1 over 60 instances
    /// of each category gives more shapes in fewer clouds).
    #[config(default = "default_tokenizer_data()")]
    pub tokenizer_data: DatasetConfig,
    #[config(default = "TokenizerTrainingConfig::new()")]
    pub tokenizer: TokenizerTrainingConfig,
    /// Another run folder whose tokenizer this run copies instead of pretraining its own (the per-category runs
    /// share the default run's). Its `tokenizer.model` must match this config's.
    #[config(default = "None")]
    pub tokenizer_run: Option<String>,
    /// The samples whose part embeddings ψ are cached for the GNN (the paper: 100 poses per instance; more
    /// instances helped more than more poses of each).
    #[config(default = "default_parts_data()")]
    pub parts_data: DatasetConfig,
    #[config(default = "PoolingConfig::new()")]
    pub pooling: PoolingConfig,
    /// The message-passing network; `model.input_dim` must equal the tokenizer's `token_dim`.
    #[config(default = "GnnTrainingConfig::new().with_num_epochs(DEFAULT_GNN_EPOCHS)")]
    pub gnn: GnnTrainingConfig,
}

impl RunConfig {
    /// The embedded default.
    pub fn embedded() -> Self {
        serde_json::from_str(DEFAULT_CONFIG).expect("configs/default.json is checked by a test")
    }

    pub fn load(path: &Path) -> crate::Result<Self> {
        let text = crate::error::read_to_string(path)?;
        serde_json::from_str(&text).map_err(|e| Error::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    pub fn run_dir(&self) -> PathBuf {
        PathBuf::from(&self.run_dir)
    }
}

/// Makes sure every source of `data` holds what it asks for. A synthetic source gets `generate.instances`
/// instances of each category the generator knows (missing ones are written; existing ones are left as they
/// are); any other category, and every category of a source of real objects, must already have objects there.
/// It returns how many objects it wrote.
pub fn ensure_data(data: &DatasetConfig, generate: &GenerateConfig) -> crate::Result<usize> {
    data.effective_sources()
        .iter()
        .map(|source| ensure_source(source, generate))
        .sum()
}

/// [`ensure_data`] for one of `config`'s two data configs, with the generation timed as the run's stage
/// `stage` when there was any.
pub fn ensure_run_data(
    config: &RunConfig,
    data: &DatasetConfig,
    stage: &str,
) -> crate::Result<usize> {
    let clock = StageClock::start(stage);
    let written = ensure_data(data, &config.generate)?;
    if written > 0 {
        clock.finish(&config.run_dir(), written, 0, false)?;
    }
    Ok(written)
}

fn ensure_source(source: &DataSource, generate: &GenerateConfig) -> crate::Result<usize> {
    let root = Path::new(&source.root);
    if !source.synthetic && !root.is_dir() {
        return Err(Error::Invalid {
            path: root.to_path_buf(),
            problem: "no such folder (a source of real objects is read, never generated)".into(),
        });
    }
    let wanted: Vec<String> = match (source.categories.is_empty(), source.synthetic) {
        (true, true) => Category::ALL.iter().map(|c| c.name().to_string()).collect(),
        (true, false) => return Ok(0),
        (false, _) => source.categories.clone(),
    };
    let generated = |name: &str| source.synthetic && Category::parse(name).is_some();
    // The categories already in the root, read once, and only when some wanted category is not generated.
    let scan = wanted.iter().any(|name| !generated(name)) && root.is_dir();
    let present: Vec<String> = if scan {
        object_dirs(root)?
            .iter()
            .filter_map(|dir| load_object(dir).ok())
            .map(|o| category_key(o.category()))
            .collect()
    } else {
        Vec::new()
    };
    let mut synthetic = Vec::new();
    for name in &wanted {
        match Category::parse(name).filter(|_| source.synthetic) {
            Some(category) => synthetic.push(category),
            None => {
                if !present.contains(&category_key(name)) {
                    return Err(Error::Invalid {
                        path: root.to_path_buf(),
                        problem: format!(
                            "no objects of `{name}`, and it is not a category the generator writes here"
                        ),
                    });
                }
            }
        }
    }
    let missing = synthetic
        .iter()
        .flat_map(|&c| (0..generate.instances).map(move |i| (c, i)))
        .filter(|&(c, i)| !is_generated(root, c, i, generate.seed))
        .count();
    if missing > 0 {
        println!(
            "generating {missing} synthetic objects ({} per category of {:?}) into {}",
            generate.instances,
            synthetic.iter().map(|c| c.name()).collect::<Vec<_>>(),
            root.display()
        );
        write_dataset(root, &synthetic, generate.instances, generate.seed)?;
    }
    Ok(missing)
}

/// `data`'s splits, with the objects it left out printed and written to `<run>/skipped-<which>.json`, so that a
/// run over a real collection says what it did not use and why.
fn build_reported(
    config: &RunConfig,
    data: &DatasetConfig,
    which: &str,
) -> crate::Result<SplitDatasets> {
    let (splits, skipped) = data.build_reporting()?;
    if !skipped.is_empty() {
        println!("{which} data: skipped {} objects:", skipped.len());
        for s in &skipped {
            println!("- {}: {}", s.path.display(), s.reason);
        }
    }
    let json = serde_json::to_string_pretty(&skipped).unwrap_or_default();
    write_atomic(
        &config.run_dir().join(format!("skipped-{which}.json")),
        json.as_bytes(),
    )?;
    Ok(splits)
}

/// The tokenizer of a run: loaded when `tokenizer.bpk` exists (and `resume` is off), else pretrained.
pub fn ensure_tokenizer(
    config: &RunConfig,
    device: &Device,
    resume: bool,
) -> crate::Result<(DiscreteVae, TokenizerReport)> {
    let dir = tokenizer_dir(&config.run_dir());
    let path = dir.join(TOKENIZER_FILE);
    if let Some(other) = &config.tokenizer_run
        && !path.exists()
    {
        let source = tokenizer_dir(Path::new(other));
        for file in [TOKENIZER_FILE, REPORT_FILE, "config.json"] {
            let from = source.join(file);
            let bytes = std::fs::read(&from).map_err(|e| Error::io(&from, e))?;
            write_atomic(&dir.join(file), &bytes)?;
        }
    }
    let report_path = dir.join(REPORT_FILE);
    let read_report = || -> crate::Result<TokenizerReport> {
        serde_json::from_str(&crate::error::read_to_string(&report_path)?).map_err(|e| {
            Error::Json {
                path: report_path.clone(),
                message: e.to_string(),
            }
        })
    };
    // An own tokenizer is done once its report carries the floor, the last thing the stage writes: a run killed
    // before that redoes what is missing. A shared one is taken as it is.
    let report = if config.tokenizer_run.is_some() {
        Some(read_report()?)
    } else if finished(&dir, &path, config.tokenizer.num_epochs, resume) {
        read_report().ok().filter(|r| r.cd_l1_floor.is_some())
    } else {
        None
    };
    if let Some(report) = report {
        check_trained_model(&dir, config)?;
        let model = load_tokenizer(&path, &config.tokenizer.model, device)?;
        println!("tokenizer: reusing {}", path.display());
        return Ok((model, report));
    }
    let run_dir = config.run_dir();
    let clock = StageClock::start("tokenizer data");
    let splits = build_reported(config, &config.tokenizer_data, "tokenizer")?;
    let seed = config.tokenizer.seed;
    let train = group_dataset(&splits.train, &config.tokenizer.model, seed);
    let valid = group_dataset(&splits.valid, &config.tokenizer.model, seed.wrapping_add(1));
    let (objects, clouds) = split_sizes(&splits);
    clock.finish(&run_dir, objects, clouds, false)?;
    println!(
        "tokenizer: {} training and {} validation clouds",
        train.items.len(),
        valid.items.len()
    );
    let clock = StageClock::start("tokenizer");
    let (model, mut report) =
        pretrain_tokenizer(&dir, &train, &valid, &config.tokenizer, device, resume)?;
    let trained = distinct_objects(splits.train.samples.iter().chain(&splits.valid.samples));
    let used = train.items.len() + valid.items.len();
    clock.finish(&run_dir, trained, used, resume)?;
    let clock = StageClock::start("tokenizer floor");
    report.cd_l1_floor = Some(validation_floor(config, &splits.valid)?);
    let valid_objects = distinct_objects(splits.valid.samples.iter());
    clock.finish(&run_dir, valid_objects, splits.valid.samples.len(), false)?;
    let json = serde_json::to_string_pretty(&report).unwrap_or_default();
    write_atomic(&dir.join(REPORT_FILE), json.as_bytes())?;
    Ok((model, report))
}

/// A tokenizer reused from `dir` must have been trained with this config's `tokenizer.model`: its own
/// `config.json` says with which, so that a changed size or option is named with its remedy rather than met as a
/// shape mismatch. (`decoder_centre_offsets` `null` and false are the same model.)
fn check_trained_model(dir: &Path, config: &RunConfig) -> crate::Result<()> {
    let path = dir.join("config.json");
    let saved = std::fs::read_to_string(&path)
        .ok()
        .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
        .and_then(|json| serde_json::from_value::<DvaeConfig>(json.get("model")?.clone()).ok());
    // Without a readable record, loading the weights is the only check left.
    let Some(saved) = saved else { return Ok(()) };
    let fields = |model: &DvaeConfig| {
        let mut model = model.clone();
        model.decoder_centre_offsets = Some(model.centre_offsets());
        match serde_json::to_value(&model) {
            Ok(serde_json::Value::Object(fields)) => fields,
            _ => Default::default(),
        }
    };
    let (trained, wanted) = (fields(&saved), fields(&config.tokenizer.model));
    let differ: Vec<String> = wanted
        .iter()
        .filter(|(key, value)| trained.get(*key) != Some(*value))
        .map(|(key, value)| {
            let was = trained.get(key).map_or("nothing".into(), |v| v.to_string());
            format!("{key} {was} (this config: {value})")
        })
        .collect();
    if differ.is_empty() {
        return Ok(());
    }
    let remedy = match &config.tokenizer_run {
        Some(other) => format!(
            "train {other} again with this tokenizer.model, or set these fields to the shared tokenizer's"
        ),
        None => format!(
            "remove {} to train it again, or set these fields back",
            dir.display()
        ),
    };
    Err(Error::Invalid {
        path,
        problem: format!(
            "this tokenizer was trained with {}: {remedy}",
            differ.join(", ")
        ),
    })
}

/// The distinct objects and the clouds of all three splits.
fn split_sizes(splits: &SplitDatasets) -> (usize, usize) {
    let all = || {
        splits
            .train
            .samples
            .iter()
            .chain(&splits.valid.samples)
            .chain(&splits.test.samples)
    };
    (distinct_objects(all()), all().count())
}

/// The Chamfer floor (10⁻³) of the tokenizer's validation objects, as many poses of each as it has validation
/// clouds, with the data's capture and the tokenizer's grouping.
fn validation_floor(config: &RunConfig, valid: &GraphDataset) -> crate::Result<f64> {
    let mut poses: std::collections::BTreeMap<&str, usize> = Default::default();
    for sample in &valid.samples {
        *poses.entry(sample.object_id.as_str()).or_default() += 1;
    }
    let data = &config.tokenizer_data;
    let mut rng = StdRng::seed_from_u64(config.tokenizer.seed ^ 0xf100_u64);
    let mut floor = ChamferFloor::default();
    for (model, _) in data.load_sources()?.models {
        for _ in 0..poses.get(model.object.id()).copied().unwrap_or(0) {
            floor.add(chamfer_floor(
                &model,
                &data.capture,
                &config.tokenizer.model.grouping,
                &mut rng,
            )?);
        }
    }
    Ok(floor.resample / floor.groups.max(1) as f64 * 1e3)
}

/// Writes the run's `config.json`.
pub fn save_run_config(config: &RunConfig) -> crate::Result<()> {
    let dir = config.run_dir();
    write_atomic(&dir.join("config.json"), config.to_string().as_bytes())
}

/// The part data's three splits with their cached ψ.
pub struct PartData {
    pub splits: SplitDatasets,
    pub train: PartEmbeddings,
    pub valid: PartEmbeddings,
    pub test: PartEmbeddings,
    /// ψ of the test split turned by each further angle of `gnn.model.turns` ([`crate::eval::turns`]), in
    /// turn order after the first (none for one reading).
    pub test_turns: Vec<(f64, PartEmbeddings)>,
    /// The same for the validation split, made only on request ([`ensure_part_embeddings_with`]): training
    /// never reads it, and the choices a reading makes (the snaps) are tuned on it.
    pub valid_turns: Vec<(f64, PartEmbeddings)>,
}

/// Which held-out split an evaluation reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HeldOut {
    /// The split the reported figures come from.
    Test,
    /// The split reading choices are tuned on, so that the test split stays unseen.
    Valid,
}

impl HeldOut {
    /// The split's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            HeldOut::Test => "test",
            HeldOut::Valid => "validation",
        }
    }
}

impl PartData {
    /// The test split's readings as the GNN takes them: the split as it stands, then each further turn's.
    pub fn test_views(&self, features: Features) -> Vec<(f64, PartDataset)> {
        self.views(HeldOut::Test, features)
    }

    /// A held-out split's clouds.
    pub fn held_out(&self, split: HeldOut) -> &GraphDataset {
        match split {
            HeldOut::Test => &self.splits.test,
            HeldOut::Valid => &self.splits.valid,
        }
    }

    /// A held-out split's readings as the GNN takes them. The validation split's further turns are there only
    /// when [`ensure_part_embeddings_with`] was asked for them.
    pub fn views(&self, split: HeldOut, features: Features) -> Vec<(f64, PartDataset)> {
        let (psi, turns) = match split {
            HeldOut::Test => (&self.test, &self.test_turns),
            HeldOut::Valid => (&self.valid, &self.valid_turns),
        };
        let data = self.held_out(split);
        std::iter::once((0.0, PartDataset::new(data, psi, features)))
            .chain(turns.iter().map(|(angle, psi)| {
                let turned = turned_dataset(data, *angle);
                (*angle, PartDataset::new(&turned, psi, features))
            }))
            .collect()
    }
}

/// Builds the part data and encodes (or reuses) ψ for each split under `<run>/embeddings/`.
pub fn ensure_part_embeddings(
    config: &RunConfig,
    tokenizer: &DiscreteVae,
    device: &Device,
) -> crate::Result<PartData> {
    ensure_part_embeddings_with(config, tokenizer, device, false)
}

/// [`ensure_part_embeddings`], with the validation split's further turns too when `valid_turns` is set.
pub fn ensure_part_embeddings_with(
    config: &RunConfig,
    tokenizer: &DiscreteVae,
    device: &Device,
    valid_turns: bool,
) -> crate::Result<PartData> {
    let clock = StageClock::start("parts data");
    let mut splits = build_reported(config, &config.parts_data, "parts")?;
    // A run trained at random headings reads a scan at its principal heading, and its held-out clouds are read
    // so too: its figures are then what a scan at any heading gets. Their ψ are cached under their own names.
    let capture = &config.parts_data.capture;
    let principal = capture.reads_at_principal_heading();
    splits.valid = read_as_trained(capture, std::mem::take(&mut splits.valid));
    splits.test = read_as_trained(capture, std::mem::take(&mut splits.test));
    let held = |name: &str| {
        if principal {
            format!("{name}-principal")
        } else {
            name.to_string()
        }
    };
    let (objects, clouds) = split_sizes(&splits);
    // Recorded only with the encoding: an evaluation that reuses the cache leaves the training run's record.
    let loading = clock.stop(objects, clouds, false);
    let pooling = config.pooling.init();
    let dir = config.run_dir().join("embeddings");
    let key = cache_key(
        &tokenizer_dir(&config.run_dir()).join(TOKENIZER_FILE),
        &config.parts_data,
        &pooling,
    )?;
    let model = &config.tokenizer.model;
    let encode = |name: &str, data: &GraphDataset| {
        let group = |d: &GraphDataset| group_dataset(d, model, config.tokenizer.seed).items;
        let path = dir.join(format!("{name}.f32"));
        cached_part_embeddings(&path, key.clone(), tokenizer, &pooling, data, group, device)
    };
    let clock = StageClock::start("part embeddings");
    let (train, a) = encode("train", &splits.train)?;
    let (valid, b) = encode(&held("valid"), &splits.valid)?;
    let (test, c) = encode(&held("test"), &splits.test)?;
    let turns = config.gnn.model.turns.unwrap_or(1);
    let mut d = false;
    let mut turned =
        |name: &str, data: &GraphDataset| -> crate::Result<Vec<(f64, PartEmbeddings)>> {
            let mut out = Vec::new();
            for (k, angle) in turn_angles(turns).into_iter().enumerate().skip(1) {
                let name = format!("{name}-turn{k}of{turns}");
                let (psi, fresh) = encode(&name, &turned_dataset(data, angle))?;
                out.push((angle, psi));
                d |= fresh;
            }
            Ok(out)
        };
    let test_turns = turned(&held("test"), &splits.test)?;
    let valid_turns = if valid_turns {
        turned(&held("valid"), &splits.valid)?
    } else {
        Vec::new()
    };
    if a || b || c || d {
        record(&config.run_dir(), &loading)?;
        clock.finish(&config.run_dir(), objects, clouds, false)?;
    }
    Ok(PartData {
        splits,
        train,
        valid,
        test,
        test_turns,
        valid_turns,
    })
}

/// Trains the GNN on the cached ψ (or loads `<run>/gnn/gnn.bpk`), evaluates the test split and writes
/// `<run>/metrics.json`.
pub fn ensure_gnn(
    config: &RunConfig,
    parts: &PartData,
    device: &Device,
    resume: bool,
) -> crate::Result<DecompositionMetrics> {
    let metrics = ensure_gnn_in(
        config,
        &config.gnn,
        &config.run_dir().join("gnn"),
        parts,
        device,
        resume,
    )?;
    let json = serde_json::to_string_pretty(&metrics).unwrap_or_default();
    write_atomic(&config.run_dir().join("metrics.json"), json.as_bytes())?;
    Ok(metrics)
}

/// One category's share of a run's test split.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CategoryMetrics {
    pub category: String,
    pub objects: usize,
    pub samples: usize,
    #[serde(flatten)]
    pub metrics: DecompositionMetrics,
}

/// `model`'s metrics on each category of `views` (a split's readings, [`accumulate_turned`]), in category
/// order.
pub fn category_metrics(
    model: &GnnModel,
    views: &[(f64, PartDataset)],
    table: Arc<NameTable>,
    device: &Device,
) -> Vec<CategoryMetrics> {
    let Some((_, data)) = views.first() else {
        return Vec::new();
    };
    let mut categories: Vec<&str> = data
        .items
        .iter()
        .map(|i| i.sample.category.as_str())
        .collect();
    categories.sort_unstable();
    categories.dedup();
    categories
        .into_iter()
        .map(|category| {
            let views: Vec<(f64, PartDataset)> = views
                .iter()
                .map(|(angle, view)| {
                    let items = view
                        .items
                        .iter()
                        .filter(|i| i.sample.category == category)
                        .cloned()
                        .collect();
                    (*angle, PartDataset { items })
                })
                .collect();
            let own = &views[0].1.items;
            CategoryMetrics {
                category: category.to_string(),
                objects: distinct_objects(own.iter().map(|i| &i.sample)),
                samples: own.len(),
                metrics: accumulate_turned(model, &views, table.clone(), device).summary(),
            }
        })
        .collect()
}

/// The trained run's test metrics per category, written to `<run>/metrics_by_category.json`.
pub fn ensure_category_metrics(
    config: &RunConfig,
    parts: &PartData,
    device: &Device,
) -> crate::Result<Vec<CategoryMetrics>> {
    let features = features_of(config, &config.gnn)?;
    let table = Arc::new(NameTable::load(Path::new(&config.parts_data.name_table))?);
    let model = load_gnn(
        &config.run_dir().join("gnn").join(GNN_FILE),
        &config.gnn,
        device,
    )?;
    let rows = category_metrics(&model, &parts.test_views(features), table, device);
    let json = serde_json::to_string_pretty(&rows).unwrap_or_default();
    write_atomic(
        &config.run_dir().join("metrics_by_category.json"),
        json.as_bytes(),
    )?;
    Ok(rows)
}

/// The geometric inputs `gnn` asks for; an unsupported size is an error naming the run's config.
pub fn features_of(config: &RunConfig, gnn: &GnnTrainingConfig) -> crate::Result<Features> {
    Features::of(&gnn.model).map_err(|problem| Error::Invalid {
        path: config.run_dir().join("config.json"),
        problem,
    })
}

/// [`ensure_gnn`] for the GNN config `gnn` in the folder `dir` (its own `metrics.json` too): the ablations train
/// several GNNs over one run's ψ.
pub fn ensure_gnn_in(
    config: &RunConfig,
    gnn: &GnnTrainingConfig,
    dir: &Path,
    parts: &PartData,
    device: &Device,
    resume: bool,
) -> crate::Result<DecompositionMetrics> {
    if gnn.model.input_dim != config.tokenizer.model.token_dim {
        return Err(Error::Invalid {
            path: config.run_dir().join("config.json"),
            problem: format!(
                "gnn.model.input_dim is {} but the tokenizer's token_dim is {}",
                gnn.model.input_dim, config.tokenizer.model.token_dim
            ),
        });
    }
    let features = features_of(config, gnn)?;
    let table_path = Path::new(&config.parts_data.name_table);
    let table = Arc::new(NameTable::load(table_path)?);
    // The run keeps its own copy of the name table, so that it loads from anywhere.
    let names = std::fs::read(table_path).map_err(|e| Error::io(table_path, e))?;
    write_atomic(&config.run_dir().join(NAMES_FILE), &names)?;
    let train = PartDataset::new(&parts.splits.train, &parts.train, features);
    let valid = PartDataset::new(&parts.splits.valid, &parts.valid, features);
    let path = dir.join(GNN_FILE);
    let model = if finished(dir, &path, gnn.num_epochs, resume) {
        load_gnn(&path, gnn, device)?
    } else {
        // The main GNN is the stage `gnn`; an ablation's is named by its folder.
        let stage = match dir.strip_prefix(config.run_dir()) {
            Ok(rel) if rel == Path::new("gnn") => "gnn".to_string(),
            Ok(rel) => format!("gnn {}", rel.display()),
            Err(_) => format!("gnn {}", dir.display()),
        };
        let clock = StageClock::start(stage);
        let model = train_gnn(dir, &train, &valid, table.clone(), gnn, device, resume)?;
        let (objects, clouds) = split_sizes(&parts.splits);
        clock.finish(&config.run_dir(), objects, clouds, resume)?;
        model
    };
    // The turned views' ψ follow the run's own turns: an ablation's GNN with other turns reads the split once.
    let views = parts.test_views(features);
    let views = &views[..if gnn.model.turns == config.gnn.model.turns {
        views.len()
    } else {
        1
    }];
    let metrics = accumulate_turned(&model, views, table, device).summary();
    let json = serde_json::to_string_pretty(&metrics).unwrap_or_default();
    write_atomic(&dir.join("metrics.json"), json.as_bytes())?;
    Ok(metrics)
}

/// A trained run read back from its folder: its config (with `run_dir` set to that folder), the tokenizer, the
/// GNN and the run's name table (its own `names.json`, else the config's). A checkpoint that does not fit the
/// config, or a name table of another dimension than the language head, is an error naming the file.
pub struct TrainedRun {
    pub config: RunConfig,
    pub tokenizer: DiscreteVae,
    pub gnn: GnnModel,
    pub names: NameTable,
}

impl TrainedRun {
    pub fn load(run_dir: &Path, device: &Device) -> crate::Result<Self> {
        let mut config = RunConfig::load(&run_dir.join("config.json"))?;
        config.run_dir = run_dir.display().to_string();
        let tokenizer = load_tokenizer(
            &tokenizer_dir(run_dir).join(TOKENIZER_FILE),
            &config.tokenizer.model,
            device,
        )?;
        let gnn = load_gnn(&run_dir.join("gnn").join(GNN_FILE), &config.gnn, device)?;
        let own_names = run_dir.join(NAMES_FILE);
        let names_path = if own_names.exists() {
            own_names
        } else {
            PathBuf::from(&config.parts_data.name_table)
        };
        let names = NameTable::load(&names_path)?;
        if names.dim() != config.gnn.model.lang_dim {
            return Err(Error::Invalid {
                path: names_path,
                problem: format!(
                    "name embeddings have dimension {} but the GNN's language head gives {}",
                    names.dim(),
                    config.gnn.model.lang_dim
                ),
            });
        }
        Ok(Self {
            config,
            tokenizer,
            gnn,
            names,
        })
    }
}
