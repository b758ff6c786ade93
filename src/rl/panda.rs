//! The Franka Panda's kinematics from its published parameters: forward kinematics, the geometric Jacobian
//! and the damped-least-squares step that turns an end-effector displacement into joint targets, as robosuite's
//! operational-space controller does for its delta-position actions.

use nalgebra::{Isometry3, Matrix6, SVector, Translation3, UnitQuaternion, Vector3, Vector6};
use std::f64::consts::FRAC_PI_2;

pub const DOF: usize = 7;

/// Craig's (modified) DH parameters per joint, (a_{i−1}, d_i, α_{i−1}) in metres and radians, from Franka's
/// documentation of the robot's kinematics.
pub const DH: [(f64, f64, f64); DOF] = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -FRAC_PI_2),
    (0.0, 0.316, FRAC_PI_2),
    (0.0825, 0.0, FRAC_PI_2),
    (-0.0825, 0.384, -FRAC_PI_2),
    (0.0, 0.0, FRAC_PI_2),
    (0.088, 0.0, FRAC_PI_2),
];

/// Joint 7's frame to the flange.
pub const FLANGE: f64 = 0.107;
/// Flange to the point between the fingertips (the hand's TCP).
pub const TCP: f64 = 0.1034;

pub const LOWER: [f64; DOF] = [
    -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
];
pub const UPPER: [f64; DOF] = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];

/// The ready pose: the hand pointing down, as robosuite holds it, with the TCP at (0.505, 0, 0.455). Found by a
/// grid search over joints 2, 4 and 6 for the pose farthest (1.03 rad) from every limit.
pub const HOME: [f64; DOF] = [0.0, -0.2484, 0.0, -2.0443, 0.0, 1.9055, 0.785];

/// The fixed part of joint i's frame relative to joint i−1's: RotX(α) · TransX(a) · TransZ(d).
pub fn joint_offset(i: usize) -> Isometry3<f64> {
    let (a, d, alpha) = DH[i];
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha);
    Isometry3::from_parts(
        Translation3::from(rot * Vector3::new(0.0, 0.0, d) + Vector3::new(a, 0.0, 0.0)),
        rot,
    )
}

/// The hand's frame relative to joint 7's: the flange, then −π/4 about z (the hand's mounting).
pub fn hand_offset() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, FLANGE),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_4),
    )
}

/// Every joint's frame in the base frame (its z axis is the joint's axis), then the TCP's.
pub fn forward(q: &[f64; DOF]) -> ([Isometry3<f64>; DOF], Isometry3<f64>) {
    let mut frames = [Isometry3::identity(); DOF];
    let mut t = Isometry3::identity();
    for (i, frame) in frames.iter_mut().enumerate() {
        t = t * joint_offset(i) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[i]);
        *frame = t;
    }
    let tcp = t * hand_offset() * Translation3::new(0.0, 0.0, TCP);
    (frames, tcp)
}

/// The TCP's geometric Jacobian: rows are linear then angular velocity, columns the joints.
pub fn jacobian(q: &[f64; DOF]) -> nalgebra::SMatrix<f64, 6, DOF> {
    let (frames, tcp) = forward(q);
    let p = tcp.translation.vector;
    let mut j = nalgebra::SMatrix::<f64, 6, DOF>::zeros();
    for (i, f) in frames.iter().enumerate() {
        let z = f.rotation * Vector3::z();
        let v = z.cross(&(p - f.translation.vector));
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
    }
    j
}

/// How strongly a step draws the arm towards [`HOME`] in the task's null space, per step, as robosuite's OSC
/// draws its seventh degree of freedom towards the initial joints. Without it the redundant joint drifts until
/// the door's swing drives the arm into its limits.
pub const POSTURE_GAIN: f64 = 0.05;

/// Joint targets that move the TCP by `dp` (base frame) towards orientation `target`, by damped least squares
/// (damping `lambda`), drawing the arm towards [`HOME`] in the task's null space by `posture` of the way (the
/// environment's is [`POSTURE_GAIN`]).
///
/// A joint the step would carry past a limit is held at that limit and the step is solved again on the others
/// (at most once per joint). Clamping afterwards instead lets a held joint keep its share of the motion, so the
/// hand moves off the command and turns, which is where earlier agents learned to stall.
pub fn dls_step(
    q: &[f64; DOF],
    dp: Vector3<f64>,
    target: &UnitQuaternion<f64>,
    lambda: f64,
    posture: f64,
) -> [f64; DOF] {
    let (_, tcp) = forward(q);
    let rot_err = (target * tcp.rotation.inverse()).scaled_axis();
    let err = Vector6::new(dp.x, dp.y, dp.z, rot_err.x, rot_err.y, rot_err.z);
    let j = jacobian(q);
    let posture = (SVector::<f64, DOF>::from(HOME) - SVector::<f64, DOF>::from(*q)) * posture;
    let mut free = [true; DOF];
    // Held joints' displacement up to their limit; zero elsewhere.
    let mut held = SVector::<f64, DOF>::zeros();
    let mut dq = SVector::<f64, DOF>::zeros();
    for _ in 0..=DOF {
        let mut jf = j;
        let mut p = posture;
        for i in (0..DOF).filter(|&i| !free[i]) {
            jf.column_mut(i).fill(0.0);
            p[i] = 0.0;
        }
        let Some(c) = (jf * jf.transpose() + Matrix6::identity() * (lambda * lambda)).cholesky()
        else {
            return *q;
        };
        let task = jf.transpose() * c.solve(&(err - j * held));
        // (I − J⁺J)·p with J⁺ the damped pseudo-inverse: held joints' entries stay 0, as their columns are.
        let null = p - jf.transpose() * c.solve(&(jf * p));
        dq = held + task + null;
        let mut changed = false;
        for i in 0..DOF {
            let t = q[i] + dq[i];
            if free[i] && !(LOWER[i]..=UPPER[i]).contains(&t) {
                free[i] = false;
                held[i] = t.clamp(LOWER[i], UPPER[i]) - q[i];
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let mut out = *q;
    for i in 0..DOF {
        out[i] = (q[i] + dq[i]).clamp(LOWER[i], UPPER[i]);
    }
    out
}
