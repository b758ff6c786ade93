//! Part embeddings ψ, computed once with the frozen tokenizer and cached in the run folder, so that GNN training
//! never runs the tokenizer again. The cache key covers the tokenizer's bytes, the data config, the pooling
//! config and the data files' sizes and times: change any and the cache is rebuilt.

use std::path::Path;

use burn::prelude::*;

use super::tokens::{GroupedCloud, grouped_tensors};
use crate::atomic::write_atomic;
use crate::error::{Error, read_to_string};
use crate::graph::{DatasetConfig, GraphDataset, stable_hash};
use crate::model::dvae::DiscreteVae;
use crate::model::pooling::ChamferPooling;
use crate::progress::bar;

/// ψ for every node of every sample, in sample order.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartEmbeddings {
    /// What produced the embeddings; a cache whose key differs is stale.
    pub key: String,
    pub dim: usize,
    /// [num_samples + 1]: the first node of each sample, then the total.
    pub node_ptr: Vec<usize>,
    /// [total_nodes, dim], row-major.
    #[serde(skip)]
    pub data: Vec<f32>,
}

impl PartEmbeddings {
    /// ψ of sample `i`: [num_nodes, dim].
    pub fn sample(&self, i: usize) -> &[f32] {
        &self.data[self.node_ptr[i] * self.dim..self.node_ptr[i + 1] * self.dim]
    }

    pub fn len(&self) -> usize {
        self.node_ptr.len().saturating_sub(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes `<path>.json` (the index) and `<path>` (little-endian f32), the data first so that an index never
    /// names data that is not there.
    pub fn save(&self, path: &Path) -> crate::Result<()> {
        let bytes: Vec<u8> = self.data.iter().flat_map(|v| v.to_le_bytes()).collect();
        write_atomic(path, &bytes)?;
        let index = serde_json::to_string(self).unwrap_or_default();
        write_atomic(&path.with_extension("json"), index.as_bytes())
    }

    /// Reads a cache written by [`save`](Self::save); `None` when it is absent or its key is not `key`.
    pub fn load(path: &Path, key: &str) -> crate::Result<Option<Self>> {
        let index_path = path.with_extension("json");
        if !index_path.exists() || !path.exists() {
            return Ok(None);
        }
        let mut index: Self =
            serde_json::from_str(&read_to_string(&index_path)?).map_err(|e| Error::Json {
                path: index_path.clone(),
                message: e.to_string(),
            })?;
        if index.key != key {
            return Ok(None);
        }
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let expected = index.node_ptr.last().copied().unwrap_or(0) * index.dim * 4;
        if bytes.len() != expected {
            return Ok(None);
        }
        index.data = bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        Ok(Some(index))
    }
}

/// A fingerprint of every file under `root`: relative path, size and modification time.
pub fn data_fingerprint(root: &Path) -> crate::Result<u64> {
    let mut entries = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))? {
            let entry = entry.map_err(|e| Error::io(&dir, e))?;
            let meta = entry.metadata().map_err(|e| Error::io(entry.path(), e))?;
            if meta.is_dir() {
                stack.push(entry.path());
            } else {
                let modified = meta
                    .modified()
                    .ok()
                    .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                    .map_or(0, |d| d.as_nanos());
                let rel = entry
                    .path()
                    .strip_prefix(root)
                    .unwrap_or(&entry.path())
                    .display()
                    .to_string();
                entries.push(format!("{rel}:{}:{modified}", meta.len()));
            }
        }
    }
    entries.sort();
    let joined = entries.join("\n");
    Ok(stable_hash(&[joined.as_bytes()]))
}

/// The cache key for `data` encoded by the tokenizer in `tokenizer_file` and pooled by `pooling`.
pub fn cache_key(
    tokenizer_file: &Path,
    data: &DatasetConfig,
    pooling: &ChamferPooling,
) -> crate::Result<String> {
    let tokenizer = std::fs::read(tokenizer_file).map_err(|e| Error::io(tokenizer_file, e))?;
    let mut fingerprints = Vec::new();
    for source in data.effective_sources() {
        fingerprints.extend(data_fingerprint(Path::new(&source.root))?.to_le_bytes());
    }
    let pooling = format!("{}:{}", pooling.temperature, pooling.epsilon);
    let hash = stable_hash(&[
        &tokenizer,
        data.to_string().as_bytes(),
        pooling.as_bytes(),
        &fingerprints,
    ]);
    Ok(format!("{hash:016x}"))
}

/// ψ for every sample: group, encode φ with the frozen tokenizer, pool by chamfer distance to each part.
pub fn encode_parts(
    tokenizer: &DiscreteVae,
    pooling: &ChamferPooling,
    grouped: &[GroupedCloud],
    batch_size: usize,
    device: &Device,
    key: String,
) -> PartEmbeddings {
    let dim = tokenizer.token_dim();
    let mut node_ptr = vec![0];
    let mut data = Vec::new();
    let progress = bar(grouped.len() as u64, "part embeddings");
    for chunk in grouped.chunks(batch_size.max(1)) {
        let (phi, _) = tokenizer.encode(&grouped_tensors(chunk, device)); // [b, G, dim]
        for (i, cloud) in chunk.iter().enumerate() {
            let g = cloud.num_groups();
            let phi_i = phi.clone().narrow(0, i, 1).reshape([g, dim]);
            let num_parts = cloud.labels.iter().max().map_or(0, |&l| l as usize + 1);
            let (_, psi) = pooling.forward_host(
                &cloud.points,
                &cloud.labels,
                &cloud.grouping,
                num_parts,
                phi_i,
            );
            data.extend(psi.into_data().try_to_vec_as::<f32>().unwrap_or_default());
            node_ptr.push(node_ptr.last().copied().unwrap_or(0) + num_parts);
            progress.inc(1);
        }
    }
    progress.finish_and_clear();
    PartEmbeddings {
        key,
        dim,
        node_ptr,
        data,
    }
}

/// The cached ψ of `dataset` at `path`, or freshly encoded and cached when the cache is absent or stale, with
/// whether it was encoded. The clouds are grouped only when they have to be encoded.
pub fn cached_part_embeddings(
    path: &Path,
    key: String,
    tokenizer: &DiscreteVae,
    pooling: &ChamferPooling,
    dataset: &GraphDataset,
    group: impl FnOnce(&GraphDataset) -> Vec<GroupedCloud>,
    device: &Device,
) -> crate::Result<(PartEmbeddings, bool)> {
    if let Some(cached) = PartEmbeddings::load(path, &key)?
        && cached.len() == dataset.samples.len()
    {
        return Ok((cached, false));
    }
    let grouped = group(dataset);
    let start = std::time::Instant::now();
    let embeddings = encode_parts(tokenizer, pooling, &grouped, 16, device, key);
    let secs = start.elapsed().as_secs_f64();
    println!(
        "{}: encoded and pooled {} clouds in {secs:.1} s ({:.1} clouds/s)",
        path.display(),
        grouped.len(),
        grouped.len() as f64 / secs.max(1e-9)
    );
    embeddings.save(path)?;
    Ok((embeddings, true))
}

/// One cloud through the frozen tokenizer.
#[derive(Debug, Clone, PartialEq)]
pub struct EncodedCloud {
    /// [G, 3].
    pub centres: Vec<[f32; 3]>,
    /// [G, M, 3]: each group's points in cloud coordinates, flattened by group.
    pub groups: Vec<[f32; 3]>,
    /// [G, token_dim]: φ, the codebook vector of each group's hard token.
    pub phi: Vec<f32>,
    /// [G]: the hard tokens.
    pub tokens: Vec<i64>,
}

/// `encode(cloud) -> (group centres, group points, φ)`: groups `points` (FPS start from `seed`) and encodes them.
pub fn encode_cloud(
    tokenizer: &DiscreteVae,
    config: &crate::model::dvae::DvaeConfig,
    points: &[[f32; 3]],
    seed: u64,
    device: &Device,
) -> EncodedCloud {
    let cloud = GroupedCloud::new(
        points.to_vec(),
        vec![0; points.len()],
        &config.grouping,
        config.neighbours(),
        seed,
    );
    let (phi, tokens) = tokenizer.encode(&grouped_tensors(std::slice::from_ref(&cloud), device));
    EncodedCloud {
        centres: cloud.grouping.centres.clone(),
        groups: cloud
            .grouping
            .members
            .iter()
            .map(|&i| points[i as usize])
            .collect(),
        phi: phi.into_data().try_to_vec_as().unwrap_or_default(),
        tokens: tokens.into_data().try_to_vec_as().unwrap_or_default(),
    }
}

/// [G · M]: each group's point indices.
pub fn members_tensor(cloud: &GroupedCloud, device: &Device) -> Tensor<1, Int> {
    let v: Vec<i64> = cloud.grouping.members.iter().map(|&i| i as i64).collect();
    let n = v.len();
    Tensor::from_data(TensorData::new(v, [n]), device)
}

/// [N, 3].
pub fn cloud_tensor(points: &[[f32; 3]], device: &Device) -> Tensor<2> {
    let flat: Vec<f32> = points.iter().flatten().copied().collect();
    Tensor::from_data(TensorData::new(flat, [points.len(), 3]), device)
}

/// [N].
pub fn labels_tensor(labels: &[u32], device: &Device) -> Tensor<1, Int> {
    let v: Vec<i64> = labels.iter().map(|&l| l as i64).collect();
    Tensor::from_data(TensorData::new(v, [labels.len()]), device)
}
