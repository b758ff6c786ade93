//! Area-weighted sampling of mesh surfaces: every triangle is hit in proportion to its area, as if the cloud were
//! fused from views all around the object.

use nalgebra::{Isometry3, Point3};
use rand::RngExt;

use crate::asset::TriMesh;

/// A mesh prepared for repeated sampling: cumulative triangle areas, computed once per mesh, not per pose.
#[derive(Debug, Clone)]
pub struct SurfaceSampler {
    cumulative: Vec<f64>,
}

impl SurfaceSampler {
    pub fn new(mesh: &TriMesh) -> Self {
        let mut total = 0.0;
        let cumulative = mesh
            .triangle_areas()
            .into_iter()
            .map(|a| {
                total += a;
                total
            })
            .collect();
        Self { cumulative }
    }

    pub fn area(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// `n` points on `mesh` moved by `pose`, appended to `out`. Does nothing on a mesh of zero area.
    pub fn sample_into(
        &self,
        mesh: &TriMesh,
        pose: &Isometry3<f64>,
        n: usize,
        rng: &mut impl rand::Rng,
        out: &mut Vec<Point3<f64>>,
    ) {
        let total = self.area();
        if total <= 0.0 {
            return;
        }
        for _ in 0..n {
            let r = rng.random_range(0.0..total);
            let t = self
                .cumulative
                .partition_point(|&c| c <= r)
                .min(self.cumulative.len() - 1);
            let [a, b, c] = mesh.triangle(t);
            // Uniform barycentric coordinates by folding the unit square onto the triangle.
            let (mut u, mut v): (f64, f64) = (rng.random(), rng.random());
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            let p = a + (b - a) * u + (c - a) * v;
            out.push(pose * p);
        }
    }
}
