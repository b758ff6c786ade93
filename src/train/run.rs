//! A whole run from one config: data, then the tokenizer, then the cached part embeddings.

use std::path::{Path, PathBuf};

use burn::prelude::*;

use super::dvae::{
    REPORT_FILE, TOKENIZER_FILE, TokenizerReport, TokenizerTrainingConfig, group_dataset,
    load_tokenizer, pretrain_tokenizer, tokenizer_dir,
};
use super::embeddings::{PartEmbeddings, cache_key, cached_part_embeddings};
use super::gnn::{GNN_FILE, GnnTrainingConfig, PartDataset, evaluate_gnn, load_gnn, train_gnn};
use crate::asset::object_dirs;
use crate::asset::synthetic::{Category, write_dataset};
use crate::atomic::write_atomic;
use crate::error::Error;
use crate::eval::metrics::DecompositionMetrics;
use crate::graph::DatasetConfig;
use crate::graph::NameTable;
use crate::graph::{GraphDataset, SplitDatasets};
use crate::model::dvae::DiscreteVae;
use crate::model::pooling::PoolingConfig;
use std::sync::Arc;

/// The configuration `train` runs with no arguments; the same text is `configs/default.json`.
pub const DEFAULT_CONFIG: &str = include_str!("../../configs/default.json");

#[derive(Config, Debug)]
pub struct GenerateConfig {
    /// Synthetic instances per category, written into the data root when it holds no objects.
    #[config(default = 100)]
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
    /// The tokenizer's clouds: K poses per training instance (the paper: 10).
    #[config(default = "DatasetConfig::new()")]
    pub tokenizer_data: DatasetConfig,
    #[config(default = "TokenizerTrainingConfig::new()")]
    pub tokenizer: TokenizerTrainingConfig,
    /// The samples whose part embeddings ψ are cached for the GNN (the paper: 100 poses per instance).
    #[config(default = "DatasetConfig::new().with_poses_per_instance(20)")]
    pub parts_data: DatasetConfig,
    #[config(default = "PoolingConfig::new()")]
    pub pooling: PoolingConfig,
    /// The message-passing network; `model.input_dim` must equal the tokenizer's `token_dim`.
    #[config(default = "GnnTrainingConfig::new()")]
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

/// Generates the synthetic categories named in the data config into its root when the root holds no object.
pub fn ensure_data(data: &DatasetConfig, generate: &GenerateConfig) -> crate::Result<()> {
    let root = Path::new(&data.root);
    if root.is_dir() && !object_dirs(root)?.is_empty() {
        return Ok(());
    }
    let categories = data
        .categories
        .iter()
        .map(|c| {
            Category::parse(c).ok_or_else(|| Error::Invalid {
                path: root.to_path_buf(),
                problem: format!("no objects, and `{c}` is not a category the generator knows"),
            })
        })
        .collect::<crate::Result<Vec<_>>>()?;
    println!(
        "generating {} instances of {:?} into {}",
        generate.instances,
        data.categories,
        root.display()
    );
    write_dataset(root, &categories, generate.instances, generate.seed)?;
    Ok(())
}

/// The tokenizer of a run: loaded when `tokenizer.bpk` exists (and `resume` is off), else pretrained.
pub fn ensure_tokenizer(
    config: &RunConfig,
    device: &Device,
    resume: bool,
) -> crate::Result<(DiscreteVae, TokenizerReport)> {
    let dir = tokenizer_dir(&config.run_dir());
    let path = dir.join(TOKENIZER_FILE);
    if path.exists() && !resume {
        let model = load_tokenizer(&path, &config.tokenizer.model, device)?;
        let report_path = dir.join(REPORT_FILE);
        let report =
            serde_json::from_str(&crate::error::read_to_string(&report_path)?).map_err(|e| {
                Error::Json {
                    path: report_path,
                    message: e.to_string(),
                }
            })?;
        println!("tokenizer: reusing {}", path.display());
        return Ok((model, report));
    }
    let splits = config.tokenizer_data.build()?;
    let seed = config.tokenizer.seed;
    let train = group_dataset(&splits.train, &config.tokenizer.model, seed);
    let valid = group_dataset(&splits.valid, &config.tokenizer.model, seed.wrapping_add(1));
    println!(
        "tokenizer: {} training and {} validation clouds",
        train.items.len(),
        valid.items.len()
    );
    pretrain_tokenizer(&dir, &train, &valid, &config.tokenizer, device, resume)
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
}

/// Builds the part data and encodes (or reuses) ψ for each split under `<run>/embeddings/`.
pub fn ensure_part_embeddings(
    config: &RunConfig,
    tokenizer: &DiscreteVae,
    device: &Device,
) -> crate::Result<PartData> {
    let splits = config.parts_data.build()?;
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
    let train = encode("train", &splits.train)?;
    let valid = encode("valid", &splits.valid)?;
    let test = encode("test", &splits.test)?;
    Ok(PartData {
        splits,
        train,
        valid,
        test,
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
    if config.gnn.model.input_dim != config.tokenizer.model.token_dim {
        return Err(Error::Invalid {
            path: config.run_dir().join("config.json"),
            problem: format!(
                "gnn.model.input_dim is {} but the tokenizer's token_dim is {}",
                config.gnn.model.input_dim, config.tokenizer.model.token_dim
            ),
        });
    }
    let table = Arc::new(NameTable::load(Path::new(&config.parts_data.name_table))?);
    let dir = config.run_dir().join("gnn");
    let train = PartDataset::new(&parts.splits.train, &parts.train);
    let valid = PartDataset::new(&parts.splits.valid, &parts.valid);
    let test = PartDataset::new(&parts.splits.test, &parts.test);
    let path = dir.join(GNN_FILE);
    let model = if path.exists() && !resume {
        load_gnn(&path, &config.gnn, device)?
    } else {
        train_gnn(
            &dir,
            &train,
            &valid,
            table.clone(),
            &config.gnn,
            device,
            resume,
        )?
    };
    let metrics = evaluate_gnn(&model, &test, table, device);
    let json = serde_json::to_string_pretty(&metrics).unwrap_or_default();
    write_atomic(&config.run_dir().join("metrics.json"), json.as_bytes())?;
    Ok(metrics)
}
