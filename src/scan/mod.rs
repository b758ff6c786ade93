//! A user's labeled scan: points with an integer part label each, read from PLY (ASCII or binary) or from text
//! lines `x y z label`, in the scan's own units and frame.
//!
//! Labels are any integers, negative ones included; the decomposer sees them renumbered 0..n in increasing
//! order, and every answer is given back under the scan's own labels.

mod ply;
mod text;

use std::path::{Path, PathBuf};
use std::str::FromStr;

use nalgebra::{Matrix3, Vector3};

use crate::decomposer::PartCloud;
use crate::error::{Error, Result};

/// Per-vertex properties taken as the part label, in this order, when no field is named.
pub const LABEL_FIELDS: [&str; 5] = ["label", "part", "part_id", "segment", "instance"];

/// A labeled scan as read.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scan {
    pub path: PathBuf,
    pub points: Vec<[f64; 3]>,
    pub labels: Vec<i64>,
}

impl Scan {
    /// Reads `path`: PLY when it starts with the `ply` magic line, text lines otherwise. The label is
    /// `label_field` or the first of [`LABEL_FIELDS`] present. Every bad file is one error naming it.
    pub fn read(path: &Path, label_field: Option<&str>) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::parse(path, &bytes, label_field)
    }

    /// [`read`](Self::read) on bytes already read; `path` names the file in errors.
    pub fn parse(path: &Path, bytes: &[u8], label_field: Option<&str>) -> Result<Self> {
        let (points, labels) = if bytes.is_empty() {
            return Err(invalid(path, "the file is empty"));
        } else if bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n") {
            ply::read(path, bytes, label_field)?
        } else {
            text::read(path, bytes)?
        };
        let scan = Self {
            path: path.to_path_buf(),
            points,
            labels,
        };
        scan.check()?;
        Ok(scan)
    }

    fn check(&self) -> Result<()> {
        if let Some(i) = self
            .points
            .iter()
            .position(|p| p.iter().any(|v| !v.is_finite()))
        {
            return Err(invalid(
                &self.path,
                &format!("point {i} is not finite: {:?}", self.points[i]),
            ));
        }
        match self.part_labels().len() {
            0 => Err(invalid(&self.path, "the scan has no points")),
            1 => Err(invalid(
                &self.path,
                &format!(
                    "every point has label {}: a kinematic tree needs at least 2 parts",
                    self.labels[0]
                ),
            )),
            _ => Ok(()),
        }
    }

    /// The distinct labels, in increasing order: the part behind dense label k is `part_labels()[k]`.
    pub fn part_labels(&self) -> Vec<i64> {
        let mut labels = self.labels.clone();
        labels.sort_unstable();
        labels.dedup();
        labels
    }

    /// The scan as the decomposer reads it: turned so that `up` points along z, labels renumbered 0..n in the
    /// order of [`part_labels`](Self::part_labels).
    pub fn part_cloud(&self, up: Up) -> PartCloud {
        let parts = self.part_labels();
        let turn = up.to_z();
        let mut cloud = PartCloud::default();
        for (p, l) in self.points.iter().zip(&self.labels) {
            let q = turn * Vector3::from(*p);
            let dense = parts.partition_point(|x| x < l) as u32;
            cloud.push([q.x as f32, q.y as f32, q.z as f32], dense);
        }
        cloud
    }
}

/// Writes `points` with their `labels` as a binary little-endian PLY (float x, y, z, int label): the format
/// `decompose` reads, for trying it on a capture.
pub fn write_ply(path: &Path, points: &[[f64; 3]], labels: &[i64]) -> Result<()> {
    let mut bytes = format!(
        "ply\nformat binary_little_endian 1.0\ncomment artigraph labeled scan\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\nproperty int label\nend_header\n",
        points.len()
    )
    .into_bytes();
    for (p, &l) in points.iter().zip(labels) {
        for v in p {
            bytes.extend((*v as f32).to_le_bytes());
        }
        let label = i32::try_from(l)
            .map_err(|_| invalid(path, &format!("label {l} does not fit a PLY int")))?;
        bytes.extend(label.to_le_bytes());
    }
    crate::atomic::write_atomic(path, &bytes)
}

/// Which of the scan's axes points up. The project's own captures are z-up: the URDF's world frame, in which
/// PartNet-Mobility's base joint turns the y-up meshes z-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Up {
    /// 0, 1 or 2.
    pub axis: usize,
    pub negative: bool,
}

impl Up {
    pub const Z: Up = Up {
        axis: 2,
        negative: false,
    };

    /// The proper rotation taking this axis to +z (a signed permutation of the axes, determinant 1).
    pub fn to_z(&self) -> Matrix3<f64> {
        let s = if self.negative { -1.0 } else { 1.0 };
        match self.axis {
            // x up: (x, y, z) → (y, z, x) with signs kept right-handed.
            0 => Matrix3::new(0.0, s, 0.0, 0.0, 0.0, 1.0, s, 0.0, 0.0),
            1 => Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -s, 0.0, s, 0.0),
            _ => Matrix3::new(1.0, 0.0, 0.0, 0.0, s, 0.0, 0.0, 0.0, s),
        }
    }

    /// The rotation back from the z-up frame to the scan's.
    pub fn from_z(&self) -> Matrix3<f64> {
        self.to_z().transpose()
    }
}

impl FromStr for Up {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (negative, name) = match s.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, s.strip_prefix('+').unwrap_or(s)),
        };
        let axis = match name {
            "x" | "X" => 0,
            "y" | "Y" => 1,
            "z" | "Z" => 2,
            _ => return Err(format!("`{s}` is not an axis: use x, y, z, -x, -y or -z")),
        };
        Ok(Self { axis, negative })
    }
}

fn invalid(path: &Path, problem: &str) -> Error {
    Error::Invalid {
        path: path.to_path_buf(),
        problem: problem.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_ply_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scan.ply");
        let points = vec![[0.5, -1.25, 2.0], [3.0, 0.0, -0.5], [1.0, 1.0, 1.0]];
        write_ply(&path, &points, &[-3, 7, 7]).unwrap();
        let scan = Scan::read(&path, None).unwrap();
        assert_eq!(scan.points, points);
        assert_eq!(scan.labels, vec![-3, 7, 7]);
        assert!(write_ply(&path, &points, &[0, 1, 1 << 40]).is_err());
    }

    #[test]
    fn every_up_axis_turns_to_plus_z_by_a_proper_rotation() {
        for name in ["x", "y", "z", "-x", "-y", "-z"] {
            let up: Up = name.parse().unwrap();
            let r = up.to_z();
            let mut axis = Vector3::zeros();
            axis[up.axis] = if up.negative { -1.0 } else { 1.0 };
            assert_eq!(r * axis, Vector3::z(), "{name}");
            assert!((r.determinant() - 1.0).abs() < 1e-12, "{name}");
            assert_eq!(
                up.from_z() * (r * Vector3::new(1.0, 2.0, 3.0)),
                Vector3::new(1.0, 2.0, 3.0)
            );
        }
        assert!("w".parse::<Up>().is_err());
    }
}
