//! What a folder of objects holds: the `dataset summary` report.

use std::collections::BTreeMap;
use std::path::Path;

use super::{JointKind, PartGraph, load_geometry, load_object, object_dirs};
use crate::error::Result;
use crate::progress::bar;

#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointCounts {
    pub prismatic: usize,
    pub revolute: usize,
    pub continuous: usize,
    pub fixed: usize,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FailedObject {
    pub path: String,
    pub error: String,
}

/// Counts over every object that loaded, meshes included, and the error of each that did not.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DatasetSummary {
    pub objects: usize,
    pub failed: Vec<FailedObject>,
    /// Objects per category.
    pub categories: BTreeMap<String, usize>,
    /// Parts (links with geometry) over all objects.
    pub parts: usize,
    /// Joints by kind over all objects, as written in the URDFs.
    pub joints: JointCounts,
    /// Movable part edges by the type the model predicts (helper chains folded, continuous as revolute).
    pub part_edges: JointCounts,
}

impl DatasetSummary {
    /// Loads every object folder under `root`. A folder that fails is recorded and the rest go on.
    pub fn of_folder(root: &Path) -> Result<Self> {
        // A folder that is itself an object (a `decompose --out` folder, say) is a folder of that one object.
        let dirs = if root.join(super::partnet::URDF_FILE).is_file() {
            vec![root.to_path_buf()]
        } else {
            object_dirs(root)?
        };
        let progress = bar(dirs.len() as u64, "objects");
        let mut summary = Self::default();
        for dir in &dirs {
            let loaded = load_object(dir).and_then(|o| load_geometry(&o).map(|_| o));
            match loaded {
                Ok(object) => {
                    summary.objects += 1;
                    *summary
                        .categories
                        .entry(object.category().to_string())
                        .or_default() += 1;
                    let graph = PartGraph::new(&object);
                    summary.parts += graph.parts.len();
                    let j = &mut summary.joints;
                    j.prismatic += object.joint_count(JointKind::Prismatic);
                    j.revolute += object.joint_count(JointKind::Revolute);
                    j.continuous += object.joint_count(JointKind::Continuous);
                    j.fixed += object.joint_count(JointKind::Fixed);
                    let e = &mut summary.part_edges;
                    e.prismatic += graph.count_edges(&object, JointKind::Prismatic);
                    e.revolute += graph.count_edges(&object, JointKind::Revolute);
                    e.continuous += graph.count_edges(&object, JointKind::Continuous);
                    e.fixed += graph.edges.iter().filter(|e| e.joint.is_none()).count();
                }
                Err(e) => summary.failed.push(FailedObject {
                    path: dir.display().to_string(),
                    error: e.to_string(),
                }),
            }
            progress.inc(1);
        }
        progress.finish_and_clear();
        Ok(summary)
    }

    /// A plain-text table.
    pub fn render(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let n = self.objects.max(1) as f64;
        let _ = writeln!(s, "objects loaded   {}", self.objects);
        let _ = writeln!(s, "objects failed   {}", self.failed.len());
        for (category, count) in &self.categories {
            let _ = writeln!(s, "  {category:<22} {count}");
        }
        let _ = writeln!(
            s,
            "parts            {} ({:.2} per object)",
            self.parts,
            self.parts as f64 / n
        );
        let j = &self.joints;
        let _ = writeln!(
            s,
            "joints           prismatic {}  revolute {}  continuous {}  fixed {}",
            j.prismatic, j.revolute, j.continuous, j.fixed
        );
        let e = &self.part_edges;
        let _ = writeln!(
            s,
            "part edges       prismatic {} ({:.2}/obj)  revolute {} ({:.2}/obj)  continuous {}  fixed {}",
            e.prismatic,
            e.prismatic as f64 / n,
            e.revolute,
            e.revolute as f64 / n,
            e.continuous,
            e.fixed
        );
        for f in &self.failed {
            let _ = writeln!(s, "FAILED {}: {}", f.path, f.error);
        }
        s
    }
}
