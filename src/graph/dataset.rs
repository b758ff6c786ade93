//! Splits by instance and the Burn dataset of graph samples.

use burn::config::Config;
use burn::data::dataset::{Dataset, DatasetError};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;

use super::names::DEFAULT_NAME_TABLE;
use super::sample::GraphSample;
use crate::asset::{load_geometry, load_object, object_dirs};
use crate::cloud::{CaptureConfig, SurfaceModel, sample_state_closed};

use crate::graph::NameTable;
use crate::progress::bar;

/// One folder of objects a run's data is drawn from. Every field but `root` may be left out of a config.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DataSource {
    /// What `train --source-root NAME=PATH` calls this source, to point it at another folder (a full
    /// PartNet-Mobility download, say) without editing the config.
    #[serde(default)]
    pub name: String,
    /// Folder of object folders in the PartNet-Mobility format.
    pub root: String,
    /// Categories kept, in either spelling (`storage_furniture` or `StorageFurniture`); empty keeps all.
    #[serde(default)]
    pub categories: Vec<String>,
    /// K for this source's objects; the data config's `poses_per_instance` when absent.
    #[serde(default)]
    pub poses_per_instance: Option<usize>,
    /// Whether the generator writes the missing instances of its synthetic categories into `root`. Off for a
    /// folder of real objects, which is only read.
    #[serde(default)]
    pub synthetic: bool,
    /// Whether every object of this source goes to the training split, so that added data (synthetic objects
    /// beside real ones) leaves the other sources' validation and test objects, and so their metrics, as they
    /// were. Off by default.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub train_only: bool,
    /// The share of poses in which each joint, on its own draw, sits at its lower limit (closed: a shut door,
    /// a latched lever) instead of anywhere in its range. Uniform draws make a shut door as rare as any other
    /// state, where a robot mostly meets doors shut. Absent: 0, every state uniform.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closed_share: Option<f64>,
}

impl DataSource {
    /// Every object of `root`, read only, at the data config's poses.
    pub fn new(root: impl Into<String>) -> Self {
        Self {
            name: String::new(),
            root: root.into(),
            categories: Vec::new(),
            poses_per_instance: None,
            synthetic: false,
            train_only: false,
            closed_share: None,
        }
    }
    pub fn with_name(self, name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            ..self
        }
    }
    pub fn with_categories(self, categories: Vec<String>) -> Self {
        Self { categories, ..self }
    }
    pub fn with_poses_per_instance(self, poses: usize) -> Self {
        Self {
            poses_per_instance: Some(poses),
            ..self
        }
    }
    pub fn with_synthetic(self, synthetic: bool) -> Self {
        Self { synthetic, ..self }
    }
    pub fn with_train_only(self, train_only: bool) -> Self {
        Self { train_only, ..self }
    }
    pub fn with_closed_share(self, share: f64) -> Self {
        Self {
            closed_share: Some(share),
            ..self
        }
    }

    /// Loads every object of `root` in the selected categories, sorted by folder name, each with this source's
    /// poses (`default_poses` when it sets none). An object that does not load is skipped and listed with the
    /// reason; only a folder that cannot be read is an error.
    pub fn load(&self, default_poses: usize) -> crate::Result<LoadedModels> {
        let poses = self.poses_per_instance.unwrap_or(default_poses);
        let closed_share = self.closed_share.unwrap_or(0.0);
        if !(0.0..=1.0).contains(&closed_share) {
            return Err(crate::Error::Invalid {
                path: std::path::PathBuf::from(&self.root),
                problem: format!(
                    "this source's closed_share is {closed_share}, not a share in [0, 1]"
                ),
            });
        }
        let (mut models, mut skipped) = (Vec::new(), Vec::new());
        for dir in object_dirs(std::path::Path::new(&self.root))? {
            let loaded = load_object(&dir).and_then(|object| {
                if !category_selected(object.category(), &self.categories) {
                    return Ok(None);
                }
                let meshes = load_geometry(&object)?;
                SurfaceModel::new(object, meshes).map(Some)
            });
            match loaded {
                Ok(Some(model)) => models.push((model, poses)),
                Ok(None) => {}
                Err(e) => skipped.push(SkippedObject {
                    path: dir,
                    reason: e.to_string(),
                }),
            }
        }
        let train_only = vec![self.train_only; models.len()];
        let closed_share = vec![closed_share; models.len()];
        Ok(LoadedModels {
            models,
            train_only,
            closed_share,
            skipped,
        })
    }
}

/// An object of a data folder that could not be used, and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SkippedObject {
    pub path: std::path::PathBuf,
    pub reason: String,
}

#[derive(Config, Debug)]
pub struct DatasetConfig {
    /// Folder of object folders in the PartNet-Mobility format: the one source of a config without `sources`.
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
    /// Several folders, each with its own categories and poses, in place of `root` and `categories` (for
    /// example the real objects of `../shared/partnet-mobility` beside synthetic ones). Absent: `root` alone,
    /// so configs written before sources existed read as they did.
    #[config(default = "None")]
    pub sources: Option<Vec<DataSource>>,
}

/// One object's samples, and whether its source keeps it in training.
pub struct SampledObject {
    pub model: SurfaceModel,
    pub samples: Vec<GraphSample>,
    pub train_only: bool,
}

/// The objects of a data config, each with its number of poses, and those that could not be used.
pub struct LoadedModels {
    pub models: Vec<(SurfaceModel, usize)>,
    /// Per model: whether its source puts it in the training split whatever the fractions.
    pub train_only: Vec<bool>,
    /// Per model: its source's [`DataSource::closed_share`].
    pub closed_share: Vec<f64>,
    pub skipped: Vec<SkippedObject>,
}

impl LoadedModels {
    /// Every object's samples, in object order, with whether it is train-only. An object of which some pose
    /// gives no sample (a part name the table lacks, a capture that fails) joins the skipped ones, named by its
    /// folder, with that pose's error.
    pub fn sample(
        self,
        capture: &CaptureConfig,
        seed: u64,
        table: &NameTable,
    ) -> (Vec<SampledObject>, Vec<SkippedObject>) {
        let Self {
            models,
            train_only,
            closed_share,
            mut skipped,
        } = self;
        let each: Vec<(&SurfaceModel, usize, f64)> = models
            .iter()
            .zip(&closed_share)
            .map(|((m, k), &c)| (m, *k, c))
            .collect();
        let (samples, failed) = GraphDataset::build_each(&each, capture, seed, table);
        let mut kept = Vec::new();
        let each = models.into_iter().zip(train_only).zip(samples).zip(failed);
        for ((((model, _), train_only), samples), failure) in each {
            match failure {
                Some(e) => {
                    let source = model.object.source();
                    skipped.push(SkippedObject {
                        path: source.parent().unwrap_or(source).to_path_buf(),
                        reason: e.to_string(),
                    });
                }
                None => kept.push(SampledObject {
                    model,
                    samples,
                    train_only,
                }),
            }
        }
        (kept, skipped)
    }
}

impl DatasetConfig {
    /// The folders the data comes from: `sources`, or the one source `root` with `categories`, which the
    /// generator fills.
    pub fn effective_sources(&self) -> Vec<DataSource> {
        if let Some(sources) = self.sources.as_ref().filter(|s| !s.is_empty()) {
            return sources.clone();
        }
        vec![
            DataSource::new(self.root.clone())
                .with_categories(self.categories.clone())
                .with_synthetic(true),
        ]
    }

    /// Points every source named `name` at `root` instead; returns how many it changed.
    pub fn set_source_root(&mut self, name: &str, root: &str) -> usize {
        let mut changed = 0;
        let sources = self.sources.iter_mut().flatten();
        for source in sources.filter(|s| s.name == name) {
            source.root = root.to_string();
            changed += 1;
        }
        changed
    }

    /// Loads every object of every source in the selected categories, each source sorted by folder name. An
    /// object that does not load is skipped and listed with the reason; a source that cannot be read at all, or
    /// a config that yields no object, is an error.
    pub fn load_sources(&self) -> crate::Result<LoadedModels> {
        let sources = self.effective_sources();
        let (mut models, mut train_only, mut skipped) = (Vec::new(), Vec::new(), Vec::new());
        let mut closed_share = Vec::new();
        for source in &sources {
            let loaded = source.load(self.poses_per_instance)?;
            models.extend(loaded.models);
            train_only.extend(loaded.train_only);
            closed_share.extend(loaded.closed_share);
            skipped.extend(loaded.skipped);
        }
        if models.is_empty() {
            let listed: Vec<String> = sources
                .iter()
                .map(|s| format!("{} {:?}", s.root, s.categories))
                .collect();
            return Err(crate::Error::Invalid {
                path: std::path::PathBuf::from(&sources[0].root),
                problem: format!("no usable object in {}", listed.join(", ")),
            });
        }
        Ok(LoadedModels {
            models,
            train_only,
            closed_share,
            skipped,
        })
    }

    /// The usable objects of every source, sorted by folder name within each.
    pub fn load_models(&self) -> crate::Result<Vec<SurfaceModel>> {
        Ok(self
            .load_sources()?
            .models
            .into_iter()
            .map(|(m, _)| m)
            .collect())
    }

    /// The train, valid and test datasets: instances split per category, K poses each.
    pub fn build(&self) -> crate::Result<SplitDatasets> {
        self.build_reporting().map(|(splits, _)| splits)
    }

    /// [`build`](Self::build), and the objects left out: those that do not load, and those of which some pose
    /// gives no sample (a part name the table lacks, a capture that fails). The splits are drawn over the
    /// objects that remain, but for those of train-only sources, which all train and leave the others' splits
    /// as they would be without them.
    pub fn build_reporting(&self) -> crate::Result<(SplitDatasets, Vec<SkippedObject>)> {
        let table = NameTable::load(std::path::Path::new(&self.name_table))?;
        let (kept, skipped) = self
            .load_sources()?
            .sample(&self.capture, self.seed, &table);
        let instances: Vec<(String, String)> = kept
            .iter()
            .filter(|o| !o.train_only)
            .map(|o| {
                let object = &o.model.object;
                (object.id().to_string(), object.category().to_string())
            })
            .collect();
        let mut drawn = split_instances(
            &instances,
            self.seed,
            self.valid_fraction,
            self.test_fraction,
        )
        .into_iter();
        let splits: Vec<Split> = kept
            .iter()
            .map(|o| match o.train_only {
                true => Split::Train,
                false => drawn.next().unwrap_or(Split::Train),
            })
            .collect();
        let mut datasets = SplitDatasets {
            train: GraphDataset::default(),
            valid: GraphDataset::default(),
            test: GraphDataset::default(),
        };
        for (SampledObject { samples, .. }, split) in kept.into_iter().zip(splits) {
            let dataset = match split {
                Split::Train => &mut datasets.train,
                Split::Valid => &mut datasets.valid,
                Split::Test => &mut datasets.test,
            };
            dataset.samples.extend(samples);
        }
        Ok((datasets, skipped))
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
    /// on the thread count. The first failure, in model and pose order, is the error.
    pub fn build(
        models: &[&SurfaceModel],
        poses_per_instance: usize,
        capture: &CaptureConfig,
        seed: u64,
        table: &NameTable,
    ) -> crate::Result<Self> {
        let each: Vec<(&SurfaceModel, usize, f64)> = models
            .iter()
            .map(|&m| (m, poses_per_instance, 0.0))
            .collect();
        let (samples, failed) = Self::build_each(&each, capture, seed, table);
        if let Some(e) = failed.into_iter().flatten().next() {
            return Err(e);
        }
        Ok(Self {
            samples: samples.into_iter().flatten().collect(),
        })
    }

    /// Each model's samples, K of its own per model at its own closed share ([`DataSource::closed_share`]),
    /// and each model's first error: for objects of which some may fail, where one failure leaves out that
    /// object alone.
    pub fn build_each(
        models: &[(&SurfaceModel, usize, f64)],
        capture: &CaptureConfig,
        seed: u64,
        table: &NameTable,
    ) -> (Vec<Vec<GraphSample>>, Vec<Option<crate::Error>>) {
        let jobs: Vec<(usize, usize)> = (0..models.len())
            .flat_map(|m| (0..models[m].1).map(move |p| (m, p)))
            .collect();
        let progress = bar(jobs.len() as u64, "graph samples");
        let results: Vec<crate::Result<GraphSample>> = crate::parallel::map(&jobs, |&(m, pose)| {
            let (model, _, closed_share) = models[m];
            let result = sample_of(model, pose, closed_share, capture, seed, table);
            progress.inc(1);
            result
        });
        progress.finish_and_clear();
        let mut samples: Vec<Vec<GraphSample>> = vec![Vec::new(); models.len()];
        let mut failed: Vec<Option<crate::Error>> = (0..models.len()).map(|_| None).collect();
        for (&(m, _), result) in jobs.iter().zip(results) {
            match result {
                Ok(sample) => samples[m].push(sample),
                Err(e) => {
                    failed[m].get_or_insert(e);
                }
            }
        }
        (samples, failed)
    }
}

/// How many distinct objects `samples` come from.
pub fn distinct_objects<'a>(samples: impl Iterator<Item = &'a GraphSample>) -> usize {
    let mut ids: Vec<&str> = samples.map(|s| s.object_id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    ids.len()
}

/// Pose `pose` of `model`: a joint state drawn within limits (each joint closed at `closed_share`) and one
/// labeled cloud, from the pose's own seeded generator.
fn sample_of(
    model: &SurfaceModel,
    pose: usize,
    closed_share: f64,
    capture: &CaptureConfig,
    seed: u64,
    table: &NameTable,
) -> crate::Result<GraphSample> {
    let mut rng = pose_rng(seed, model.object.id(), pose);
    let q = sample_state_closed(&model.object, closed_share, &mut rng);
    let cloud = model.capture(&q, capture, &mut rng)?;
    let sample = GraphSample::new(model, cloud, &q, table)?;
    Ok(GraphSample { pose, ..sample })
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
