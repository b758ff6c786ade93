//! Forward kinematics: link poses in the object frame from joint states.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::RngExt;

use crate::asset::{ArticulatedObject, Joint, JointKind};

/// Motion of a joint's child relative to the joint frame at state `q`.
pub fn joint_motion(joint: &Joint, q: f64) -> Isometry3<f64> {
    match joint.kind {
        JointKind::Prismatic => Isometry3::from_parts(
            Translation3::from(joint.axis.into_inner() * q),
            UnitQuaternion::identity(),
        ),
        JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&joint.axis, q),
        ),
        JointKind::Fixed => Isometry3::identity(),
    }
}

/// Every link's pose in the object (root) frame. `q` holds one state per joint, in joint order; fixed joints ignore
/// theirs.
///
/// # Shapes
/// `q`: [num_joints]; returns [num_links].
pub fn forward_kinematics(object: &ArticulatedObject, q: &[f64]) -> Vec<Isometry3<f64>> {
    assert_eq!(q.len(), object.joints().len(), "one state per joint");
    let mut poses = vec![Isometry3::identity(); object.links().len()];
    for &link in object.topological_order() {
        if let Some(j) = object.parent_joint(link) {
            let joint = &object.joints()[j];
            let (parent, _) = object.joint_links(j);
            poses[link] = poses[parent] * joint.origin * joint_motion(joint, q[j]);
        }
    }
    poses
}

/// The rest pose: every joint at zero, the pose the meshes are written in.
pub fn rest_state(object: &ArticulatedObject) -> Vec<f64> {
    vec![0.0; object.joints().len()]
}

/// Joint states drawn uniformly within limits; continuous joints uniformly over a turn; joints without a finite
/// range stay at their lower limit (or zero).
pub fn sample_state(object: &ArticulatedObject, rng: &mut impl rand::Rng) -> Vec<f64> {
    sample_state_closed(object, 0.0, rng)
}

/// [`sample_state`], but each joint with a finite range sits at its lower limit, where PartNet-Mobility's
/// joints rest closed, with probability `closed_share`. At 0 it draws exactly what [`sample_state`] draws.
pub fn sample_state_closed(
    object: &ArticulatedObject,
    closed_share: f64,
    rng: &mut impl rand::Rng,
) -> Vec<f64> {
    object
        .joints()
        .iter()
        .map(|joint| match (joint.kind, joint.finite_range()) {
            (JointKind::Continuous, _) => {
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
            }
            (_, Some(l)) if closed_share > 0.0 && rng.random_bool(closed_share.min(1.0)) => l.lower,
            (_, Some(l)) => rng.random_range(l.lower..=l.upper),
            (_, None) => joint.limits.map_or(0.0, |l| l.lower.max(0.0).min(l.upper)),
        })
        .collect()
}
