//! The name table: part names and their language embeddings, the targets X^{p_i} of L_lang.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result, read_to_string};

/// The table shipped in the repository (all-MiniLM-L6-v2 embeddings of 113 PartNet-Mobility part names).
pub const DEFAULT_NAME_TABLE: &str = "datasets/part_name_embeddings.json";

#[derive(serde::Deserialize)]
struct NameTableFile {
    dim: usize,
    #[serde(default)]
    model: String,
    names: BTreeMap<String, Vec<f32>>,
}

/// Part names in sorted order, each with an embedding of `dim` floats.
#[derive(Debug, Clone)]
pub struct NameTable {
    path: PathBuf,
    model: String,
    dim: usize,
    names: Vec<String>,
    /// [num_names, dim], row-major.
    embeddings: Vec<f32>,
    /// Each embedding's Euclidean norm, so that a cosine against every name takes one dot product per name.
    norms: Vec<f32>,
    index: HashMap<String, usize>,
}

impl NameTable {
    /// Reads a table in the format of `part_name_embeddings.json`: `{"dim": D, "names": {name: [D floats]}}`.
    pub fn load(path: &Path) -> Result<Self> {
        let file: NameTableFile =
            serde_json::from_str(&read_to_string(path)?).map_err(|e| Error::Json {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        let invalid = |problem: String| Error::Invalid {
            path: path.to_path_buf(),
            problem,
        };
        if file.names.is_empty() || file.dim == 0 {
            return Err(invalid("the table holds no names".into()));
        }
        let mut names = Vec::with_capacity(file.names.len());
        let mut embeddings = Vec::with_capacity(file.names.len() * file.dim);
        for (name, vector) in file.names {
            if vector.len() != file.dim {
                return Err(invalid(format!(
                    "name `{name}` has {} values, not dim = {}",
                    vector.len(),
                    file.dim
                )));
            }
            if !vector.iter().all(|v| v.is_finite()) {
                return Err(invalid(format!("name `{name}` has a non-finite value")));
            }
            names.push(name);
            embeddings.extend(vector);
        }
        let index = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        let norms = embeddings
            .chunks(file.dim)
            .map(|e| dot(e, e).sqrt())
            .collect();
        Ok(Self {
            path: path.to_path_buf(),
            model: file.model,
            dim: file.dim,
            names,
            embeddings,
            norms,
            index,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
    pub fn model(&self) -> &str {
        &self.model
    }
    pub fn dim(&self) -> usize {
        self.dim
    }
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Index of `name`; `object` is named in the error when it is missing.
    pub fn lookup(&self, name: &str, object: &Path) -> Result<usize> {
        self.index
            .get(name)
            .copied()
            .ok_or_else(|| Error::MissingName {
                table: self.path.clone(),
                name: name.to_string(),
                object: object.to_path_buf(),
            })
    }

    pub fn contains(&self, name: &str) -> bool {
        self.index.contains_key(name)
    }

    /// Embedding row `i`: [dim].
    /// The entry nearest to `x` by cosine, with that cosine; among `candidates` (row indices) when given.
    pub fn nearest_among(&self, x: &[f32], candidates: Option<&[usize]>) -> (usize, f32) {
        let all: Vec<usize>;
        let rows = match candidates {
            Some(c) => c,
            None => {
                all = (0..self.names.len()).collect();
                &all
            }
        };
        let norm = dot(x, x).sqrt();
        rows.iter()
            .map(|&r| {
                let similarity = dot(x, self.embedding(r)) / (norm * self.norms[r]).max(1e-12);
                (r, similarity)
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f32::NAN))
    }

    /// The name nearest to `x` by cosine over the whole table, and the cosine.
    pub fn nearest(&self, x: &[f32]) -> (&str, f32) {
        let (row, similarity) = self.nearest_among(x, None);
        (self.names.get(row).map_or("", |n| n.as_str()), similarity)
    }

    pub fn embedding(&self, i: usize) -> &[f32] {
        &self.embeddings[i * self.dim..(i + 1) * self.dim]
    }
}

/// Cosine similarity; 0-length vectors give 0.
pub fn cosine(a: &[f32], b: &[f32]) -> f32 {
    dot(a, b) / (dot(a, a).sqrt() * dot(b, b).sqrt()).max(1e-12)
}

/// Σ aᵢbᵢ over the shorter of the two, in eight running sums: one running sum waits on each add in turn,
/// which made naming four parts against the table's 113 names take a millisecond.
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    const LANES: usize = 8;
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let body = n - n % LANES;
    let mut sums = [0.0f32; LANES];
    for (a, b) in a[..body]
        .chunks_exact(LANES)
        .zip(b[..body].chunks_exact(LANES))
    {
        for l in 0..LANES {
            sums[l] += a[l] * b[l];
        }
    }
    let tail: f32 = a[body..].iter().zip(&b[body..]).map(|(x, y)| x * y).sum();
    sums.iter().sum::<f32>() + tail
}
