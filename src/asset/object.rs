//! The object model: one articulated object as links joined by joints, validated as a kinematic tree.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Unit, Vector3};

use crate::error::{Error, Result};

/// How a joint moves its child.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    Prismatic,
    Revolute,
    /// An unbounded hinge (knob, wheel): no finite range.
    Continuous,
    Fixed,
}

impl JointKind {
    pub fn is_movable(self) -> bool {
        self != JointKind::Fixed
    }

    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Prismatic => "prismatic",
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Fixed => "fixed",
        }
    }
}

/// A joint's range of motion: radians for hinges, the object's length unit for sliders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub lower: f64,
    pub upper: f64,
}

impl Limits {
    pub fn span(&self) -> f64 {
        self.upper - self.lower
    }

    /// θ' = (q − lower) / span, clamped to [0, 1]: a state's place in the range, the GNN's state target and
    /// A-SDF's articulation code.
    pub fn fraction(&self, q: f64) -> f64 {
        ((q - self.lower) / self.span()).clamp(0.0, 1.0)
    }
}

/// One visual mesh of a link, placed in the link's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshRef {
    /// Path of the OBJ file, resolved against the object's folder.
    pub path: PathBuf,
    pub origin: Isometry3<f64>,
    pub scale: Vector3<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    /// The semantic part name (`drawer`, `rotation_door`, ...), when the object names one.
    pub part_name: Option<String>,
    pub meshes: Vec<MeshRef>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: String,
    pub child: String,
    /// Child frame in the parent frame at zero motion; for movable joints its translation is a point on the axis.
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub limits: Option<Limits>,
}

impl Joint {
    /// The limits when they bound a non-empty range of a prismatic or revolute joint.
    pub fn finite_range(&self) -> Option<Limits> {
        match self.kind {
            JointKind::Prismatic | JointKind::Revolute => self
                .limits
                .filter(|l| l.lower.is_finite() && l.upper.is_finite() && l.span() > 1e-9),
            _ => None,
        }
    }
}

/// An articulated object whose joints form one tree. Built only through [`ArticulatedObject::new`], which validates.
#[derive(Debug, Clone)]
pub struct ArticulatedObject {
    id: String,
    category: String,
    source: PathBuf,
    links: Vec<Link>,
    joints: Vec<Joint>,
    root: usize,
    /// For each link, the index of the joint whose child it is.
    parent_joint: Vec<Option<usize>>,
    /// Link indices, parents before children.
    order: Vec<usize>,
    /// For each joint, the indices of its parent and child links.
    joint_links: Vec<(usize, usize)>,
}

impl ArticulatedObject {
    /// Validates the links and joints as a tree: one root, no cycles, no unknown or duplicate names,
    /// finite numbers, unit axes, lower <= upper. `source` names the file in every error.
    pub fn new(
        id: impl Into<String>,
        category: impl Into<String>,
        source: impl Into<PathBuf>,
        links: Vec<Link>,
        joints: Vec<Joint>,
    ) -> Result<Self> {
        let source = source.into();
        let index = index_links(&links, &source)?;
        let (parent_joint, joint_links) = wire_joints(&joints, &index, links.len(), &source)?;
        let root = find_root(&links, &joints, &parent_joint, &source)?;
        let order = breadth_first(root, &links, &joints, &parent_joint, &joint_links, &source)?;
        Ok(Self {
            id: id.into(),
            category: category.into(),
            source,
            links,
            joints,
            root,
            parent_joint,
            order,
            joint_links,
        })
    }

    pub fn id(&self) -> &str {
        &self.id
    }
    pub fn category(&self) -> &str {
        &self.category
    }
    /// The file the object was read from (or will be written to), named in every error about it.
    pub fn source(&self) -> &Path {
        &self.source
    }
    pub fn links(&self) -> &[Link] {
        &self.links
    }
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    pub fn root(&self) -> usize {
        self.root
    }
    /// The joint whose child is `link`, or `None` for the root.
    pub fn parent_joint(&self, link: usize) -> Option<usize> {
        self.parent_joint[link]
    }
    /// Link indices with every parent before its children.
    pub fn topological_order(&self) -> &[usize] {
        &self.order
    }
    /// Parent and child link indices of joint `j`.
    pub fn joint_links(&self, j: usize) -> (usize, usize) {
        self.joint_links[j]
    }
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }
    pub fn joint_count(&self, kind: JointKind) -> usize {
        self.joints.iter().filter(|j| j.kind == kind).count()
    }
}

/// Each link's index by name, once every name is checked unique and every visual origin finite.
fn index_links<'a>(links: &'a [Link], path: &Path) -> Result<HashMap<&'a str, usize>> {
    let path = || path.to_path_buf();
    let mut index = HashMap::new();
    for (i, link) in links.iter().enumerate() {
        if index.insert(link.name.as_str(), i).is_some() {
            return Err(Error::DuplicateLink {
                path: path(),
                link: link.name.clone(),
            });
        }
        for mesh in &link.meshes {
            if !isometry_is_finite(&mesh.origin) || !mesh.scale.iter().all(|v| v.is_finite()) {
                return Err(Error::NonFinite {
                    path: path(),
                    item: format!("link `{}` visual origin", link.name),
                });
            }
        }
    }
    Ok(index)
}

/// Each link's parent joint and each joint's (parent, child) links, once every joint is checked: a unique name,
/// known links, finite numbers, ordered limits, and no link with two parents.
#[allow(clippy::type_complexity)]
fn wire_joints(
    joints: &[Joint],
    index: &HashMap<&str, usize>,
    num_links: usize,
    path: &Path,
) -> Result<(Vec<Option<usize>>, Vec<(usize, usize)>)> {
    let path = || path.to_path_buf();
    let mut joint_names = HashMap::new();
    let mut parent_joint: Vec<Option<usize>> = vec![None; num_links];
    let mut joint_links = Vec::with_capacity(joints.len());
    for (j, joint) in joints.iter().enumerate() {
        if joint_names.insert(joint.name.clone(), j).is_some() {
            return Err(Error::DuplicateJoint {
                path: path(),
                joint: joint.name.clone(),
            });
        }
        let lookup = |name: &str| {
            index.get(name).copied().ok_or_else(|| Error::UnknownLink {
                path: path(),
                joint: joint.name.clone(),
                link: name.to_string(),
            })
        };
        let (p, c) = (lookup(&joint.parent)?, lookup(&joint.child)?);
        check_joint_numbers(joint, &path())?;
        if let Some(first) = parent_joint[c] {
            return Err(Error::TwoParents {
                path: path(),
                link: joint.child.clone(),
                first: joints[first].name.clone(),
                second: joint.name.clone(),
            });
        }
        parent_joint[c] = Some(j);
        joint_links.push((p, c));
    }
    Ok((parent_joint, joint_links))
}

/// A joint's origin, axis and limits are finite, and its lower limit is not above its upper.
fn check_joint_numbers(joint: &Joint, path: &Path) -> Result<()> {
    let non_finite = |what: &str| Error::NonFinite {
        path: path.to_path_buf(),
        item: format!("joint `{}` {what}", joint.name),
    };
    if !isometry_is_finite(&joint.origin) {
        return Err(non_finite("origin"));
    }
    if !joint.axis.iter().all(|v| v.is_finite()) {
        return Err(non_finite("axis"));
    }
    if let Some(l) = joint.limits {
        if l.lower.is_nan() || l.upper.is_nan() {
            return Err(non_finite("limits"));
        }
        if l.lower > l.upper {
            return Err(Error::InvertedLimits {
                path: path.to_path_buf(),
                joint: joint.name.clone(),
                lower: l.lower,
                upper: l.upper,
            });
        }
    }
    Ok(())
}

/// The one link without a parent joint.
fn find_root(
    links: &[Link],
    joints: &[Joint],
    parent_joint: &[Option<usize>],
    path: &Path,
) -> Result<usize> {
    let path = || path.to_path_buf();
    let roots: Vec<usize> = (0..links.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    match roots.as_slice() {
        [] if links.is_empty() => Err(Error::Invalid {
            path: path(),
            problem: "the object has no links".into(),
        }),
        [] => {
            // Every link has a parent: some joint closes a cycle.
            let j = parent_joint[0].unwrap_or(0);
            Err(Error::Cycle {
                path: path(),
                joint: joints[j].name.clone(),
                link: links[0].name.clone(),
            })
        }
        [r] => Ok(*r),
        many => Err(Error::SeveralRoots {
            path: path(),
            roots: many.iter().map(|&i| links[i].name.clone()).collect(),
        }),
    }
}

/// The links breadth-first from the root; links never reached sit on a cycle detached from the root.
fn breadth_first(
    root: usize,
    links: &[Link],
    joints: &[Joint],
    parent_joint: &[Option<usize>],
    joint_links: &[(usize, usize)],
    path: &Path,
) -> Result<Vec<usize>> {
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
    for &(p, c) in joint_links {
        children[p].push(c);
    }
    let mut order = vec![root];
    let mut head = 0;
    while head < order.len() {
        let l = order[head];
        order.extend(children[l].iter().copied());
        head += 1;
    }
    if order.len() < links.len() {
        let mut reached = vec![false; links.len()];
        order.iter().for_each(|&l| reached[l] = true);
        let stray = (0..links.len()).find(|&l| !reached[l]).unwrap_or(0);
        let j = parent_joint[stray].unwrap_or(0);
        return Err(Error::Cycle {
            path: path.to_path_buf(),
            joint: joints[j].name.clone(),
            link: links[stray].name.clone(),
        });
    }
    Ok(order)
}

fn isometry_is_finite(iso: &Isometry3<f64>) -> bool {
    iso.translation.vector.iter().all(|v| v.is_finite())
        && iso.rotation.coords.iter().all(|v| v.is_finite())
}
