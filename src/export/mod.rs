//! A decomposition written out: as the PartNet-Mobility folder the project reads (`mobility.urdf`,
//! `semantics.txt`, `meta.json`, one mesh per part), as JSON, as a table, and as a picture.

mod picture;
mod report;
mod rest;

use std::path::Path;

use nalgebra::{Point3, Vector3};
use rapier3d::parry::math::Vector as HullPoint;
use rapier3d::parry::transformation::try_convex_hull;

use crate::asset::TriMesh;
use crate::asset::synthetic::{Mount, SyntheticObject};
use crate::decomposer::{Decomposition, PartCloud};
use crate::error::Result;
use crate::graph::JointType;

pub use picture::{GalleryPanel, draw_decomposition, draw_gallery};
pub use report::{DecompositionJson, JointJson, PartJson, joints_table};
pub use rest::{RestJoint, RestObject, rest_pose};

impl Decomposition {
    /// Writes the object in the PartNet-Mobility format into `dir` (replacing what is there): its parts
    /// moved back to the closed configuration, each a convex hull of its points, joined by joints with their
    /// type, axis, pivot and limits. `meta.json` keeps the observed state of every joint and each link's label,
    /// as `label_of` gives it (the scan's own, for a renumbered scan). Needs a run with the joint axis head.
    /// Returns the object at rest.
    pub fn write_object(
        &self,
        cloud: &PartCloud,
        dir: &Path,
        label_of: impl Fn(u32) -> i64,
    ) -> Result<RestObject> {
        let rest = rest_pose(self, cloud)?;
        let name_of = |label: u32| {
            self.parts
                .iter()
                .find(|p| p.label == label)
                .map_or_else(|| format!("part_{label}"), |p| p.name.clone())
        };
        let id = dir
            .file_name()
            .map_or_else(|| "decomposed".into(), |n| n.to_string_lossy().into_owned());
        let mut object = SyntheticObject::without_category(
            id,
            name_of(rest.labels[0]).as_str(),
            hull(&rest.points[0]),
        );
        object.collision = true;
        for joint in &rest.joints {
            let anchor = joint.pivot.coords.into();
            let axis = joint.axis.into();
            let mount = Mount {
                kind: match joint.joint_type {
                    JointType::Revolute => crate::asset::JointKind::Revolute,
                    JointType::Prismatic => crate::asset::JointKind::Prismatic,
                },
                anchor,
                axis,
                limits: Some((joint.limits[0], joint.limits[1])),
            };
            let name = name_of(rest.labels[joint.child]);
            object.add(joint.parent, &name, mount, hull(&rest.points[joint.child]));
        }
        let meta = serde_json::json!({
            "model_cat": crate::asset::UNKNOWN_CATEGORY,
            "source": "artigraph decompose",
            "frame": "the input cloud's frame, every joint at zero",
            "link_labels": rest.labels.iter().enumerate()
                .map(|(k, &l)| (format!("link_{k}"), serde_json::json!(label_of(l))))
                .collect::<serde_json::Map<_, _>>(),
            "observed_state": rest.joints.iter().enumerate()
                .map(|(k, j)| (format!("joint_{}", k + 1), serde_json::json!(j.value)))
                .collect::<serde_json::Map<_, _>>(),
        });
        object.write_folder(dir, &meta.to_string())?;
        Ok(rest)
    }
}

/// The convex hull of a part's points; a box around them where the hull is degenerate (a flat or tiny part).
pub fn hull(points: &[Point3<f64>]) -> TriMesh {
    let input: Vec<HullPoint> = points
        .iter()
        .map(|p| HullPoint::new(p.x as f32, p.y as f32, p.z as f32))
        .collect();
    if let Ok((vertices, triangles)) = try_convex_hull(&input)
        && triangles.len() >= 4
    {
        return TriMesh {
            vertices: vertices
                .iter()
                .map(|v| Point3::new(v.x as f64, v.y as f64, v.z as f64))
                .collect(),
            triangles,
        };
    }
    let (lo, hi) = points.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(&p.coords), hi.sup(&p.coords)),
    );
    if !lo.iter().all(|v| v.is_finite()) {
        return TriMesh::cuboid(Point3::origin(), Vector3::repeat(1e-3));
    }
    let extent = (hi - lo).max().max(1e-6);
    let half = ((hi - lo) / 2.0).map(|h| h.max(extent * 0.01));
    TriMesh::cuboid(Point3::from((lo + hi) / 2.0), half)
}
