//! SAC learns a tiny continuous-control task, and its parts behave: the replay ring, the squashed policy.

use artigraph::device::DeviceChoice;
use artigraph::rl::replay::{ReplayBuffer, Transition};
use artigraph::rl::sac::{Sac, SacConfig, q_ceiling};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// A point on a line must reach 0: x' = x + 0.25·a, reward −|x'|, 10 steps from x₀ in [−1, 1].
struct Reach {
    x: f32,
}

impl Reach {
    fn step(&mut self, a: f32) -> f32 {
        self.x = (self.x + 0.25 * a.clamp(-1.0, 1.0)).clamp(-1.5, 1.5);
        -self.x.abs()
    }
}

/// Mean |x| after 10 steps of `policy`, over starts spread across [−1, 1].
fn final_distance(mut policy: impl FnMut(f32) -> f32) -> f32 {
    let starts: Vec<f32> = (0..9).map(|k| -1.0 + 0.25 * k as f32).collect();
    let mut total = 0.0;
    for &x0 in &starts {
        let mut env = Reach { x: x0 };
        for _ in 0..10 {
            let a = policy(env.x);
            env.step(a);
        }
        total += env.x.abs();
    }
    total / starts.len() as f32
}

#[test]
fn sac_learns_to_reach_a_1d_target() {
    let config = SacConfig::new()
        .with_hidden(64)
        .with_batch_size(64)
        .with_learning_rate(3e-3)
        .with_gamma(0.9)
        .with_warmup_steps(200);
    let device = DeviceChoice::Flex.device();
    let mut agent = Sac::new(config, 1, 1, &device, 7);
    let mut buffer = ReplayBuffer::new(10_000, 1, 1);
    let mut rng = StdRng::seed_from_u64(3);
    let untrained = final_distance(|x| agent.act(&[x], true)[0]);
    let mut env = Reach { x: 0.8 };
    let mut starts = [0.8f32, -0.6, 0.3, -0.9, 0.5, -0.2, 1.0, -1.0]
        .into_iter()
        .cycle();
    let mut stats = Vec::new();
    for step in 0..1500 {
        if step % 10 == 0 {
            env = Reach {
                x: starts.next().unwrap(),
            };
        }
        let obs = vec![env.x];
        let action = if step < 200 {
            agent.random_action()
        } else {
            agent.act(&obs, false)
        };
        let reward = env.step(action[0]);
        buffer
            .push(&Transition {
                obs,
                action,
                reward,
                next_obs: vec![env.x],
                terminal: false,
            })
            .unwrap();
        if step >= 200 {
            let batch = buffer.sample(64, &mut rng).unwrap();
            stats.push(agent.update(&batch));
        }
    }
    let trained = final_distance(|x| agent.act(&[x], true)[0]);
    eprintln!("mean final distance: {untrained} untrained, {trained} trained");
    assert!(
        stats
            .iter()
            .all(|s| s.critic_loss.is_finite() && s.alpha > 0.0)
    );
    assert!(
        trained < 0.1 && trained < untrained / 3.0,
        "mean final distance {trained} after training, {untrained} before"
    );
}

#[test]
fn the_replay_ring_overwrites_the_oldest_and_refuses_bad_shapes() {
    let mut buffer = ReplayBuffer::new(3, 2, 1);
    let t = |r: f32| Transition {
        obs: vec![r, r],
        action: vec![r],
        reward: r,
        next_obs: vec![r, r],
        terminal: r > 3.5,
    };
    for r in 1..=4 {
        buffer.push(&t(r as f32)).unwrap();
    }
    assert_eq!(buffer.len(), 3);
    let mut rng = StdRng::seed_from_u64(0);
    let batch = buffer.sample(200, &mut rng).unwrap();
    let mut seen: Vec<f32> = batch.reward.clone();
    seen.sort_by(f32::total_cmp);
    seen.dedup();
    assert_eq!(
        seen,
        [2.0, 3.0, 4.0],
        "the first transition was overwritten"
    );
    for (k, &r) in batch.reward.iter().enumerate() {
        assert_eq!(batch.obs[2 * k], r);
        assert_eq!(batch.terminal[k], if r > 3.5 { 1.0 } else { 0.0 });
    }
    let bad = Transition {
        obs: vec![0.0],
        ..t(1.0)
    };
    assert!(buffer.push(&bad).is_err());
    assert!(ReplayBuffer::new(4, 2, 1).sample(1, &mut rng).is_none());
}

#[test]
fn policy_actions_stay_in_the_action_box() {
    let device = DeviceChoice::Ndarray.device();
    let mut agent = Sac::new(SacConfig::new().with_hidden(16), 3, 2, &device, 1);
    // Large observations push the pre-squash Gaussian far out; tanh keeps every action in [−1, 1].
    for k in 0..20 {
        let obs = [100.0 * k as f32, -200.0, 0.5];
        for deterministic in [false, true] {
            let a = agent.act(&obs, deterministic);
            assert_eq!(a.len(), 2);
            assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)), "{a:?}");
        }
    }
    assert!(
        agent
            .random_action()
            .iter()
            .all(|v| (-1.0..=1.0).contains(v))
    );
}

/// The cause of the collapsed seed's growing α: past the clamp's ends log σ gets no gradient, so no entropy bonus
/// can widen a policy whose σ fell below e⁻²⁰. The smooth bound always passes one back.
#[test]
fn the_smooth_log_std_bound_always_passes_a_gradient() {
    use artigraph::rl::sac::bound_log_std;
    use burn::prelude::*;
    let device = DeviceChoice::Ndarray.device().autodiff();
    let grads_of = |smooth: bool| {
        let raw = Tensor::<2>::from_floats([[-30.0, -3.0, 0.0, 1.0, 5.0]], &device).require_grad();
        let bounded = bound_log_std(raw.clone(), smooth);
        let values: Vec<f32> = bounded.clone().into_data().try_to_vec::<f32>().unwrap();
        let grads = bounded.sum().backward();
        let grad: Vec<f32> = raw
            .grad(&grads)
            .unwrap()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        (values, grad)
    };
    let (clamped, clamp_grad) = grads_of(false);
    assert_eq!(clamped, vec![-20.0, -3.0, 0.0, 1.0, 2.0]);
    assert_eq!(clamp_grad, vec![0.0, 1.0, 1.0, 1.0, 0.0]);
    let (smooth, smooth_grad) = grads_of(true);
    assert!(
        smooth.iter().all(|v| (-5.0..=2.0).contains(v)),
        "{smooth:?}"
    );
    assert!(smooth.windows(2).all(|w| w[0] < w[1]), "{smooth:?}");
    assert!(smooth_grad.iter().all(|&g| g > 0.0), "{smooth_grad:?}");
}

/// 256 transitions between (x, −x) and (−x, x), x = sin(0.37 k), with the given action and reward of x.
fn swinging_buffer(action: impl Fn(f32) -> f32, reward: impl Fn(f32) -> f32) -> ReplayBuffer {
    let mut buffer = ReplayBuffer::new(256, 2, 1);
    for k in 0..256 {
        let x = (k as f32 * 0.37).sin();
        buffer
            .push(&Transition {
                obs: vec![x, -x],
                action: vec![action(x)],
                reward: reward(x),
                next_obs: vec![-x, x],
                terminal: false,
            })
            .unwrap();
    }
    buffer
}

/// α grows while the policy's entropy is below the target; with an unreachable target it would grow for ever,
/// and the bound stops it at `max_alpha`.
#[test]
fn alpha_stays_within_its_bound() {
    let device = DeviceChoice::Ndarray.device();
    let buffer = swinging_buffer(|x| x.signum() * 0.5, |x| x);
    let final_alpha = |max_alpha: Option<f64>| {
        let config = SacConfig::new()
            .with_hidden(16)
            .with_batch_size(32)
            .with_learning_rate(0.05)
            .with_initial_alpha(0.05)
            .with_target_entropy(Some(50.0))
            .with_max_alpha(max_alpha);
        let mut agent = Sac::new(config, 2, 1, &device, 2);
        let mut rng = StdRng::seed_from_u64(5);
        let mut alphas = Vec::new();
        for _ in 0..60 {
            let batch = buffer.sample(32, &mut rng).unwrap();
            alphas.push(agent.update(&batch).alpha);
        }
        alphas
    };
    let free = final_alpha(None);
    assert!(*free.last().unwrap() > 0.2, "unbounded α ended at {free:?}");
    let bounded = final_alpha(Some(0.1));
    assert!(bounded.iter().all(|&a| a <= 0.1 + 1e-6), "{bounded:?}");
    assert!(*bounded.last().unwrap() > 0.099, "{bounded:?}");
}

/// Every step pays 1 and γ is 0.5, so the true soft value is about 2. Told that no step pays more than 0.25, the
/// targets are clipped at `q_ceiling` and the critics settle at it; left unbounded they pass it.
#[test]
fn a_reward_bound_keeps_the_critics_below_what_rewards_can_pay() {
    let device = DeviceChoice::Ndarray.device();
    let buffer = swinging_buffer(|x| x * 0.8, |_| 1.0);
    let run = |reward_max: Option<f64>| {
        let config = SacConfig::new()
            .with_hidden(16)
            .with_batch_size(64)
            .with_learning_rate(0.01)
            .with_gamma(0.5)
            .with_tau(0.05)
            .with_initial_alpha(0.01)
            .with_max_alpha(Some(0.01))
            .with_reward_max(reward_max);
        let mut agent = Sac::new(config, 2, 1, &device, 4);
        let mut rng = StdRng::seed_from_u64(6);
        (0..400)
            .map(|_| agent.update(&buffer.sample(64, &mut rng).unwrap()))
            .collect::<Vec<_>>()
    };
    let ceiling = q_ceiling(0.25, 0.01, 1, 0.5);
    let free = run(None);
    let bounded = run(Some(0.25));
    let last_q = |stats: &[artigraph::rl::sac::UpdateStats]| {
        stats[stats.len() - 50..]
            .iter()
            .map(|s| s.q_mean)
            .sum::<f64>()
            / 50.0
    };
    eprintln!(
        "critics at {} unbounded, {} bounded, ceiling {ceiling}",
        last_q(&free),
        last_q(&bounded)
    );
    assert!(free.iter().all(|s| s.target_clipped == 0.0));
    assert!(
        last_q(&free) > 2.0 * ceiling,
        "unbounded critics at {}",
        last_q(&free)
    );
    assert!(
        bounded.last().unwrap().target_clipped > 0.5,
        "{:?}",
        bounded.last()
    );
    assert!(
        (last_q(&bounded) - ceiling).abs() < 0.1,
        "bounded critics at {} against a ceiling of {ceiling}",
        last_q(&bounded)
    );
}

#[test]
fn the_ceiling_is_what_the_rewards_and_the_widest_policy_pay() {
    // 1 a step for ever at γ = 0.99 is 100; a uniform policy on [−1, 1]⁴ adds α·4·ln 2 a step.
    assert!((q_ceiling(1.0, 0.0, 4, 0.99) - 100.0).abs() < 1e-9);
    let with_entropy = q_ceiling(1.0, 0.1, 4, 0.99);
    assert!((with_entropy - (1.0 + 0.4 * std::f64::consts::LN_2) * 100.0).abs() < 1e-9);
}
