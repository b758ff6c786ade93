//! Graph samples: one labeled cloud as a part graph with every ordered pair a candidate edge, and its targets.

use nalgebra::Vector3;

use crate::asset::JointKind;
use crate::cloud::{LabeledCloud, SurfaceModel, forward_kinematics};
use crate::error::{Error, Result};
use crate::graph::NameTable;

/// The joint type the type head predicts. Continuous hinges count as revolute; fixed joints have none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum JointType {
    Prismatic = 0,
    Revolute = 1,
}

impl JointType {
    pub fn of(kind: JointKind) -> Option<Self> {
        match kind {
            JointKind::Prismatic => Some(JointType::Prismatic),
            JointKind::Revolute | JointKind::Continuous => Some(JointType::Revolute),
            JointKind::Fixed => None,
        }
    }
}

/// Targets of one candidate edge (i, j), read as "i is the parent of j".
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeTarget {
    /// c': 1 when a joint (fixed ones included) joins parent i to child j.
    pub connected: bool,
    /// γ': `None` for unconnected pairs and fixed joints.
    pub joint_type: Option<JointType>,
    /// θ' in [0, 1] within the joint's range; `None` without a finite range.
    pub state: Option<f32>,
    /// The range [lower, upper] in radians or object units, for turning state errors into degrees or metres.
    pub range: Option<[f32; 2]>,
    /// The joint's axis at the captured pose, a unit vector in the cloud's frame; `None` without a joint type.
    pub axis: Option<[f32; 3]>,
    /// A point on the joint's axis (the joint origin carried through forward kinematics), in cloud units.
    pub pivot: Option<[f32; 3]>,
}

/// One training or evaluation example.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphSample {
    pub object_id: String,
    pub category: String,
    /// Which of the object's drawn joint states this is (`pose_rng`'s pose), so that other methods can be run on
    /// the same state.
    pub pose: usize,
    /// [num_points, 3] and [num_points]: the cloud, labels in 0..num_nodes.
    pub points: Vec<[f32; 3]>,
    pub labels: Vec<u32>,
    /// Object units per cloud unit.
    pub scale: f32,
    pub num_nodes: usize,
    /// [num_nodes]: each node's part name and its row in the name table.
    pub node_names: Vec<String>,
    pub node_name_index: Vec<usize>,
    /// [num_edges] of (source, target): every ordered pair i != j, row-major.
    pub edge_index: Vec<[u32; 2]>,
    /// [num_edges].
    pub edges: Vec<EdgeTarget>,
}

impl GraphSample {
    /// Builds the sample for `cloud`, captured from `model` in joint state `q`.
    pub fn new(
        model: &SurfaceModel,
        cloud: LabeledCloud,
        q: &[f64],
        table: &NameTable,
    ) -> Result<Self> {
        let object = &model.object;
        let num_nodes = cloud.label_part.len();
        let mut node_of_part = vec![0usize; num_nodes];
        for (node, &part) in cloud.label_part.iter().enumerate() {
            node_of_part[part] = node;
        }
        let mut node_names = Vec::with_capacity(num_nodes);
        let mut node_name_index = Vec::with_capacity(num_nodes);
        for &part in &cloud.label_part {
            let link = &object.links()[model.parts.parts[part].link];
            let name = link.part_name.as_ref().ok_or_else(|| Error::UnnamedPart {
                object: object.source().to_path_buf(),
                link: link.name.clone(),
            })?;
            node_name_index.push(table.lookup(name, object.source())?);
            node_names.push(name.clone());
        }
        let unconnected = EdgeTarget {
            connected: false,
            joint_type: None,
            state: None,
            range: None,
            axis: None,
            pivot: None,
        };
        let poses = forward_kinematics(object, q);
        let [cx, cy, cz] = cloud.centre;
        let centre = Vector3::new(cx, cy, cz);
        let mut edges = vec![unconnected; num_nodes * num_nodes.saturating_sub(1)];
        let edge_index = candidate_pairs(num_nodes);
        for edge in &model.parts.edges {
            let (i, j) = (node_of_part[edge.parent], node_of_part[edge.child]);
            let target = &mut edges[pair_index(num_nodes, i, j)];
            target.connected = true;
            if let Some(jt) = edge.joint {
                let joint = &object.joints()[jt];
                target.joint_type = JointType::of(joint.kind);
                if target.joint_type.is_some() {
                    // The child frame is the joint frame moved along or about its own axis, so its rotation
                    // carries the axis and its origin stays on the axis line.
                    let child = &poses[object.joint_links(jt).1];
                    let axis = cloud.yaw * (child.rotation * joint.axis.into_inner());
                    let pivot = cloud.yaw * child.translation.vector;
                    target.axis = Some(axis.map(|v| v as f32).into());
                    target.pivot = Some(((pivot - centre) / cloud.scale).map(|v| v as f32).into());
                }
                if let Some(l) = joint.finite_range() {
                    target.state = Some(l.fraction(q[jt]) as f32);
                    target.range = Some([l.lower as f32, l.upper as f32]);
                }
            }
        }
        Ok(Self {
            object_id: object.id().to_string(),
            category: object.category().to_string(),
            pose: 0,
            points: cloud.points,
            labels: cloud.labels,
            scale: cloud.scale as f32,
            num_nodes,
            node_names,
            node_name_index,
            edge_index,
            edges,
        })
    }

    pub fn num_edges(&self) -> usize {
        self.edge_index.len()
    }
}

/// Every ordered pair (i, j), i != j, row-major: the candidate edges of a part graph.
pub fn candidate_pairs(num_nodes: usize) -> Vec<[u32; 2]> {
    (0..num_nodes as u32)
        .flat_map(|i| {
            (0..num_nodes as u32)
                .filter(move |&j| j != i)
                .map(move |j| [i, j])
        })
        .collect()
}

/// The row of pair (i, j) in [`candidate_pairs`]' order.
pub fn pair_index(num_nodes: usize, i: usize, j: usize) -> usize {
    debug_assert!(i != j && i < num_nodes && j < num_nodes);
    i * (num_nodes - 1) + if j > i { j - 1 } else { j }
}
