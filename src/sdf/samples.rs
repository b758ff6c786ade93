//! SDF samples of one object in one joint state, DeepSDF's recipe: surface points displaced by Gaussian noise at
//! two scales, plus points uniform in the padded bounding box, each with its signed distance. Cached on disk.

use std::path::{Path, PathBuf};

use burn::config::Config;
use nalgebra::{Isometry3, Point3};
use rand::RngExt;

use super::distance::point_triangle_sq_distance;
use super::winding::winding_number;
use crate::asset::TriMesh;
use crate::atomic::write_atomic;
use crate::cloud::{SurfaceModel, SurfaceSampler, forward_kinematics};

#[derive(Config, Debug)]
pub struct SdfSamplesConfig {
    /// Surface points displaced by Gaussian noise, half at each of `sigma`'s two scales.
    #[config(default = 8000)]
    pub near_surface: usize,
    /// The noise's standard deviations, in units of the mesh's bounding radius. DeepSDF's variances 0.0025 and
    /// 0.00025 in the unit sphere.
    #[config(default = "(0.05, 0.0158)")]
    pub sigma: (f64, f64),
    /// Points uniform in the bounding box grown by `padding` times its half-diagonal on every side.
    #[config(default = 2000)]
    pub uniform: usize,
    #[config(default = 0.1)]
    pub padding: f64,
}

/// An object's triangles in one joint state, in object coordinates.
#[derive(Debug, Clone)]
pub struct PosedMesh {
    /// The object's file, named in errors; a placeholder for a mesh built in memory.
    source: PathBuf,
    mesh: TriMesh,
    sampler: SurfaceSampler,
    triangles: Vec<[Point3<f64>; 3]>,
}

impl PosedMesh {
    /// Every part's link mesh moved to where joint state `q` puts it.
    pub fn new(model: &SurfaceModel, q: &[f64]) -> Self {
        let poses = forward_kinematics(&model.object, q);
        let mut mesh = TriMesh {
            vertices: Vec::new(),
            triangles: Vec::new(),
        };
        for part in &model.parts.parts {
            let link = &model.meshes[part.link];
            let offset = mesh.vertices.len() as u32;
            mesh.vertices
                .extend(link.vertices.iter().map(|v| poses[part.link] * v));
            mesh.triangles
                .extend(link.triangles.iter().map(|t| t.map(|i| i + offset)));
        }
        Self {
            source: model.object.source().to_path_buf(),
            ..Self::from_mesh(mesh)
        }
    }

    pub fn from_mesh(mesh: TriMesh) -> Self {
        let triangles = (0..mesh.triangles.len())
            .map(|t| mesh.triangle(t))
            .collect();
        Self {
            source: PathBuf::from("<mesh in memory>"),
            sampler: SurfaceSampler::new(&mesh),
            mesh,
            triangles,
        }
    }

    /// Distance to the nearest triangle, negative where the winding number exceeds one half (see the module
    /// docs of [`crate::sdf`] for meshes with holes).
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        let d = self
            .triangles
            .iter()
            .map(|t| point_triangle_sq_distance(p, t))
            .fold(f64::INFINITY, f64::min)
            .sqrt();
        if winding_number(p, &self.triangles) > 0.5 {
            -d
        } else {
            d
        }
    }

    /// The axis-aligned bounds of the vertices, or `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(Point3<f64>, Point3<f64>)> {
        let first = *self.mesh.vertices.first()?;
        Some(
            self.mesh
                .vertices
                .iter()
                .fold((first, first), |(lo, hi), v| (lo.inf(v), hi.sup(v))),
        )
    }

    /// The samples of `config`: near-surface ones first, then uniform ones. Fails on a mesh with no area.
    pub fn samples(
        &self,
        config: &SdfSamplesConfig,
        rng: &mut impl rand::Rng,
    ) -> crate::Result<SdfSamples> {
        let (lo, hi) = match self.bounds() {
            Some(b) if self.sampler.area() > 0.0 => b,
            _ => {
                return Err(crate::Error::Invalid {
                    path: self.source.clone(),
                    problem: "no triangle has area, so there is no surface to sample".into(),
                });
            }
        };
        let radius = (hi - lo).norm() / 2.0;
        let mut surface = Vec::with_capacity(config.near_surface);
        self.sampler.sample_into(
            &self.mesh,
            &Isometry3::identity(),
            config.near_surface,
            rng,
            &mut surface,
        );
        let mut points: Vec<Point3<f64>> = surface
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let sigma = if i % 2 == 0 {
                    config.sigma.0
                } else {
                    config.sigma.1
                } * radius;
                p + nalgebra::Vector3::from_fn(|_, _| gaussian(rng) * sigma)
            })
            .collect();
        let pad = (hi - lo) * config.padding / 2.0;
        let (lo, hi) = (lo - pad, hi + pad);
        points.extend((0..config.uniform).map(|_| {
            Point3::from(nalgebra::Vector3::from_fn(|c, _| {
                if hi[c] > lo[c] {
                    rng.random_range(lo[c]..hi[c])
                } else {
                    lo[c]
                }
            }))
        }));
        let sdf = points
            .iter()
            .map(|p| self.signed_distance(p) as f32)
            .collect();
        Ok(SdfSamples {
            points: points
                .iter()
                .map(|p| [p.x as f32, p.y as f32, p.z as f32])
                .collect(),
            sdf,
        })
    }
}

/// A standard normal draw, by Box–Muller.
fn gaussian(rng: &mut impl rand::Rng) -> f64 {
    let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// Points with their signed distances, in the object's units.
#[derive(Debug, Clone, PartialEq)]
pub struct SdfSamples {
    pub points: Vec<[f32; 3]>,
    pub sdf: Vec<f32>,
}

const MAGIC: &[u8; 8] = b"ARTISDF1";

impl SdfSamples {
    /// Little-endian: the magic, the count as u64, then x, y, z, sdf per sample as f32. Written atomically.
    pub fn save(&self, path: &Path) -> crate::Result<()> {
        let mut bytes = Vec::with_capacity(16 + self.sdf.len() * 16);
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&(self.sdf.len() as u64).to_le_bytes());
        for (p, d) in self.points.iter().zip(&self.sdf) {
            for v in [p[0], p[1], p[2], *d] {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        write_atomic(path, &bytes)
    }

    pub fn load(path: &Path) -> crate::Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| crate::Error::io(path, e))?;
        let invalid = |problem: String| crate::Error::Invalid {
            path: path.to_path_buf(),
            problem,
        };
        if bytes.len() < 16 || &bytes[..8] != MAGIC {
            return Err(invalid("not an SDF sample file (bad header)".into()));
        }
        let count = u64::from_le_bytes(bytes[8..16].try_into().unwrap_or_default()) as usize;
        let body = &bytes[16..];
        if count.checked_mul(16) != Some(body.len()) {
            return Err(invalid(format!(
                "the header says {count} samples but the file holds {} bytes of them",
                body.len()
            )));
        }
        let floats: Vec<f32> = body
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        Ok(Self {
            points: floats.chunks_exact(4).map(|s| [s[0], s[1], s[2]]).collect(),
            sdf: floats.chunks_exact(4).map(|s| s[3]).collect(),
        })
    }

    /// The samples at `path`, or `compute`'s, saved there first. A cache file that does not read is recomputed.
    pub fn cached(
        path: &Path,
        compute: impl FnOnce() -> crate::Result<Self>,
    ) -> crate::Result<Self> {
        if let Ok(samples) = Self::load(path) {
            return Ok(samples);
        }
        let samples = compute()?;
        samples.save(path)?;
        Ok(samples)
    }
}
