//! Soft Actor-Critic (Haarnoja et al., 2018, with automatic entropy tuning) as Burn modules: twin Q networks
//! with Polyak-averaged targets, a tanh-Gaussian policy, and a learned temperature α.

use burn::module::{ModuleMapper, ModuleVisitor, Param};
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid, softplus, tanh};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::replay::Batch;
use crate::atomic::{load_module_checked, save_module_atomic};
use crate::error::Error;
use crate::ops::adam_optimizer;
use std::path::Path;

#[derive(Config, Debug)]
pub struct SacConfig {
    /// Width of both hidden layers of every network.
    #[config(default = 256)]
    pub hidden: usize,
    #[config(default = 7.5e-4)]
    pub learning_rate: f64,
    #[config(default = 0.99)]
    pub gamma: f64,
    /// Polyak factor of the target critics.
    #[config(default = 0.005)]
    pub tau: f64,
    /// Minibatch size; 128 halves an update's cost against rlkit's 256 (the issue leaves it open).
    #[config(default = 128)]
    pub batch_size: usize,
    #[config(default = 1_000_000)]
    pub buffer_capacity: usize,
    #[config(default = 1.0)]
    pub initial_alpha: f64,
    /// The entropy α is tuned towards; −(action dimension) when absent, as the SAC paper sets it.
    pub target_entropy: Option<f64>,
    /// Uniformly random actions before the policy acts, to fill the buffer.
    #[config(default = 1000)]
    pub warmup_steps: usize,
    #[config(default = 1)]
    pub updates_per_step: usize,
    /// Squash the actor's log σ smoothly into [−5, 2] (CleanRL's form). `null` (runs written before it) clamps
    /// it into [−20, 2], as rlkit does: past either end the clamp's gradient is zero, so a state whose σ the
    /// policy drove below e⁻²⁰ keeps log π near +80 for good, and α grows without bound trying to raise an
    /// entropy that no gradient can reach.
    #[config(default = "Some(true)")]
    pub smooth_log_std: Option<bool>,
    /// The largest temperature α may reach. An α near 1 outweighs rewards of at most 1 a step: the policy then
    /// only maximises entropy, and a run that got there never recovered. `null` (runs written before it) is
    /// unbounded.
    #[config(default = "Some(0.2)")]
    pub max_alpha: Option<f64>,
    /// The most reward one step can pay. Set, the soft Bellman target is clipped at the most any policy could
    /// earn, [`q_ceiling`]: a critic whose targets pass it is overestimating itself, and the actor then chases
    /// that error. `null` (runs written before it) leaves the target unbounded.
    pub reward_max: Option<f64>,
}

/// The largest soft value a policy can reach: (r_max + α·|A|·ln 2)/(1 − γ). A tanh-squashed policy's entropy on
/// [−1, 1]^|A| is at most that of the uniform, |A|·ln 2.
pub fn q_ceiling(reward_max: f64, alpha: f64, action_dim: usize, gamma: f64) -> f64 {
    (reward_max + alpha * action_dim as f64 * std::f64::consts::LN_2) / (1.0 - gamma).max(1e-9)
}

/// log σ's range under the hard clamp, as in rlkit and Spinning Up.
const LOG_STD_MIN: f64 = -20.0;
const LOG_STD_MAX: f64 = 2.0;
/// log σ's range under the smooth bound.
const SMOOTH_LOG_STD_MIN: f64 = -5.0;
/// The smallest temperature: log α is kept at or above its logarithm, so that α can always grow again.
const MIN_ALPHA: f64 = 1e-6;

#[derive(Module, Debug)]
pub struct Mlp {
    layers: Vec<Linear>,
}

impl Mlp {
    /// Two hidden layers of `hidden` with ReLU, then a linear output.
    pub fn new(input: usize, hidden: usize, output: usize, device: &Device) -> Self {
        Self {
            layers: vec![
                LinearConfig::new(input, hidden).init(device),
                LinearConfig::new(hidden, hidden).init(device),
                LinearConfig::new(hidden, output).init(device),
            ],
        }
    }

    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len() - 1;
        for (k, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if k < last {
                x = relu(x);
            }
        }
        x
    }
}

/// The twin Q networks over [observation, action].
#[derive(Module, Debug)]
pub struct Critic {
    q1: Mlp,
    q2: Mlp,
}

impl Critic {
    pub fn new(obs_dim: usize, action_dim: usize, hidden: usize, device: &Device) -> Self {
        Self {
            q1: Mlp::new(obs_dim + action_dim, hidden, 1, device),
            q2: Mlp::new(obs_dim + action_dim, hidden, 1, device),
        }
    }

    /// Both estimates, each [batch].
    pub fn forward(&self, obs: Tensor<2>, action: Tensor<2>) -> (Tensor<1>, Tensor<1>) {
        let x = Tensor::cat(vec![obs, action], 1);
        let [batch, _] = x.dims();
        (
            self.q1.forward(x.clone()).reshape([batch]),
            self.q2.forward(x).reshape([batch]),
        )
    }
}

/// The network's log σ output brought into its range: smoothly by a sigmoid (`smooth`), whose gradient is never
/// zero, or by the clamp, whose gradient is zero past either end.
pub fn bound_log_std(raw: Tensor<2>, smooth: bool) -> Tensor<2> {
    if smooth {
        sigmoid(raw) * (LOG_STD_MAX - SMOOTH_LOG_STD_MIN) + SMOOTH_LOG_STD_MIN
    } else {
        raw.clamp(LOG_STD_MIN, LOG_STD_MAX)
    }
}

/// The policy: a Gaussian over pre-squash actions, squashed by tanh into [−1, 1].
#[derive(Module, Debug)]
pub struct Actor {
    net: Mlp,
    action_dim: usize,
    /// log σ = min + (max − min)·sigmoid(raw) rather than a clamp of raw.
    smooth_log_std: bool,
}

impl Actor {
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        hidden: usize,
        smooth_log_std: bool,
        device: &Device,
    ) -> Self {
        Self {
            net: Mlp::new(obs_dim, hidden, 2 * action_dim, device),
            action_dim,
            smooth_log_std,
        }
    }

    /// Mean and log σ, each [batch, action_dim].
    pub fn forward(&self, obs: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let (mean, raw) = self.forward_raw(obs);
        (mean, bound_log_std(raw, self.smooth_log_std))
    }

    /// Mean and the network's log σ before it is bounded.
    fn forward_raw(&self, obs: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let out = self.net.forward(obs);
        let mean = out.clone().narrow(1, 0, self.action_dim);
        (mean, out.narrow(1, self.action_dim, self.action_dim))
    }

    /// The share of `log_std` values (as [`forward`](Self::forward) bounds them) where the bound leaves no
    /// gradient: past the hard clamp's ends, or within 0.01 of the smooth bound's (where sigmoid's slope is below
    /// 1 % of its largest).
    pub fn log_std_pinned(&self, log_std: Tensor<2>) -> f64 {
        let n = log_std.shape().num_elements().max(1);
        let (low, high) = if self.smooth_log_std {
            let span = LOG_STD_MAX - SMOOTH_LOG_STD_MIN;
            (SMOOTH_LOG_STD_MIN + 0.01 * span, LOG_STD_MAX - 0.01 * span)
        } else {
            (LOG_STD_MIN, LOG_STD_MAX)
        };
        let pinned = log_std.clone().lower_equal_elem(low).int().sum()
            + log_std.greater_equal_elem(high).int().sum();
        pinned.into_scalar::<i64>() as f64 / n as f64
    }

    /// A reparameterised sample a = tanh(μ + σ·ε) with `noise` ε ~ N(0, 1), and log π(a|s) [batch].
    pub fn sample(&self, obs: Tensor<2>, noise: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        let (action, log_prob, _) = self.sample_with_log_std(obs, noise);
        (action, log_prob)
    }

    /// [`sample`](Self::sample), with the bounded log σ it drew from [batch, action_dim].
    fn sample_with_log_std(
        &self,
        obs: Tensor<2>,
        noise: Tensor<2>,
    ) -> (Tensor<2>, Tensor<1>, Tensor<2>) {
        let (mean, log_std) = self.forward(obs);
        let [batch, dims] = mean.dims();
        let u = mean + log_std.clone().exp() * noise.clone();
        // log N(u; μ, σ) − log(1 − tanh²u), the second term written as 2(log 2 − u − softplus(−2u)) for stability.
        let gaussian = (noise.powi_scalar(2) * -0.5 - log_std.clone())
            .sum_dim(1)
            .reshape([batch])
            .sub_scalar(0.5 * (2.0 * std::f64::consts::PI).ln() * dims as f64);
        let squash = (u.clone().neg().add_scalar(std::f64::consts::LN_2)
            - softplus(u.clone() * -2.0, 1.0))
            * 2.0;
        let log_prob = gaussian - squash.sum_dim(1).reshape([batch]);
        (tanh(u), log_prob, log_std)
    }

    /// The deterministic action tanh(μ), for evaluation.
    pub fn mean_action(&self, obs: Tensor<2>) -> Tensor<2> {
        tanh(self.forward(obs).0)
    }
}

#[derive(Module, Debug)]
pub struct Temperature {
    log_alpha: Param<Tensor<1>>,
}

impl Temperature {
    pub fn new(alpha: f64, device: &Device) -> Self {
        Self {
            log_alpha: Param::from_tensor(Tensor::from_floats(
                [alpha.max(1e-8).ln() as f32],
                device,
            )),
        }
    }

    pub fn log_alpha(&self) -> Tensor<1> {
        self.log_alpha.val()
    }

    /// The same temperature with α clamped into [`min`, `max`]. The parameter keeps its id, so the optimiser's
    /// state stays attached to it.
    pub fn bounded(self, min: f64, max: f64) -> Self {
        Self {
            log_alpha: self
                .log_alpha
                .map(|t| t.clamp(min.ln(), max.ln()).detach().require_grad()),
        }
    }
}

/// What one update measured.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct UpdateStats {
    pub critic_loss: f64,
    pub actor_loss: f64,
    pub alpha: f64,
    /// −mean log π over the batch.
    pub entropy: f64,
    /// The share of the batch's log σ values at an end of their bound, where the entropy term's gradient
    /// cannot reach σ ([`Actor::log_std_pinned`]).
    pub log_std_pinned: f64,
    /// The critics' mean min(Q₁, Q₂) over the batch, before their step: far past [`q_ceiling`] is divergence.
    pub q_mean: f64,
    /// The share of the batch's Bellman targets that `reward_max`'s ceiling clipped.
    pub target_clipped: f64,
}

/// The agent: networks, targets, temperature and their optimisers.
pub struct Sac {
    pub config: SacConfig,
    /// The autodiff device the networks train on, and its plain form for targets and acting.
    device: Device,
    plain: Device,
    pub actor: Actor,
    pub critic: Critic,
    /// The target critics, on the plain device: never differentiated.
    pub target: Critic,
    pub temperature: Temperature,
    actor_optim: ModuleOptimizer,
    critic_optim: ModuleOptimizer,
    alpha_optim: ModuleOptimizer,
    target_entropy: f64,
    obs_dim: usize,
    action_dim: usize,
    rng: StdRng,
}

/// target ← τ·source + (1 − τ)·target, parameter by parameter in module order.
struct Polyak {
    sources: std::vec::IntoIter<Tensor<1>>,
    tau: f64,
}

struct Collect(Vec<Tensor<1>>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val();
        let n = t.shape().num_elements();
        self.0.push(t.reshape([n]));
    }
}

impl ModuleMapper for Polyak {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let Some(source) = self.sources.next() else {
            return param;
        };
        let tau = self.tau;
        param.map(|t| {
            let shape = t.shape();
            let source = source.to_device(&t.device()).reshape(shape);
            (source * tau + t * (1.0 - tau)).detach()
        })
    }
}

impl Sac {
    /// Fresh networks on `device` (a plain device; training uses its autodiff form), seeded by `seed`.
    pub fn new(
        config: SacConfig,
        obs_dim: usize,
        action_dim: usize,
        device: &Device,
        seed: u64,
    ) -> Self {
        // The initial weights come from the backend's generator: seeded here, a run repeats per seed.
        device.seed(seed);
        let train = device.clone().autodiff();
        let smooth = config.smooth_log_std == Some(true);
        let actor = Actor::new(obs_dim, action_dim, config.hidden, smooth, &train);
        let critic = Critic::new(obs_dim, action_dim, config.hidden, &train);
        let target = critic.valid();
        let optimizer = AdamConfig::new();
        Self {
            target_entropy: config.target_entropy.unwrap_or(-(action_dim as f64)),
            temperature: Temperature::new(
                config
                    .initial_alpha
                    .min(config.max_alpha.unwrap_or(f64::INFINITY)),
                &train,
            ),
            actor,
            critic,
            target,
            actor_optim: adam_optimizer(&optimizer),
            critic_optim: adam_optimizer(&optimizer),
            alpha_optim: adam_optimizer(&optimizer),
            config,
            device: train,
            plain: device.clone(),
            obs_dim,
            action_dim,
            rng: StdRng::seed_from_u64(seed),
        }
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    pub fn alpha(&self) -> f64 {
        self.temperature.log_alpha().into_scalar::<f64>().exp()
    }

    /// Standard normal noise from the agent's own generator, so runs repeat per seed.
    fn noise(&mut self, batch: usize, device: &Device) -> Tensor<2> {
        let n = batch * self.action_dim;
        let mut values = Vec::with_capacity(n + 1);
        while values.len() < n {
            // Box–Muller.
            let u1: f64 = self.rng.random_range(f64::EPSILON..1.0);
            let u2: f64 = self.rng.random();
            let r = (-2.0 * u1.ln()).sqrt();
            let theta = 2.0 * std::f64::consts::PI * u2;
            values.push((r * theta.cos()) as f32);
            values.push((r * theta.sin()) as f32);
        }
        values.truncate(n);
        Tensor::from_data(TensorData::new(values, [batch, self.action_dim]), device)
    }

    /// Restarts the agent's generator from `seed` (each episode's own), so that a resumed run draws what an
    /// uninterrupted one does.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = StdRng::seed_from_u64(seed);
    }

    /// A uniformly random action, for warm-up.
    pub fn random_action(&mut self) -> Vec<f32> {
        (0..self.action_dim)
            .map(|_| self.rng.random_range(-1.0f32..=1.0))
            .collect()
    }

    /// The policy's action for one observation: sampled in training, tanh(μ) when `deterministic`.
    pub fn act(&mut self, obs: &[f32], deterministic: bool) -> Vec<f32> {
        let device = self.plain.clone();
        let actor = self.actor.valid();
        let obs = Tensor::<2>::from_data(TensorData::new(obs.to_vec(), [1, self.obs_dim]), &device);
        let action = if deterministic {
            actor.mean_action(obs)
        } else {
            let noise = self.noise(1, &device);
            actor.sample(obs, noise).0
        };
        action
            .into_data()
            .try_to_vec_as()
            .unwrap_or_else(|_| vec![0.0; self.action_dim])
    }

    /// One gradient step of the critics, the actor and α on `batch`, then the targets' Polyak step.
    pub fn update(&mut self, batch: &Batch) -> UpdateStats {
        let device = self.device.clone();
        let plain = self.plain.clone();
        let n = batch.len;
        let tensor = |values: &[f32], cols: usize, device: &Device| {
            Tensor::<2>::from_data(TensorData::new(values.to_vec(), [n, cols]), device)
        };
        let obs = tensor(&batch.obs, self.obs_dim, &device);
        let action = tensor(&batch.action, self.action_dim, &device);
        let alpha = self.alpha();
        let mut target_clipped = 0.0;

        // The soft Bellman target, from the target critics and a fresh action at s'.
        let target_q = {
            let next_obs = tensor(&batch.next_obs, self.obs_dim, &plain);
            let noise = self.noise(n, &plain);
            let (next_action, next_log_prob) = self.actor.valid().sample(next_obs.clone(), noise);
            let (q1, q2) = self.target.forward(next_obs, next_action);
            let soft = q1.min_pair(q2) - next_log_prob * alpha;
            let reward = Tensor::<1>::from_data(TensorData::new(batch.reward.clone(), [n]), &plain);
            let live = Tensor::<1>::from_data(
                TensorData::new(batch.terminal.iter().map(|&t| 1.0 - t).collect(), [n]),
                &plain,
            );
            let target = reward + live * soft * self.config.gamma;
            let target = match self.config.reward_max {
                Some(reward_max) => {
                    let ceiling = q_ceiling(reward_max, alpha, self.action_dim, self.config.gamma);
                    let over = target.clone().greater_elem(ceiling).int().sum();
                    target_clipped = over.into_scalar::<i64>() as f64 / n.max(1) as f64;
                    target.clamp_max(ceiling)
                }
                None => target,
            };
            target.to_device(&device).detach()
        };
        let (q1, q2) = self.critic.forward(obs.clone(), action);
        let q_mean = q1.clone().min_pair(q2.clone()).mean().into_scalar::<f64>();
        let critic_loss =
            (q1 - target_q.clone()).powi_scalar(2).mean() + (q2 - target_q).powi_scalar(2).mean();
        let critic_value = critic_loss.clone().into_scalar::<f64>();
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critic);
        self.critic = self
            .critic_optim
            .step(self.config.learning_rate, self.critic.clone(), grads);

        // The policy: minimise α log π − min Q at its own reparameterised actions.
        let noise = self.noise(n, &device);
        // The same forward's log σ measures how much of it sits at its bound: no second pass for it.
        let (new_action, log_prob, log_std) = self.actor.sample_with_log_std(obs.clone(), noise);
        let log_std_pinned = self.actor.log_std_pinned(log_std.detach());
        let (q1, q2) = self.critic.forward(obs, new_action);
        let actor_loss = (log_prob.clone() * alpha - q1.min_pair(q2)).mean();
        let actor_value = actor_loss.clone().into_scalar::<f64>();
        let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
        self.actor = self
            .actor_optim
            .step(self.config.learning_rate, self.actor.clone(), grads);

        // α: −log α · (log π + target entropy), with log π held fixed.
        let log_prob = log_prob.detach();
        let entropy = -log_prob.clone().mean().into_scalar::<f64>();
        let alpha_loss = (self.temperature.log_alpha()
            * (log_prob.add_scalar(self.target_entropy)).mean().neg())
        .sum();
        let grads = GradientsParams::from_grads(alpha_loss.backward(), &self.temperature);
        self.temperature =
            self.alpha_optim
                .step(self.config.learning_rate, self.temperature.clone(), grads);
        if let Some(max) = self.config.max_alpha {
            self.temperature = self.temperature.clone().bounded(MIN_ALPHA, max);
        }

        let mut collect = Collect(Vec::new());
        self.critic.valid().visit(&mut collect);
        let mut polyak = Polyak {
            sources: collect.0.into_iter(),
            tau: self.config.tau,
        };
        self.target = self.target.clone().map(&mut polyak);

        UpdateStats {
            critic_loss: critic_value,
            actor_loss: actor_value,
            alpha: self.alpha(),
            entropy,
            log_std_pinned,
            q_mean,
            target_clipped,
        }
    }

    /// Writes the networks, the temperature and the three optimisers' states into `dir`, each file atomically.
    pub fn save(&self, dir: &Path) -> crate::Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        save_module_atomic(self.actor.clone(), &dir.join("actor.bpk"))?;
        save_module_atomic(self.critic.clone(), &dir.join("critic.bpk"))?;
        save_module_atomic(self.target.clone(), &dir.join("target.bpk"))?;
        save_module_atomic(self.temperature.clone(), &dir.join("temperature.bpk"))?;
        for (optim, name) in [
            (&self.actor_optim, "actor_optim.bpk"),
            (&self.critic_optim, "critic_optim.bpk"),
            (&self.alpha_optim, "alpha_optim.bpk"),
        ] {
            let path = dir.join(name);
            let tmp = dir.join(format!(".{name}.tmp"));
            optim.save(&tmp).map_err(|e| Error::Invalid {
                path: tmp.clone(),
                problem: format!("cannot write the optimiser state: {e}"),
            })?;
            std::fs::rename(&tmp, &path).map_err(|e| Error::io(&path, e))?;
        }
        Ok(())
    }

    /// An agent of these sizes that acts as the saved one does: only its policy is read (`actor.bpk`), which is
    /// all a shipped run keeps. A file from other sizes is an error that names it.
    pub fn load_policy(
        config: SacConfig,
        obs_dim: usize,
        action_dim: usize,
        device: &Device,
        dir: &Path,
    ) -> crate::Result<Self> {
        let mut sac = Self::new(config, obs_dim, action_dim, device, 0);
        sac.actor = load_module_checked(sac.actor, &dir.join("actor.bpk"), "SAC actor")?;
        Ok(sac)
    }

    /// An agent of these sizes with the state [`save`](Self::save) wrote; a file from other sizes is an error
    /// that names it.
    pub fn load(
        config: SacConfig,
        obs_dim: usize,
        action_dim: usize,
        device: &Device,
        seed: u64,
        dir: &Path,
    ) -> crate::Result<Self> {
        let mut sac = Self::new(config, obs_dim, action_dim, device, seed);
        sac.actor = load_module_checked(sac.actor, &dir.join("actor.bpk"), "SAC actor")?;
        sac.critic = load_module_checked(sac.critic, &dir.join("critic.bpk"), "SAC critics")?;
        sac.target =
            load_module_checked(sac.target, &dir.join("target.bpk"), "SAC target critics")?;
        sac.temperature = load_module_checked(
            sac.temperature,
            &dir.join("temperature.bpk"),
            "SAC temperature",
        )?;
        let load = |optim: ModuleOptimizer, name: &str| {
            let path = dir.join(name);
            optim.load(&path).map_err(|e| Error::Invalid {
                path: path.clone(),
                problem: format!("cannot load the optimiser state: {e}"),
            })
        };
        sac.actor_optim = load(sac.actor_optim, "actor_optim.bpk")?;
        sac.critic_optim = load(sac.critic_optim, "critic_optim.bpk")?;
        sac.alpha_optim = load(sac.alpha_optim, "alpha_optim.bpk")?;
        Ok(sac)
    }
}
