//! Which links are parts, and which parts a joint connects.
//!
//! A *part* is a link that carries geometry. Links without geometry are frames, not parts:
//! - PartNet-Mobility's empty `base` link is the world frame the root body hangs from; it owns no points, so it is
//!   no node of the part graph, and the body it holds becomes a root part.
//! - A screw helper `link_k_helper` (prismatic) carries `link_k` (continuous): one physical part with two joints.
//!   The helper is folded into `link_k`, whose edge to its parent part keeps both joints. The edge's joint for
//!   type and state is the one with a finite range (the screw's travel), else the first movable one.

use super::object::{ArticulatedObject, JointKind};

#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// Index of the link in [`ArticulatedObject::links`].
    pub link: usize,
}

/// One parent-to-child edge between parts.
#[derive(Debug, Clone, PartialEq)]
pub struct PartEdge {
    pub parent: usize,
    pub child: usize,
    /// The joints from the parent part's link down to the child's, root side first.
    pub chain: Vec<usize>,
    /// The joint that gives the edge its type and state; `None` when every joint in the chain is fixed.
    pub joint: Option<usize>,
}

/// Parts and the edges between them, in link order.
#[derive(Debug, Clone, PartialEq)]
pub struct PartGraph {
    pub parts: Vec<Part>,
    pub edges: Vec<PartEdge>,
    /// For each link, its part index when it is a part.
    pub part_of_link: Vec<Option<usize>>,
}

impl PartGraph {
    pub fn new(object: &ArticulatedObject) -> Self {
        let links = object.links();
        let mut part_of_link = vec![None; links.len()];
        let mut parts = Vec::new();
        for (i, link) in links.iter().enumerate() {
            if !link.meshes.is_empty() {
                part_of_link[i] = Some(parts.len());
                parts.push(Part { link: i });
            }
        }
        let mut edges = Vec::new();
        for (child, part) in parts.iter().enumerate() {
            let mut chain = Vec::new();
            let mut link = part.link;
            let parent = loop {
                let Some(j) = object.parent_joint(link) else {
                    break None;
                };
                chain.push(j);
                link = object.joint_links(j).0;
                if let Some(p) = part_of_link[link] {
                    break Some(p);
                }
            };
            let Some(parent) = parent else { continue };
            chain.reverse();
            let joints = object.joints();
            let movable = || {
                chain
                    .iter()
                    .copied()
                    .filter(|&j| joints[j].kind.is_movable())
            };
            let joint = movable()
                .find(|&j| joints[j].finite_range().is_some())
                .or_else(|| movable().next());
            edges.push(PartEdge {
                parent,
                child,
                chain,
                joint,
            });
        }
        Self {
            parts,
            edges,
            part_of_link,
        }
    }

    /// Movable part edges whose type is `kind`.
    pub fn count_edges(&self, object: &ArticulatedObject, kind: JointKind) -> usize {
        self.edges
            .iter()
            .filter(|e| e.joint.is_some_and(|j| object.joints()[j].kind == kind))
            .count()
    }
}
