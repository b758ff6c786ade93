//! Triangle meshes: OBJ in (through tobj), OBJ out, and the areas that surface sampling weighs by.

use std::io::BufReader;
use std::path::Path;

use nalgebra::{Isometry3, Point3, Vector3};

use crate::error::{Error, Result};

/// An indexed triangle mesh in metres (synthetic) or PartNet-Mobility's normalised units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Reads an OBJ file's faces, triangulated. Materials, normals and texture coordinates are ignored: the
    /// real objects name `.mtl` files that were not kept.
    pub fn load_obj(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::parse_obj(path, &bytes)
    }

    /// [`load_obj`](Self::load_obj) on bytes already read; `path` names the file in errors.
    pub fn parse_obj(path: &Path, bytes: &[u8]) -> Result<Self> {
        let options = tobj::LoadOptions {
            triangulate: true,
            single_index: false,
            ignore_points: true,
            ignore_lines: true,
        };
        let (models, _materials) = tobj::load_obj_buf(&mut BufReader::new(bytes), &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
        .map_err(|e| Error::Mesh {
            path: path.to_path_buf(),
            problem: format!("cannot parse OBJ: {e}"),
        })?;
        let mut mesh = TriMesh::default();
        for model in models {
            let m = model.mesh;
            let base = mesh.vertices.len() as u32;
            let count = m.positions.len() / 3;
            for v in m.positions.chunks_exact(3) {
                let p = Point3::new(v[0] as f64, v[1] as f64, v[2] as f64);
                if !p.iter().all(|c| c.is_finite()) {
                    return Err(Error::Mesh {
                        path: path.to_path_buf(),
                        problem: "a vertex holds a non-finite coordinate".into(),
                    });
                }
                mesh.vertices.push(p);
            }
            for t in m.indices.chunks_exact(3) {
                if t.iter().any(|&i| i as usize >= count) {
                    return Err(Error::Mesh {
                        path: path.to_path_buf(),
                        problem: "a face names a vertex that does not exist".into(),
                    });
                }
                mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
            }
        }
        if mesh.triangles.is_empty() {
            return Err(Error::Mesh {
                path: path.to_path_buf(),
                problem: "the file holds no faces".into(),
            });
        }
        Ok(mesh)
    }

    /// The mesh as OBJ text: `v` lines then 1-based `f` lines.
    pub fn to_obj_string(&self) -> String {
        use std::fmt::Write;
        let mut s = String::with_capacity(32 * (self.vertices.len() + self.triangles.len()));
        for v in &self.vertices {
            let _ = writeln!(s, "v {:.6} {:.6} {:.6}", v.x, v.y, v.z);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }

    /// Appends `other` moved by `pose` after scaling by `scale`.
    pub fn append(&mut self, other: &TriMesh, pose: &Isometry3<f64>, scale: &Vector3<f64>) {
        let base = self.vertices.len() as u32;
        self.vertices.extend(
            other
                .vertices
                .iter()
                .map(|v| pose * Point3::from(v.coords.component_mul(scale))),
        );
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
    }

    /// Appends `other` as it stands, in this mesh's frame.
    pub fn merge(&mut self, other: &TriMesh) {
        self.append(other, &Isometry3::identity(), &Vector3::repeat(1.0));
    }

    pub fn triangle(&self, t: usize) -> [Point3<f64>; 3] {
        self.triangles[t].map(|i| self.vertices[i as usize])
    }

    /// Per-triangle areas.
    pub fn triangle_areas(&self) -> Vec<f64> {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle(t);
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .collect()
    }

    pub fn area(&self) -> f64 {
        self.triangle_areas().iter().sum()
    }

    /// An axis-aligned box centred at `centre`, outward-facing triangles, closed.
    pub fn cuboid(centre: Point3<f64>, half: Vector3<f64>) -> Self {
        let vertices = (0..8)
            .map(|i| {
                let s = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
                centre + Vector3::new(s(1) * half.x, s(2) * half.y, s(4) * half.z)
            })
            .collect();
        // Corner i has x from bit 1, y from bit 2, z from bit 4; each face is wound counter-clockwise from outside.
        let triangles = vec![
            [0, 2, 3],
            [0, 3, 1], // z-
            [4, 5, 7],
            [4, 7, 6], // z+
            [0, 1, 5],
            [0, 5, 4], // y-
            [2, 6, 7],
            [2, 7, 3], // y+
            [0, 4, 6],
            [0, 6, 2], // x-
            [1, 3, 7],
            [1, 7, 5], // x+
        ];
        Self {
            vertices,
            triangles,
        }
    }
}
