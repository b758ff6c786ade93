//! The paper's Table 2 task on rapier3d: a Panda-like arm must turn a latched lever handle and swing a door
//! past 0.3 rad. The arm and the door are rapier multibodies (reduced coordinates, so joint angles are exact);
//! actions are TCP delta positions plus a gripper command, turned into joint motor targets by damped least
//! squares, as robosuite's operational-space controller turns them into torques.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng, rngs::StdRng};
use rapier3d::prelude::*;
use std::f64::consts::FRAC_PI_2;

use super::panda::{self, DOF};

/// What the observation carries, and how the reward is shaped (Appendix E).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Setting {
    /// Proprioception only; reward 1 on success, else 0.
    WithoutArti,
    /// Handle and hinge angles in the observation and in the shaped reward.
    WithArti,
    /// As `with-arti`, but the handle and hinge angles the policy sees, in training as in evaluation, are the
    /// project's decomposer's readings of the door's cloud; the reward stays on the simulator's angles.
    WithPredictedArti,
}

impl Setting {
    /// The observation carries the handle and hinge angles and the reward is shaped by them.
    pub fn informed(self) -> bool {
        self != Setting::WithoutArti
    }

    /// The angles in the observation are the decomposer's readings.
    pub fn predicted(self) -> bool {
        self == Setting::WithPredictedArti
    }

    /// The name of the setting on the command line, in run folders and in Table 2.
    pub fn name(self) -> &'static str {
        match self {
            Setting::WithoutArti => "without-arti",
            Setting::WithArti => "with-arti",
            Setting::WithPredictedArti => "with-predicted-arti",
        }
    }
}

/// Control rate, horizon and the door's geometry and randomisation.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DoorConfig {
    /// Physics steps per control step (control at 20 Hz).
    pub substeps: usize,
    pub horizon: usize,
    /// Largest TCP displacement per control step, metres (an action of 1).
    pub max_delta: f64,
    /// The hinge opens only once the handle is past this, radians.
    pub latch_threshold: f64,
    /// Hinge travel while latched, radians.
    pub latch_play: f64,
    pub hinge_limit: f64,
    pub handle_limit: f64,
    /// Handle return spring, N·m/rad per unit inertia (rapier's acceleration-based motor).
    pub handle_spring: f64,
    /// The lever's pivot in the robot's base frame before randomisation; the door is yawed about it.
    pub handle_position: [f64; 3],
    /// ± metres on x and y, and ± radians of yaw, drawn per episode.
    pub position_noise: f64,
    pub yaw_noise: f64,
    /// Success: the hinge past this, radians.
    pub success_angle: f64,
}

impl Default for DoorConfig {
    fn default() -> Self {
        Self {
            substeps: 10,
            horizon: 500,
            max_delta: 0.03,
            latch_threshold: 0.5,
            latch_play: 0.02,
            hinge_limit: 1.5,
            handle_limit: FRAC_PI_2,
            handle_spring: 100.0,
            handle_position: [0.56, 0.06, 0.35],
            position_noise: 0.02,
            yaw_noise: 0.25,
            success_angle: 0.3,
        }
    }
}

/// The most [`reward`] pays in a step.
pub const MAX_REWARD: f64 = 1.0;

/// Appendix E's reward: 1 once the hinge is past 0.3 rad; otherwise, in `with-arti`, a quarter for each of the
/// handle and hinge angles as fractions of π/2, each capped at 0.25; in `without-arti`, 0.
pub fn reward(q_handle: f64, q_hinge: f64, setting: Setting) -> f64 {
    if q_hinge > 0.3 {
        1.0
    } else if setting.informed() {
        (0.25 * (q_handle / FRAC_PI_2).abs()).min(0.25)
            + (0.25 * (q_hinge / FRAC_PI_2).abs()).min(0.25)
    } else {
        0.0
    }
}

/// The observation's layout: 7 joint angles, 2 finger positions, TCP position (3) and orientation quaternion
/// (w, x, y, z), then in `with-arti` the handle and hinge angles.
pub const PROPRIO_DIM: usize = DOF + 2 + 3 + 4;
pub const ARTI_DIM: usize = 2;

pub fn observation_dim(setting: Setting) -> usize {
    PROPRIO_DIM + if setting.informed() { ARTI_DIM } else { 0 }
}

/// Finger travel, metres: open at the full value.
const FINGER_TRAVEL: f32 = 0.04;
pub(crate) const HINGE_WIDTH: f32 = 0.5;
pub(crate) const PANEL_HEIGHT: f32 = 0.8;
pub(crate) const PANEL_THICKNESS: f32 = 0.03;
pub(crate) const LEVER_LENGTH: f32 = 0.12;
/// The lever's height above the panel's foot and the gap between it and the panel.
pub(crate) const HANDLE_HEIGHT: f32 = 0.35;
pub(crate) const HANDLE_STANDOFF: f32 = 0.05;
/// The frame: a post beside the hinge, this half-width, centred here in the hinge's frame (x, y).
pub(crate) const POST_HALF: f32 = 0.03;
pub(crate) const POST_CENTRE: [f32; 2] = [0.04, -0.04];
/// The lever's bar and the stem that holds it off the panel: half thicknesses.
pub(crate) const LEVER_HALF: f32 = 0.012;
pub(crate) const STEM_HALF: f32 = 0.008;
/// A light damper on the hinge, so a pushed door does not swing on for ever.
const HINGE_DAMPING: f32 = 0.2;
const ARM_STIFFNESS: f32 = 2000.0;
const ARM_DAMPING: f32 = 90.0;
/// The arm's links: balls of this radius, whose density gives each link about 1.4 kg.
const LINK_RADIUS: f32 = 0.055;
const LINK_DENSITY: f32 = 2000.0;

/// The lever's pivot in the hinge's frame (the frame body's): off the panel's robot side (−x), near its free edge.
pub(crate) fn lever_pivot() -> [f32; 3] {
    [
        -PANEL_THICKNESS / 2.0 - HANDLE_STANDOFF,
        HINGE_WIDTH - 0.06,
        HANDLE_HEIGHT,
    ]
}

/// One step's result.
#[derive(Debug, Clone)]
pub struct Step {
    pub observation: Vec<f32>,
    pub reward: f64,
    /// The hinge is past the success angle now.
    pub success: bool,
    /// The horizon is reached. Episodes run to it, as robosuite's do, so a door held open keeps paying 1.
    pub done: bool,
}

pub struct DoorEnv {
    config: DoorConfig,
    setting: Setting,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    ccd: CCDSolver,
    soft_bodies: SoftBodySet,
    params: IntegrationParameters,
    arm: [RigidBodyHandle; DOF],
    fingers: [RigidBodyHandle; 2],
    frame: RigidBodyHandle,
    hinge: RigidBodyHandle,
    handle: RigidBodyHandle,
    /// The TCP orientation the controller holds.
    hold: UnitQuaternion<f64>,
    steps: usize,
}

fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let r = iso.rotation;
    Pose::from_parts(
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(r.i as f32, r.j as f32, r.k as f32, r.w as f32),
    )
}

/// The joint frame whose x axis (rapier's free axis) is z: rapier frees AngX or LinX, DH turns about z.
fn z_as_x() -> Pose {
    Pose::from_rotation(Rotation::from_axis_angle(
        Vec3::Y,
        -std::f32::consts::FRAC_PI_2,
    ))
}

/// The bodies, colliders and multibody joints of an episode's world while it is built. The insertion order is
/// the world's, and rapier's handles and so its simulation follow it.
#[derive(Default)]
struct Scene {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    joints: MultibodyJointSet,
}

impl Scene {
    /// The arm: a fixed base, seven links on revolute joints at Franka's DH frames, each link a row of balls
    /// along the segment to the next joint's origin. Returns the base and the links.
    fn add_arm(&mut self) -> (RigidBodyHandle, [RigidBodyHandle; DOF]) {
        let base = self.bodies.insert(RigidBodyBuilder::fixed());
        self.colliders.insert_with_parent(
            ColliderBuilder::cylinder(0.1, 0.1).translation(Vec3::new(0.0, 0.0, 0.1)),
            base,
            &mut self.bodies,
        );
        let (frames, _) = panda::forward(&panda::HOME);
        let mut parent = base;
        let mut arm = [base; DOF];
        for i in 0..DOF {
            let link = self.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(to_pose(&frames[i]))
                    .gravity_scale(0.0)
                    .can_sleep(false),
            );
            // Balls along the segment to the next joint's origin, in this link's frame.
            let next = if i + 1 < DOF {
                panda::joint_offset(i + 1).translation.vector
            } else {
                Vector3::new(0.0, 0.0, panda::FLANGE)
            };
            let end = Vec3::new(next.x as f32, next.y as f32, next.z as f32);
            let balls = 1 + (end.length() / LINK_RADIUS).ceil() as usize;
            for k in 0..balls {
                let at = end * (k as f32 / (balls - 1).max(1) as f32);
                self.colliders.insert_with_parent(
                    ColliderBuilder::ball(LINK_RADIUS)
                        .translation(at)
                        .density(LINK_DENSITY / balls as f32),
                    link,
                    &mut self.bodies,
                );
            }
            let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(to_pose(&panda::joint_offset(i)) * z_as_x())
                .local_frame2(z_as_x())
                .contacts_enabled(false)
                .limits(
                    JointAxis::AngX,
                    [panda::LOWER[i] as f32, panda::UPPER[i] as f32],
                )
                .motor_position(
                    JointAxis::AngX,
                    panda::HOME[i] as f32,
                    ARM_STIFFNESS,
                    ARM_DAMPING,
                );
            self.joints.insert(parent, link, joint, true);
            arm[i] = link;
            parent = link;
        }
        (base, arm)
    }

    /// The hand on link 7 and two fingers sliding along its ±y, fingertips at the TCP; the arm's own contacts
    /// off. Returns the fingers.
    fn add_hand(
        &mut self,
        base: RigidBodyHandle,
        arm: &[RigidBodyHandle; DOF],
    ) -> [RigidBodyHandle; 2] {
        let (frames, _) = panda::forward(&panda::HOME);
        let hand = to_pose(&panda::hand_offset());
        self.colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.03, 0.1, 0.03)
                .position(hand * Pose::from_translation(Vec3::new(0.0, 0.0, 0.03)))
                .density(200.0),
            arm[DOF - 1],
            &mut self.bodies,
        );
        // Two fingers sliding along the hand's ±y, fingertips at the TCP.
        let mut fingers = [base; 2];
        for (k, side) in [1.0f32, -1.0].into_iter().enumerate() {
            let mount = hand
                * Pose::from_parts(
                    Vec3::new(0.0, 0.0, 0.0584),
                    Rotation::from_axis_angle(Vec3::Z, side * std::f32::consts::FRAC_PI_2),
                );
            let world = to_pose(&frames[DOF - 1])
                * mount
                * Pose::from_translation(Vec3::new(FINGER_TRAVEL, 0.0, 0.0));
            let finger = self.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(world)
                    .gravity_scale(0.0)
                    .can_sleep(false),
            );
            self.colliders.insert_with_parent(
                ColliderBuilder::cuboid(0.008, 0.01, 0.0225)
                    .translation(Vec3::new(0.0, 0.0, 0.0225))
                    .friction(1.5)
                    .density(500.0),
                finger,
                &mut self.bodies,
            );
            let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_PRISMATIC_AXES)
                .local_frame1(mount)
                .local_frame2(Pose::IDENTITY)
                .contacts_enabled(false)
                .limits(JointAxis::LinX, [0.0, FINGER_TRAVEL])
                .motor_position(JointAxis::LinX, FINGER_TRAVEL, ARM_STIFFNESS, ARM_DAMPING);
            self.joints.insert(arm[DOF - 1], finger, joint, true);
            fingers[k] = finger;
        }

        // Rapier's multibodies collide with themselves by default; the arm's neighbouring links overlap.
        if let Some(link) = self.joints.rigid_body_link(arm[0]).copied()
            && let Some(mb) = self.joints.get_multibody_mut(link.multibody)
        {
            mb.set_self_contacts_enabled(false);
        }

        fingers
    }

    /// The door: a fixed frame, the panel on a vertical hinge, the lever on the panel, placed by `rng` within the
    /// configured noise. Returns the frame, the panel and the lever.
    fn add_door(
        &mut self,
        config: &DoorConfig,
        rng: &mut StdRng,
    ) -> (RigidBodyHandle, RigidBodyHandle, RigidBodyHandle) {
        let dx = rng.random_range(-1.0..=1.0) * config.position_noise;
        let dy = rng.random_range(-1.0..=1.0) * config.position_noise;
        let yaw = rng.random_range(-1.0..=1.0) * config.yaw_noise;
        let [x, y, z] = config.handle_position;
        let pivot = Vec3::from(lever_pivot());
        let frame_pose =
            Isometry3::from_parts(
                nalgebra::Translation3::new(x + dx, y + dy, z),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ) * nalgebra::Translation3::new(-pivot.x as f64, -pivot.y as f64, -pivot.z as f64);
        let frame = self
            .bodies
            .insert(RigidBodyBuilder::fixed().pose(to_pose(&frame_pose)));
        self.colliders.insert_with_parent(
            ColliderBuilder::cuboid(POST_HALF, POST_HALF, PANEL_HEIGHT / 2.0).translation(
                Vec3::new(POST_CENTRE[0], POST_CENTRE[1], PANEL_HEIGHT / 2.0),
            ),
            frame,
            &mut self.bodies,
        );
        let frame_pose = to_pose(&frame_pose);
        let hinge = self.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(frame_pose)
                .can_sleep(false),
        );
        self.colliders.insert_with_parent(
            ColliderBuilder::cuboid(PANEL_THICKNESS / 2.0, HINGE_WIDTH / 2.0, PANEL_HEIGHT / 2.0)
                .translation(Vec3::new(0.0, HINGE_WIDTH / 2.0, PANEL_HEIGHT / 2.0))
                .density(100.0),
            hinge,
            &mut self.bodies,
        );
        let hinge_joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(z_as_x())
            .local_frame2(z_as_x())
            .limits(JointAxis::AngX, [0.0, config.latch_play as f32])
            .motor_velocity(JointAxis::AngX, 0.0, HINGE_DAMPING);
        self.joints.insert(frame, hinge, hinge_joint, true);
        // The lever's pivot stands off the panel's robot side (−x); it points back towards the hinge (−y) and
        // turns about the panel's normal: positive angles push its free end down.
        let handle = self.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(frame_pose * Pose::from_translation(pivot))
                .gravity_scale(0.0)
                .can_sleep(false),
        );
        self.colliders.insert_with_parent(
            ColliderBuilder::cuboid(LEVER_HALF, LEVER_LENGTH / 2.0, LEVER_HALF)
                .translation(Vec3::new(0.0, -LEVER_LENGTH / 2.0, 0.0))
                .friction(1.0)
                .density(300.0),
            handle,
            &mut self.bodies,
        );
        self.colliders.insert_with_parent(
            ColliderBuilder::cuboid(HANDLE_STANDOFF / 2.0, STEM_HALF, STEM_HALF)
                .translation(Vec3::new(HANDLE_STANDOFF / 2.0, 0.0, 0.0)),
            handle,
            &mut self.bodies,
        );
        let handle_joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(Pose::from_translation(pivot))
            .local_frame2(Pose::IDENTITY)
            .limits(JointAxis::AngX, [0.0, config.handle_limit as f32])
            .motor_position(
                JointAxis::AngX,
                0.0,
                config.handle_spring as f32,
                2.0 * (config.handle_spring as f32).sqrt(),
            );
        self.joints.insert(hinge, handle, handle_joint, true);

        (frame, hinge, handle)
    }
}

impl DoorEnv {
    /// A fresh episode: the door placed by `seed` within the configured noise, the arm at home.
    pub fn new(config: DoorConfig, setting: Setting, seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let params = IntegrationParameters {
            dt: 1.0 / (20.0 * config.substeps as f32),
            ..IntegrationParameters::default()
        };
        let mut scene = Scene::default();
        let (base, arm) = scene.add_arm();
        let fingers = scene.add_hand(base, &arm);
        let (frame, hinge, handle) = scene.add_door(&config, &mut rng);
        let Scene {
            bodies,
            colliders,
            joints: multibody_joints,
        } = scene;
        let mut env = Self {
            hold: panda::forward(&panda::HOME).1.rotation,
            config,
            setting,
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::new(),
            narrow_phase: NarrowPhase::new(),
            ccd: CCDSolver::new(),
            soft_bodies: SoftBodySet::new(),
            params,
            arm,
            fingers,
            frame,
            hinge,
            handle,
            steps: 0,
        };
        env.set_arm_coordinates(&panda::HOME);
        env
    }

    /// Puts the arm's joints at `q` (and the fingers open), as a reset does, with no motion.
    fn set_arm_coordinates(&mut self, q: &[f64; DOF]) {
        let current = self.joint_angles();
        let Some(link) = self.multibody_joints.rigid_body_link(self.arm[0]).copied() else {
            return;
        };
        let Some(multibody) = self.multibody_joints.get_multibody_mut(link.multibody) else {
            return;
        };
        let mut displacement = vec![0.0; multibody.ndofs()];
        for (i, &body) in self.arm.iter().enumerate() {
            if let Some(l) = multibody.links().find(|l| l.rigid_body_handle() == body) {
                displacement[l.assembly_id()] = (q[i] - current[i]) as f32;
            }
        }
        for &body in &self.fingers {
            if let Some(l) = multibody.links().find(|l| l.rigid_body_handle() == body) {
                displacement[l.assembly_id()] = FINGER_TRAVEL - l.joint().coords()[0];
            }
        }
        multibody.apply_displacements(&displacement);
        multibody.forward_kinematics(&self.bodies, false);
        multibody.update_rigid_bodies(&mut self.bodies, false);
    }

    fn coordinate(&self, body: RigidBodyHandle, index: usize) -> f32 {
        self.multibody_joints
            .rigid_body_link(body)
            .and_then(|l| {
                let mb = self.multibody_joints.get_multibody(l.multibody)?;
                Some(mb.link(l.id)?.joint().coords()[index])
            })
            .unwrap_or(0.0)
    }

    pub fn joint_angles(&self) -> [f64; DOF] {
        std::array::from_fn(|i| self.coordinate(self.arm[i], 3) as f64)
    }

    /// Some arm joint is within `margin` radians of one of its limits.
    pub fn at_joint_limit(&self, margin: f64) -> bool {
        self.joint_angles()
            .iter()
            .enumerate()
            .any(|(i, &q)| q < panda::LOWER[i] + margin || q > panda::UPPER[i] - margin)
    }

    pub fn finger_positions(&self) -> [f64; 2] {
        std::array::from_fn(|k| self.coordinate(self.fingers[k], 0) as f64)
    }

    /// The lever's angle, radians; positive is turned down.
    pub fn handle_angle(&self) -> f64 {
        self.coordinate(self.handle, 3) as f64
    }

    /// The door's opening angle, radians.
    pub fn hinge_angle(&self) -> f64 {
        self.coordinate(self.hinge, 3) as f64
    }

    /// World positions of the lever's pivot and of each fingertip, for scripted policies and checks.
    pub fn landmarks(&self) -> (Vec3, [Vec3; 2]) {
        let pivot = self.bodies[self.handle].translation();
        let tips = self
            .fingers
            .map(|f| self.bodies[f].position() * Vec3::new(0.0, 0.0, 0.045));
        (pivot, tips)
    }

    /// World poses of the door's frame, panel and lever bodies. Each body's frame is its joint's anchor, as the
    /// links of [`door_object`](super::door_cloud::door_object) are.
    pub fn door_poses(&self) -> [Isometry3<f64>; 3] {
        [self.frame, self.hinge, self.handle].map(|body| {
            let p = self.bodies[body].position();
            let (t, r) = (p.translation, p.rotation);
            Isometry3::from_parts(
                nalgebra::Translation3::new(t.x as f64, t.y as f64, t.z as f64),
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    r.w as f64, r.x as f64, r.y as f64, r.z as f64,
                )),
            )
        })
    }

    /// The TCP pose in the base frame, from the simulated joint angles.
    pub fn tcp(&self) -> Isometry3<f64> {
        panda::forward(&self.joint_angles()).1
    }

    pub fn setting(&self) -> Setting {
        self.setting
    }

    pub fn config(&self) -> &DoorConfig {
        &self.config
    }

    pub fn observation(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(observation_dim(self.setting));
        out.extend(self.joint_angles().iter().map(|&v| v as f32));
        out.extend(self.finger_positions().iter().map(|&v| v as f32));
        let tcp = self.tcp();
        out.extend(tcp.translation.vector.iter().map(|&v| v as f32));
        let r = tcp.rotation;
        out.extend([r.w, r.i, r.j, r.k].map(|v| v as f32));
        if self.setting.informed() {
            out.push(self.handle_angle() as f32);
            out.push(self.hinge_angle() as f32);
        }
        out
    }

    /// The joint that carries `body` in its multibody.
    fn joint_mut(&mut self, body: RigidBodyHandle) -> Option<&mut GenericJoint> {
        let l = *self.multibody_joints.rigid_body_link(body)?;
        let mb = self.multibody_joints.get_multibody_mut(l.multibody)?;
        Some(&mut mb.link_mut(l.id)?.joint.data)
    }

    fn set_motor(&mut self, body: RigidBodyHandle, axis: JointAxis, target: f32) {
        if let Some(joint) = self.joint_mut(body) {
            joint.set_motor_position(axis, target, ARM_STIFFNESS, ARM_DAMPING);
        }
    }

    /// The latch: the hinge's travel stays within its play until the lever is past the threshold, and is free
    /// once the door has left the latch.
    fn update_latch(&mut self) {
        let open = self.handle_angle() > self.config.latch_threshold
            || self.hinge_angle() > self.config.latch_play + 1e-3;
        let upper = if open {
            self.config.hinge_limit
        } else {
            self.config.latch_play
        } as f32;
        if let Some(joint) = self.joint_mut(self.hinge) {
            joint.set_limits(JointAxis::AngX, [0.0, upper]);
        }
    }

    /// Physics steps without a new command (tests use it to let the world settle).
    pub fn simulate(&mut self, steps: usize) {
        for _ in 0..steps {
            self.update_latch();
            self.pipeline.step(
                Vec3::new(0.0, 0.0, -9.81),
                &self.params,
                &mut self.islands,
                &mut self.broad_phase,
                &mut self.narrow_phase,
                &mut self.bodies,
                &mut self.colliders,
                &mut self.impulse_joints,
                &mut self.multibody_joints,
                &mut self.soft_bodies,
                &mut self.ccd,
                &(),
                &(),
            );
        }
    }

    /// One control step: `action` is TCP dx, dy, dz and the gripper (−1 open, 1 closed), each in [−1, 1].
    pub fn step(&mut self, action: &[f32; 4]) -> Step {
        let a = action.map(|v| {
            if v.is_finite() {
                v.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        });
        let q = self.joint_angles();
        let dp = Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64) * self.config.max_delta;
        let target = panda::dls_step(&q, dp, &self.hold, 0.05, panda::POSTURE_GAIN);
        for (i, &t) in target.iter().enumerate() {
            self.set_motor(self.arm[i], JointAxis::AngX, t as f32);
        }
        let width = FINGER_TRAVEL * (1.0 - a[3]) / 2.0;
        for k in 0..2 {
            self.set_motor(self.fingers[k], JointAxis::LinX, width);
        }
        self.simulate(self.config.substeps);
        self.steps += 1;
        let (q_handle, q_hinge) = (self.handle_angle(), self.hinge_angle());
        let success = q_hinge > self.config.success_angle;
        Step {
            observation: self.observation(),
            reward: reward(q_handle, q_hinge, self.setting),
            success,
            done: self.steps >= self.config.horizon,
        }
    }

    /// Applies a torque about the hinge (tests: a push on the door) or the lever, for the next physics steps.
    pub fn push(&mut self, on_handle: bool, torque: f32) {
        let body = if on_handle { self.handle } else { self.hinge };
        let axis = if on_handle { Vec3::X } else { Vec3::Z };
        if let Some(b) = self.bodies.get_mut(body) {
            let world_axis = b.rotation() * axis;
            b.reset_torques(true);
            b.add_torque(world_axis * torque, true);
        }
    }
}
