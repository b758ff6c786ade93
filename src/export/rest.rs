//! The closed configuration of a decomposed scan: every part moved back along its joints to the joints' zero,
//! parents before children, so that the object can be written with its links at rest.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::decomposer::{Decomposition, PartCloud};
use crate::error::{Error, Result};
use crate::graph::JointType;

/// Points compared per part when choosing an axis's sign.
const SIGN_SAMPLE: usize = 256;

/// One joint at rest, in the cloud's frame with every part at its zero.
#[derive(Debug, Clone, PartialEq)]
pub struct RestJoint {
    /// Indices into [`RestObject::parts`].
    pub parent: usize,
    pub child: usize,
    pub joint_type: JointType,
    /// Unit; positive motion opens the joint from its closed configuration.
    pub axis: Vector3<f64>,
    /// On the axis for a revolute joint; the child's centroid at rest for a prismatic one.
    pub pivot: Point3<f64>,
    /// [lower, upper] in radians or cloud units.
    pub limits: [f64; 2],
    /// The observed state, within `limits`.
    pub value: f64,
}

/// Every part's points at rest, in tree order (root first, every parent before its children).
#[derive(Debug, Clone, PartialEq)]
pub struct RestObject {
    /// The label of each part.
    pub labels: Vec<u32>,
    pub points: Vec<Vec<Point3<f64>>>,
    /// One per part but the root, in the order of `parts`.
    pub joints: Vec<RestJoint>,
}

/// Moves `cloud`'s parts back to their joints' zero. The head's axis has no sign (its loss is 1 − |cos|), so
/// each joint takes the sign whose rest pose lies closer to its parent: a drawer slides in, a door closes onto
/// its body, rather than going on opening.
pub fn rest_pose(decomposition: &Decomposition, cloud: &PartCloud) -> Result<RestObject> {
    let root = decomposition
        .root
        .ok_or_else(|| invalid("the decomposition has no root part".into()))?;
    let mut points_of = std::collections::BTreeMap::<u32, Vec<Point3<f64>>>::new();
    for (p, &l) in cloud.points.iter().zip(&cloud.labels) {
        points_of
            .entry(l)
            .or_default()
            .push(Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
    }
    let mut order = vec![root];
    let mut to_rest = vec![Isometry3::identity()];
    let mut rest = RestObject {
        labels: vec![root],
        points: vec![points_of.get(&root).cloned().unwrap_or_default()],
        joints: Vec::new(),
    };
    let mut k = 0;
    while k < order.len() {
        let parent = order[k];
        for joint in decomposition.joints.iter().filter(|j| j.parent == parent) {
            let (Some(axis), Some(value)) = (joint.axis, joint.value) else {
                return Err(invalid(format!(
                    "joint {} -> {} has no axis or value: the run was trained without the joint axis head \
                     (gnn.model.axis_hidden)",
                    joint.parent, joint.child
                )));
            };
            let axis = Unit::new_normalize(Vector3::new(axis[0], axis[1], axis[2]).cast::<f64>());
            let pivot = joint
                .pivot
                .map(|p| Point3::new(p[0], p[1], p[2]).cast::<f64>());
            let observed = points_of.get(&joint.child).cloned().unwrap_or_default();
            let undo = |sign: f64| undo_motion(joint.joint_type, sign, &axis, pivot, value as f64);
            let parent_rest = &rest.points[k];
            let score = |sign: f64| {
                let moved: Vec<Point3<f64>> = observed
                    .iter()
                    .step_by(observed.len().div_ceil(SIGN_SAMPLE).max(1))
                    .map(|p| to_rest[k] * (undo(sign) * p))
                    .collect();
                mean_nearest(&moved, parent_rest)
            };
            let sign = if score(-1.0) < score(1.0) { -1.0 } else { 1.0 };
            let child_to_rest = to_rest[k] * undo(sign);
            let child_points: Vec<Point3<f64>> =
                observed.iter().map(|p| child_to_rest * p).collect();
            let rest_axis = to_rest[k].rotation * (axis.into_inner() * sign);
            let rest_pivot = match pivot {
                Some(p) if joint.joint_type == JointType::Revolute => to_rest[k] * p,
                _ => centroid(&child_points),
            };
            let [lower, upper] = joint.range.unwrap_or([0.0, value]);
            rest.joints.push(RestJoint {
                parent: k,
                child: order.len(),
                joint_type: joint.joint_type,
                axis: rest_axis,
                pivot: rest_pivot,
                limits: [lower as f64, upper as f64],
                value: value as f64,
            });
            order.push(joint.child);
            to_rest.push(child_to_rest);
            rest.labels.push(joint.child);
            rest.points.push(child_points);
        }
        k += 1;
    }
    if order.len() != decomposition.parts.len() {
        return Err(invalid(format!(
            "the joints reach {} of the {} parts from the root",
            order.len(),
            decomposition.parts.len()
        )));
    }
    Ok(rest)
}

/// The inverse of the joint's motion by `value` about (revolute) or along (prismatic) `sign · axis`.
fn undo_motion(
    joint_type: JointType,
    sign: f64,
    axis: &Unit<Vector3<f64>>,
    pivot: Option<Point3<f64>>,
    value: f64,
) -> Isometry3<f64> {
    match joint_type {
        JointType::Prismatic => Isometry3::from_parts(
            Translation3::from(-axis.into_inner() * (sign * value)),
            UnitQuaternion::identity(),
        ),
        JointType::Revolute => {
            let c = pivot.unwrap_or_else(Point3::origin).coords;
            let turn = UnitQuaternion::from_axis_angle(axis, -sign * value);
            Isometry3::from_parts(Translation3::from(c - turn * c), turn)
        }
    }
}

fn centroid(points: &[Point3<f64>]) -> Point3<f64> {
    let sum = points
        .iter()
        .fold(Vector3::zeros(), |acc, p| acc + p.coords);
    Point3::from(sum / points.len().max(1) as f64)
}

/// The mean distance from each of `a` to its nearest in `b` (a subsample of it).
fn mean_nearest(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
    let step = b.len().div_ceil(4 * SIGN_SAMPLE).max(1);
    let b: Vec<&Point3<f64>> = b.iter().step_by(step).collect();
    if a.is_empty() || b.is_empty() {
        return 0.0;
    }
    let total: f64 = a
        .iter()
        .map(|p| {
            b.iter()
                .map(|q| (p - *q).norm_squared())
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum();
    total / a.len() as f64
}

fn invalid(problem: String) -> Error {
    Error::Invalid {
        path: "<Decomposition>".into(),
        problem,
    }
}
