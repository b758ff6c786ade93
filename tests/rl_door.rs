//! The door environment: determinism, the latch, the reward and the observation layout; the arm's kinematics.

use artigraph::rl::door_env::{
    ARTI_DIM, DoorConfig, DoorEnv, PROPRIO_DIM, Setting, observation_dim, reward,
};
use artigraph::rl::panda;
use nalgebra::Vector3;
use std::f64::consts::FRAC_PI_2;

fn actions(n: usize) -> Vec<[f32; 4]> {
    // A fixed, varied sequence: no randomness in the test itself.
    (0..n)
        .map(|k| {
            let t = k as f32 * 0.7;
            [
                t.sin(),
                (1.3 * t).cos(),
                (0.5 * t).sin() - 0.3,
                (0.9 * t).sin(),
            ]
        })
        .collect()
}

#[test]
fn the_environment_is_deterministic_per_seed() {
    let run = |seed| {
        let mut env = DoorEnv::new(DoorConfig::default(), Setting::WithArti, seed);
        actions(30)
            .iter()
            .map(|a| env.step(a).observation)
            .collect::<Vec<_>>()
    };
    assert_eq!(run(4), run(4));
    // The seed places the door: another seed puts the handle elsewhere.
    let pivot = |seed| {
        DoorEnv::new(DoorConfig::default(), Setting::WithArti, seed)
            .landmarks()
            .0
    };
    assert_eq!(pivot(4), pivot(4));
    assert_ne!(pivot(4), pivot(5));
    let (p, nominal) = (pivot(5), DoorConfig::default().handle_position);
    assert!((p.x as f64 - nominal[0]).abs() <= 0.0201 && (p.y as f64 - nominal[1]).abs() <= 0.0201);
}

#[test]
fn the_latch_holds_until_the_handle_turns() {
    let config = DoorConfig::default();
    let mut env = DoorEnv::new(config.clone(), Setting::WithArti, 0);
    // Pull on the door for a second with the handle untouched: it stays within the latch's play.
    env.push(false, 5.0);
    env.simulate(200);
    assert!(env.handle_angle() < 0.05, "handle {}", env.handle_angle());
    assert!(
        env.hinge_angle() <= config.latch_play + 1e-3,
        "hinge {}",
        env.hinge_angle()
    );
    // Turn the handle past the threshold, still pulling: the door swings open.
    env.push(true, 0.5);
    env.simulate(100);
    assert!(
        env.handle_angle() > config.latch_threshold,
        "handle {}",
        env.handle_angle()
    );
    assert!(
        env.hinge_angle() > 3.0 * config.latch_play,
        "hinge {}",
        env.hinge_angle()
    );
    // Let go of the handle: its spring returns it.
    let turned = env.handle_angle();
    env.push(true, 0.0);
    env.simulate(100);
    assert!(
        env.handle_angle() < turned,
        "{} then {}",
        turned,
        env.handle_angle()
    );
}

#[test]
fn the_reward_is_appendix_e() {
    use Setting::*;
    assert_eq!(reward(0.0, 0.0, WithArti), 0.0);
    let r = reward(FRAC_PI_2 / 2.0, 0.1, WithArti);
    assert!((r - (0.125 + 0.25 * 0.1 / FRAC_PI_2)).abs() < 1e-12, "{r}");
    // Each term is capped at 0.25, and uses the magnitude.
    let r = reward(-3.0, 0.2, WithArti);
    assert!((r - (0.25 + 0.25 * 0.2 / FRAC_PI_2)).abs() < 1e-12, "{r}");
    assert_eq!(reward(0.0, 0.31, WithArti), 1.0);
    assert_eq!(reward(1.0, 0.31, WithoutArti), 1.0);
    assert_eq!(reward(1.0, 0.29, WithoutArti), 0.0);
}

#[test]
fn observations_have_the_documented_layout() {
    assert_eq!(PROPRIO_DIM, 16);
    for setting in [Setting::WithoutArti, Setting::WithArti] {
        let mut env = DoorEnv::new(DoorConfig::default(), setting, 1);
        let step = env.step(&[0.2, 0.0, -0.5, 1.0]);
        let o = &step.observation;
        assert_eq!(o.len(), observation_dim(setting));
        let q = env.joint_angles();
        let tcp = env.tcp();
        for i in 0..7 {
            assert_eq!(o[i], q[i] as f32);
        }
        assert_eq!(&o[7..9], &env.finger_positions().map(|v| v as f32));
        for k in 0..3 {
            assert_eq!(o[9 + k], tcp.translation.vector[k] as f32);
        }
        let norm: f32 = o[12..16].iter().map(|v| v * v).sum();
        assert!((norm - 1.0).abs() < 1e-5);
        assert_eq!(o[12], tcp.rotation.w as f32);
        if setting == Setting::WithArti {
            assert_eq!(o.len(), PROPRIO_DIM + ARTI_DIM);
            assert_eq!(o[16], env.handle_angle() as f32);
            assert_eq!(o[17], env.hinge_angle() as f32);
        }
    }
    // A non-finite action is a zero command, not a crash.
    let mut env = DoorEnv::new(DoorConfig::default(), Setting::WithArti, 1);
    let step = env.step(&[f32::NAN, f32::INFINITY, 0.0, 0.0]);
    assert!(step.observation.iter().all(|v| v.is_finite()));
}

#[test]
fn the_episode_ends_at_the_horizon() {
    let config = DoorConfig {
        horizon: 5,
        ..DoorConfig::default()
    };
    let mut env = DoorEnv::new(config, Setting::WithoutArti, 2);
    let done: Vec<bool> = (0..5).map(|_| env.step(&[0.0; 4]).done).collect();
    assert_eq!(done, [false, false, false, false, true]);
}

#[test]
fn panda_kinematics_match_the_published_frames() {
    // All joints at zero: the arm stands straight, the flange 0.107 m below joint 7 pointing down.
    let (_, tcp) = panda::forward(&[0.0; 7]);
    let p = tcp.translation.vector;
    let z = 0.333 + 0.316 + 0.384 - panda::FLANGE - panda::TCP;
    assert!((p - Vector3::new(0.088, 0.0, z)).norm() < 1e-9, "{p}");
    // The Jacobian agrees with finite differences of the forward kinematics.
    let q = panda::HOME;
    let j = panda::jacobian(&q);
    for i in 0..7 {
        let mut q2 = q;
        q2[i] += 1e-6;
        let d = (panda::forward(&q2).1.translation.vector
            - panda::forward(&q).1.translation.vector)
            / 1e-6;
        for r in 0..3 {
            assert!(
                (d[r] - j[(r, i)]).abs() < 1e-4,
                "joint {i} row {r}: {} vs {}",
                d[r],
                j[(r, i)]
            );
        }
    }
    // One damped-least-squares step moves the TCP by about the asked displacement and keeps the hand's orientation.
    let start = panda::forward(&q).1;
    let dp = Vector3::new(0.01, -0.005, -0.01);
    let next = panda::forward(&panda::dls_step(&q, dp, &start.rotation, 0.01, 0.0)).1;
    assert!((next.translation.vector - start.translation.vector - dp).norm() < 1e-3);
    assert!((next.rotation * start.rotation.inverse()).angle() < 1e-3);
}

#[test]
fn a_step_holds_a_joint_at_its_limit_and_moves_the_hand_with_the_others() {
    // The base turned to its limit, and a command along the circle it turns on: the base cannot take its share,
    // so the step is solved again with it held and joint 3 (vertical at this pose too) carries the hand.
    let mut q = panda::HOME;
    q[0] = panda::UPPER[0] - 1e-3;
    let hold = panda::forward(&q).1.rotation;
    let mut now = q;
    for _ in 0..5 {
        let here = panda::forward(&now).1.translation.vector;
        let along = Vector3::new(-here.y, here.x, 0.0).normalize() * 0.01;
        let next = panda::dls_step(&now, along, &hold, 0.05, 0.0);
        for (i, q) in next.iter().enumerate() {
            assert!(
                (panda::LOWER[i]..=panda::UPPER[i]).contains(q),
                "joint {i} at {q} outside its limits"
            );
        }
        assert_eq!(
            next[0],
            panda::UPPER[0],
            "the base was not held at its limit"
        );
        let moved = panda::forward(&next).1;
        let got = moved.translation.vector - here;
        assert!(
            (got - along).norm() < 0.2 * along.norm(),
            "asked {along:?}, moved {got:?}"
        );
        assert!((moved.rotation * hold.inverse()).angle() < 0.01);
        now = next;
    }
}

#[test]
fn a_still_command_draws_the_arm_towards_home_without_moving_the_hand() {
    let mut q = panda::HOME;
    q[2] += 0.6;
    q[0] -= 0.3;
    let start = panda::forward(&q).1;
    let home_dist = |q: &[f64; 7]| {
        q.iter()
            .zip(panda::HOME)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let mut now = q;
    for _ in 0..50 {
        // The hand is held where it started: the step's target is the start, as the environment's hold is.
        let here = panda::forward(&now).1.translation.vector;
        now = panda::dls_step(
            &now,
            start.translation.vector - here,
            &start.rotation,
            0.05,
            panda::POSTURE_GAIN,
        );
    }
    let end = panda::forward(&now).1;
    assert!(
        home_dist(&now) < 0.6 * home_dist(&q),
        "{} -> {}",
        home_dist(&q),
        home_dist(&now)
    );
    assert!((end.translation.vector - start.translation.vector).norm() < 2e-3);
    assert!((end.rotation * start.rotation.inverse()).angle() < 1e-2);
}
