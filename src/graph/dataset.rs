//! Splits by instance and the Burn dataset of graph samples.

use burn::config::Config;
use burn::data::dataset::{Dataset, DatasetError};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;

use super::names::DEFAULT_NAME_TABLE;
use super::sample::GraphSample;
use crate::asset::{load_geometry, load_object, object_dirs};
use crate::cloud::{CaptureConfig, SurfaceModel, sample_state};

use crate::graph::NameTable;
use crate::progress::bar;

#[derive(Config, Debug)]
pub struct DatasetConfig {
    /// Folder of object folders in the PartNet-Mobility format.
    #[config(default = "String::from(\"datasets/synthetic\")")]
    pub root: String,
    /// Categories kept, in either spelling (`storage_furniture` or `StorageFurniture`); empty keeps all.
    #[config(default = "vec![String::from(\"storage_furniture\")]")]
    pub categories: Vec<String>,
    /// K: joint states drawn per instance (the paper: 10 for the tokenizer, 100 for the GNN).
    #[config(default = 10)]
    pub poses_per_instance: usize,
    #[config(default = "CaptureConfig::new()")]
    pub capture: CaptureConfig,
    #[config(default = 0)]
    pub seed: u64,
    #[config(default = 0.1)]
    pub valid_fraction: f64,
    #[config(default = 0.2)]
    pub test_fraction: f64,
    /// A name table in the format of `datasets/part_name_embeddings.json`.
    #[config(default = "String::from(DEFAULT_NAME_TABLE)")]
    pub name_table: String,
}

impl DatasetConfig {
    /// Loads every object under `root` in the selected categories, sorted by folder name.
    pub fn load_models(&self) -> crate::Result<Vec<SurfaceModel>> {
        let root = std::path::Path::new(&self.root);
        let mut models = Vec::new();
        for dir in object_dirs(root)? {
            let object = load_object(&dir)?;
            if category_selected(object.category(), &self.categories) {
                let meshes = load_geometry(&object)?;
                models.push(SurfaceModel::new(object, meshes)?);
            }
        }
        if models.is_empty() {
            return Err(crate::Error::Invalid {
                path: root.to_path_buf(),
                problem: format!("no object of categories {:?}", self.categories),
            });
        }
        Ok(models)
    }

    /// The train, valid and test datasets: instances split per category, K poses each.
    pub fn build(&self) -> crate::Result<SplitDatasets> {
        let table = NameTable::load(std::path::Path::new(&self.name_table))?;
        let models = self.load_models()?;
        let instances: Vec<(String, String)> = models
            .iter()
            .map(|m| (m.object.id().to_string(), m.object.category().to_string()))
            .collect();
        let splits = split_instances(
            &instances,
            self.seed,
            self.valid_fraction,
            self.test_fraction,
        );
        let build = |which: Split| {
            let chosen: Vec<&SurfaceModel> = models
                .iter()
                .zip(&splits)
                .filter(|&(_, &s)| s == which)
                .map(|(m, _)| m)
                .collect();
            GraphDataset::build(
                &chosen,
                self.poses_per_instance,
                &self.capture,
                self.seed,
                &table,
            )
        };
        Ok(SplitDatasets {
            train: build(Split::Train)?,
            valid: build(Split::Valid)?,
            test: build(Split::Test)?,
        })
    }
}

/// The three datasets of one configuration.
#[derive(Debug, Clone)]
pub struct SplitDatasets {
    pub train: GraphDataset,
    pub valid: GraphDataset,
    pub test: GraphDataset,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    Train,
    Valid,
    Test,
}

/// Lower-case letters and digits only, so that `storage_furniture` and `StorageFurniture` compare equal.
pub fn category_key(name: &str) -> String {
    name.chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .map(|c| c.to_ascii_lowercase())
        .collect()
}

/// Whether `category` is among `wanted` (all when `wanted` is empty).
pub fn category_selected(category: &str, wanted: &[String]) -> bool {
    wanted.is_empty()
        || wanted
            .iter()
            .any(|w| category_key(w) == category_key(category))
}

/// FNV-1a: a hash that stays the same across Rust releases, so that splits and poses are reproducible.
pub fn stable_hash(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for part in parts {
        for &b in part.iter().chain(&[0xff]) {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    h
}

/// Assigns each instance a split. Instances are shuffled within each category by a generator seeded from `seed`
/// and the category, then cut by the fractions: all poses of one instance share its split.
///
/// `instances` holds (id, category); the result is in the same order.
pub fn split_instances(
    instances: &[(String, String)],
    seed: u64,
    valid_fraction: f64,
    test_fraction: f64,
) -> Vec<Split> {
    let mut splits = vec![Split::Train; instances.len()];
    let mut categories: Vec<String> = instances.iter().map(|(_, c)| category_key(c)).collect();
    categories.sort();
    categories.dedup();
    for category in categories {
        let mut members: Vec<usize> = (0..instances.len())
            .filter(|&i| category_key(&instances[i].1) == category)
            .collect();
        members.sort_by(|&a, &b| instances[a].0.cmp(&instances[b].0));
        let mut rng =
            StdRng::seed_from_u64(stable_hash(&[&seed.to_le_bytes(), category.as_bytes()]));
        members.shuffle(&mut rng);
        let n = members.len();
        let n_test = (n as f64 * test_fraction).round() as usize;
        let n_valid = ((n as f64 * valid_fraction).round() as usize).min(n - n_test);
        for (rank, &i) in members.iter().enumerate() {
            splits[i] = if rank < n_test {
                Split::Test
            } else if rank < n_test + n_valid {
                Split::Valid
            } else {
                Split::Train
            };
        }
    }
    splits
}

/// The random generator for pose `pose` of instance `id`, independent of the order samples are built in.
pub fn pose_rng(seed: u64, id: &str, pose: usize) -> StdRng {
    StdRng::seed_from_u64(stable_hash(&[
        &seed.to_le_bytes(),
        id.as_bytes(),
        &pose.to_le_bytes(),
    ]))
}

/// Graph samples held in memory.
#[derive(Debug, Clone, Default)]
pub struct GraphDataset {
    pub samples: Vec<GraphSample>,
}

impl GraphDataset {
    /// K samples per model: joint states drawn uniformly within limits, one labeled cloud each. The work is
    /// spread over the machine's cores; every sample has its own seeded generator, so the result does not depend
    /// on the thread count.
    pub fn build(
        models: &[&SurfaceModel],
        poses_per_instance: usize,
        capture: &CaptureConfig,
        seed: u64,
        table: &NameTable,
    ) -> crate::Result<Self> {
        let jobs: Vec<(usize, usize)> = (0..models.len())
            .flat_map(|m| (0..poses_per_instance).map(move |p| (m, p)))
            .collect();
        let progress = bar(jobs.len() as u64, "graph samples");
        let samples = crate::parallel::try_map(&jobs, |&(m, pose)| {
            let model = models[m];
            let mut rng = pose_rng(seed, model.object.id(), pose);
            let q = sample_state(&model.object, &mut rng);
            let cloud = model.capture(&q, capture, &mut rng)?;
            progress.inc(1);
            let sample = GraphSample::new(model, cloud, &q, table)?;
            Ok(GraphSample { pose, ..sample })
        })?;
        progress.finish_and_clear();
        Ok(Self { samples })
    }
}

/// Item `index` of an in-memory dataset, or an error naming the index and the size.
pub fn item_at<T: Clone>(items: &[T], index: usize) -> std::result::Result<T, DatasetError> {
    items.get(index).cloned().ok_or_else(|| {
        DatasetError::new(std::io::Error::other(format!(
            "index {index} is past the {} items",
            items.len()
        )))
    })
}

impl Dataset<GraphSample> for GraphDataset {
    fn get(&self, index: usize) -> std::result::Result<GraphSample, DatasetError> {
        item_at(&self.samples, index)
    }

    fn len(&self) -> usize {
        self.samples.len()
    }
}
