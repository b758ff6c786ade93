//! One SAC run on the door per folder: its `config.json`, checkpoints, replay buffer, `progress.json` and the
//! reward curve `curve.csv`; resumed from its last checkpoint after a kill. Evaluation and the Table 2 experiment.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::prelude::*;
use rand::SeedableRng;
use rand::rngs::StdRng;

use super::door_cloud::{ArtiEstimator, PerceptionConfig, PerceptionStats};
use super::door_env::{DoorConfig, DoorEnv, MAX_REWARD, PROPRIO_DIM, Setting, observation_dim};
use super::plot::{Curve, plot_curves};
use super::replay::{ReplayBuffer, Transition};
use super::sac::{Sac, SacConfig};
use crate::atomic::write_atomic;
use crate::decomposer::Decomposer;
use crate::error::Error;

/// Action size: TCP dx, dy, dz and the gripper.
pub const ACTION_DIM: usize = 4;
/// Evaluation doors are drawn from seeds far from any training episode's.
const EVAL_SEED_BASE: u64 = 1 << 40;
/// How near a limit (radians) an arm joint counts as at it, in the training diagnostics and in each evaluation
/// door's outcome alike, so the two shares compare.
const LIMIT_MARGIN: f64 = 0.05;

#[derive(Config, Debug)]
pub struct RlConfig {
    #[config(default = "Setting::WithArti")]
    pub setting: Setting,
    #[config(default = 0)]
    pub seed: u64,
    #[config(default = 350)]
    pub episodes: usize,
    /// SAC with its Bellman targets bounded by the door's largest reward, [`MAX_REWARD`].
    #[config(default = "SacConfig::new().with_reward_max(Some(MAX_REWARD))")]
    pub sac: SacConfig,
    #[config(default = "DoorConfig::default()")]
    pub env: DoorConfig,
    /// Episodes between checkpoints.
    #[config(default = 10)]
    pub checkpoint_every: usize,
    /// The decomposer run (configs/rl_door.json's) whose readings a `with-predicted-arti` policy sees. A
    /// relative path is taken from the working directory, else from the run folder.
    pub decomposer: Option<PathBuf>,
    /// How that decomposer reads the door; absent, one posed capture read at every step.
    pub perception: Option<PerceptionConfig>,
}

impl RlConfig {
    /// The config a run folder was started with.
    pub fn of_run(dir: &Path) -> crate::Result<Self> {
        read_json(&dir.join("config.json"))
    }

    /// The estimator a `with-predicted-arti` run (in folder `dir`) reads the door with; `None` in the other
    /// settings. A missing decomposer is an error that says how to make one.
    pub fn estimator(&self, dir: &Path, device: &Device) -> crate::Result<Option<ArtiEstimator>> {
        if !self.setting.predicted() {
            return Ok(None);
        }
        let config_path = dir.join("config.json");
        let Some(path) = &self.decomposer else {
            return Err(Error::Invalid {
                path: config_path,
                problem: "a with-predicted-arti run needs a decomposer (rl train --decomposer DIR)"
                    .into(),
            });
        };
        let found = [path.clone(), dir.join(path)]
            .into_iter()
            .find(|p| p.join("config.json").exists())
            .ok_or_else(|| Error::Invalid {
                path: path.clone(),
                problem: format!(
                    "the decomposer {} names is missing; make it with `rl door-data` and `train --config \
                     configs/rl_door.json` (about 5 min)",
                    config_path.display()
                ),
            })?;
        let model = Decomposer::load(&found, device)?;
        let perception = self.perception.unwrap_or_default();
        ArtiEstimator::new(&self.env, model, &found, self.seed, &perception).map(Some)
    }
}

/// The handle and hinge angles of the observation read by the decomposer every `read_every` steps and held in
/// between, with running totals of the readings against the simulator's angles.
pub struct Reader {
    estimator: ArtiEstimator,
    read_every: usize,
    held: [f32; 2],
    pub stats: PerceptionStats,
}

impl Reader {
    /// Starts an episode: fresh totals, and the estimator's generator (used when readings resample the surface)
    /// restarted from `seed`, so that a resumed run reads what an uninterrupted one does.
    pub fn start_episode(&mut self, seed: u64) {
        self.stats = PerceptionStats::default();
        self.estimator.reseed(seed);
    }

    pub fn new(estimator: ArtiEstimator, perception: &PerceptionConfig) -> Self {
        Self {
            estimator,
            read_every: perception.read_every.max(1),
            held: [0.0; 2],
            stats: PerceptionStats::default(),
        }
    }

    /// Writes the angles the policy sees at control step `step` of an episode into `obs`: a fresh reading of
    /// `env`'s door on every `read_every`-th step from the first, the last one otherwise.
    pub fn observe(&mut self, env: &DoorEnv, obs: &mut [f32], step: usize) -> crate::Result<()> {
        if step.is_multiple_of(self.read_every) {
            let (handle, hinge) = (env.handle_angle(), env.hinge_angle());
            let estimate = self.estimator.estimate(handle, hinge)?;
            self.stats.add(&estimate, handle, hinge);
            self.held = [estimate.handle as f32, estimate.hinge as f32];
        }
        obs[PROPRIO_DIM..PROPRIO_DIM + 2].copy_from_slice(&self.held);
        self.stats.add_seen(
            self.held.map(f64::from),
            [env.handle_angle(), env.hinge_angle()],
        );
        Ok(())
    }
}

/// One training episode's outcome.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeRecord {
    pub reward: f64,
    /// The hinge passed the success angle at some step.
    pub success: bool,
    pub seconds: f64,
    /// What the agent looked like over the episode, for telling a collapsing run from a learning one; absent in
    /// runs written before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diagnostics: Option<EpisodeDiagnostics>,
}

/// Per-episode means of the agent's state: the temperature and entropy SAC tunes, how often its actions sat at
/// the bounds, and how often the arm sat at a joint limit.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeDiagnostics {
    /// α at the episode's end.
    pub alpha: f64,
    /// Mean over the episode's updates of −log π on their batches.
    pub entropy: f64,
    /// Mean over the episode's updates of the share of log σ at an end of its bound.
    #[serde(alias = "log_std_at_max")]
    pub log_std_pinned: f64,
    /// The share of the episode's action components with |a| > 0.99.
    pub saturation: f64,
    /// The share of the episode's steps with some arm joint within 0.05 rad of a limit.
    pub at_joint_limit: f64,
    /// How well the decomposer read the door over the episode, in `with-predicted-arti`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionStats>,
    /// Mean over the episode's updates of the critics' min(Q₁, Q₂) on their batches (absent in runs written
    /// before it). A critic can only be right below [`q_ceiling`](super::sac::q_ceiling): about 100 here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_mean: Option<f64>,
    /// Mean over the episode's updates of the share of Bellman targets clipped at the ceiling, when
    /// `sac.reward_max` is set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_clipped: Option<f64>,
}

#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Progress {
    pub episodes: Vec<EpisodeRecord>,
    pub env_steps: usize,
    pub updates: usize,
    /// The episode count the agent and buffer files of this checkpoint are numbered with (`agent-N/`,
    /// `buffer-N.bin`); absent in runs written before, whose files are `agent/` and `buffer.bin`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshot: Option<usize>,
}

impl Progress {
    /// The agent folder of this checkpoint in the run folder `dir`.
    pub fn agent_dir(&self, dir: &Path) -> PathBuf {
        match self.snapshot {
            Some(n) => dir.join(format!("agent-{n}")),
            None => dir.join("agent"),
        }
    }

    /// The replay buffer file of this checkpoint in the run folder `dir`.
    pub fn buffer_file(&self, dir: &Path) -> PathBuf {
        match self.snapshot {
            Some(n) => dir.join(format!("buffer-{n}.bin")),
            None => dir.join("buffer.bin"),
        }
    }
}

fn json_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> crate::Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| json_error(path, e))
}

fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> crate::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| json_error(path, e))?;
    write_atomic(path, text.as_bytes())
}

/// Episodes the curves' moving mean reaches back over.
const WINDOW: usize = 10;

/// The mean reward of episode `k` (0-based) and the ones before it, at most [`WINDOW`] in all.
fn moving_mean(episodes: &[EpisodeRecord], k: usize) -> f64 {
    let window = &episodes[(k + 1).saturating_sub(WINDOW)..=k];
    window.iter().map(|e| e.reward).sum::<f64>() / window.len() as f64
}

/// The reward curve: episode, its reward, success, and the mean reward of the last 10 episodes.
pub fn curve_csv(progress: &Progress) -> String {
    let mut out = String::from("episode,reward,success,mean_reward_10\n");
    for (k, e) in progress.episodes.iter().enumerate() {
        out.push_str(&format!(
            "{},{:.4},{},{:.4}\n",
            k + 1,
            e.reward,
            e.success as u8,
            moving_mean(&progress.episodes, k)
        ));
    }
    out
}

/// A run's line in the plots: (episode, mean reward of the last 10), labelled by setting and seed.
fn run_curve(config: &RlConfig, progress: &Progress) -> Curve {
    Curve {
        label: format!("{} seed {}", config.setting.name(), config.seed),
        group: config.setting as usize,
        points: (0..progress.episodes.len())
            .map(|k| ((k + 1) as f64, moving_mean(&progress.episodes, k)))
            .collect(),
    }
}

/// Writes a checkpoint: the agent and buffer under names numbered by the episode count, then `progress.json`,
/// which names them, atomically and last. A kill at any moment leaves the previous `progress.json` with the files
/// it names, so a resume always starts from one consistent checkpoint; every older one's files go once the new one
/// is in.
fn checkpoint(
    dir: &Path,
    agent: &Sac,
    buffer: &ReplayBuffer,
    progress: &mut Progress,
) -> crate::Result<()> {
    progress.snapshot = Some(progress.episodes.len());
    agent.save(&progress.agent_dir(dir))?;
    write_atomic(&progress.buffer_file(dir), &buffer.to_bytes())?;
    write_atomic(&dir.join("curve.csv"), curve_csv(progress).as_bytes())?;
    write_json(&dir.join("progress.json"), progress)?;
    remove_other_snapshots(dir, progress)
}

/// Removes every checkpoint's agent folder and buffer file in `dir` but `progress`'s: the one before it, and any
/// older one a kill left behind between writing `progress.json` and removing those.
fn remove_other_snapshots(dir: &Path, progress: &Progress) -> crate::Result<()> {
    let (agent, buffer) = (progress.agent_dir(dir), progress.buffer_file(dir));
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    for entry in entries {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let numbered = |prefix: &str, suffix: &str| {
            name.strip_prefix(prefix)
                .and_then(|rest| rest.strip_suffix(suffix))
                .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
        };
        if path.is_dir() && path != agent && (name == "agent" || numbered("agent-", "")) {
            std::fs::remove_dir_all(&path).map_err(|e| Error::io(&path, e))?;
        } else if path.is_file()
            && path != buffer
            && (name == "buffer.bin" || numbered("buffer-", ".bin"))
        {
            std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
        }
    }
    Ok(())
}

/// The seed of episode `episode`'s draws (warm-up actions, policy noise, replay batches): a function of the run's
/// seed and the episode alone, so that a run resumed at an episode draws what an uninterrupted one does.
fn episode_seed(seed: u64, episode: usize) -> u64 {
    crate::train::loader::step_seed(seed ^ 0x5eed, episode)
}

/// Trains (or resumes) the run in `dir` up to `config.episodes`. A folder holding another config is an error.
pub fn train(
    dir: &Path,
    config: &RlConfig,
    device: &Device,
    quiet: bool,
) -> crate::Result<Progress> {
    // A run trained that far is left as it is: a shipped one keeps only its policy, and nothing is to be done.
    if let Some(progress) = finished_run(dir, config)? {
        return Ok(progress);
    }
    let (mut agent, mut buffer, mut progress) = open_run(dir, config, device)?;
    let mut reader = config
        .estimator(dir, device)?
        .map(|e| Reader::new(e, &config.perception.unwrap_or_default()));
    let bar = crate::progress::bar(config.episodes as u64, "episodes");
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_position(progress.episodes.len() as u64);
    while progress.episodes.len() < config.episodes {
        let start = Instant::now();
        let seed = episode_seed(config.seed, progress.episodes.len());
        agent.reseed(seed);
        if let Some(reader) = reader.as_mut() {
            reader.start_episode(seed.rotate_left(29));
        }
        let mut rng = StdRng::seed_from_u64(seed.rotate_left(17));
        let (reward, success, diagnostics) = run_episode(
            dir,
            config,
            &mut agent,
            &mut buffer,
            &mut progress,
            &mut rng,
            reader.as_mut(),
        )?;
        progress.episodes.push(EpisodeRecord {
            reward,
            success,
            seconds: start.elapsed().as_secs_f64(),
            diagnostics: Some(diagnostics),
        });
        let mean = moving_mean(&progress.episodes, progress.episodes.len() - 1);
        bar.set_message(format!("mean R {mean:.1}"));
        bar.inc(1);
        if progress.episodes.len() % config.checkpoint_every.max(1) == 0
            || progress.episodes.len() == config.episodes
        {
            checkpoint(dir, &agent, &buffer, &mut progress)?;
        }
    }
    bar.finish_and_clear();
    plot_curves(
        &dir.join("curve.png"),
        "SAC on the latched door",
        &[run_curve(config, &progress)],
    )?;
    Ok(progress)
}

/// The progress of the run in `dir` when it is trained to `config.episodes` or more, else `None`. A finished run
/// written before a SAC field that `config` sets (its config.json leaves that field out or null) is taken as it
/// was trained, with a note that names the field; any other difference is an error, as in [`saved_progress`].
fn finished_run(dir: &Path, config: &RlConfig) -> crate::Result<Option<Progress>> {
    let config_path = dir.join("config.json");
    if !dir.join("progress.json").exists() || !config_path.exists() {
        return Ok(None);
    }
    let saved: RlConfig = read_json(&config_path)?;
    let mut asked = config.clone();
    let older = fields_written_before(&saved.sac, &config.sac);
    if !older.is_empty() {
        asked.sac = saved.sac.clone();
    }
    refuse_another_config(&saved, &asked, &config_path)?;
    let progress: Progress = read_json(&dir.join("progress.json"))?;
    if progress.episodes.len() < config.episodes {
        // Training on needs the config it was started with.
        refuse_another_config(&saved, config, &config_path)?;
        return Ok(None);
    }
    if !older.is_empty() {
        eprintln!(
            "note: {} was trained before sac.{} and is evaluated as it was trained",
            dir.display(),
            older.join(", sac.")
        );
    }
    Ok(Some(progress))
}

/// The SAC fields that `asked` sets and `saved` leaves null, when they are the only differences; else none.
fn fields_written_before(saved: &SacConfig, asked: &SacConfig) -> Vec<String> {
    let (Ok(serde_json::Value::Object(saved)), Ok(serde_json::Value::Object(asked))) =
        (serde_json::to_value(saved), serde_json::to_value(asked))
    else {
        return Vec::new();
    };
    let mut older = Vec::new();
    for (key, value) in &asked {
        match saved.get(key) {
            Some(v) if v == value => {}
            None | Some(serde_json::Value::Null) => older.push(key.clone()),
            Some(_) => return Vec::new(),
        }
    }
    older
}

/// The progress of the run in `dir`, `None` when it has none yet; a run started with another config is an error.
fn saved_progress(dir: &Path, config: &RlConfig) -> crate::Result<Option<Progress>> {
    if !dir.join("progress.json").exists() {
        return Ok(None);
    }
    let config_path = dir.join("config.json");
    let saved: RlConfig = read_json(&config_path)?;
    refuse_another_config(&saved, config, &config_path)?;
    read_json(&dir.join("progress.json")).map(Some)
}

/// An error naming `path` unless the `saved` config and `config` agree on all but the budget.
fn refuse_another_config(saved: &RlConfig, config: &RlConfig, path: &Path) -> crate::Result<()> {
    if saved.setting != config.setting
        || saved.seed != config.seed
        || serde_json::to_value(&saved.sac).ok() != serde_json::to_value(&config.sac).ok()
        || saved.env != config.env
        || saved.perception != config.perception
    {
        return Err(Error::Invalid {
            path: path.to_path_buf(),
            problem: "this run was started with another config; use a new --out folder".into(),
        });
    }
    Ok(())
}

/// The agent, replay buffer and progress of the run in `dir`: its last checkpoint when it has one (and was
/// started with the same config), else fresh ones, with the config written.
fn open_run(
    dir: &Path,
    config: &RlConfig,
    device: &Device,
) -> crate::Result<(Sac, ReplayBuffer, Progress)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let config_path = dir.join("config.json");
    let obs_dim = observation_dim(config.setting);
    let Some(progress) = saved_progress(dir, config)? else {
        write_json(&config_path, config)?;
        return Ok((
            Sac::new(config.sac.clone(), obs_dim, ACTION_DIM, device, config.seed),
            ReplayBuffer::new(config.sac.buffer_capacity, obs_dim, ACTION_DIM),
            Progress::default(),
        ));
    };
    let agent_dir = progress.agent_dir(dir);
    if agent_dir.join("actor.bpk").exists() && !agent_dir.join("critic.bpk").exists() {
        return Err(Error::Invalid {
            path: agent_dir,
            problem: "holds only the policy, as a shipped run does: it evaluates, but training it further \
                      needs the critics, the optimisers' states and the replay buffer, which are not kept; \
                      train a new run in another --out folder"
                .into(),
        });
    }
    // The config is the same but for the budget: a resumed run records the one it now trains to.
    write_json(&config_path, config)?;
    // The agent's generator is reseeded at every episode, so the seed given here is never drawn from.
    let agent = Sac::load(
        config.sac.clone(),
        obs_dim,
        ACTION_DIM,
        device,
        config.seed,
        &progress.agent_dir(dir),
    )?;
    let buffer_file = progress.buffer_file(dir);
    let bytes = std::fs::read(&buffer_file).map_err(|e| Error::io(&buffer_file, e))?;
    let buffer = ReplayBuffer::from_bytes(&bytes).map_err(|problem| Error::Invalid {
        path: buffer_file.clone(),
        problem,
    })?;
    Ok((agent, buffer, progress))
}

/// The next episode, on the door of its seed: random actions through the warm-up, the agent's after, and the
/// agent's updates once the warm-up is over. Returns the episode's total reward, whether it opened the door, and
/// what the agent looked like.
fn run_episode(
    dir: &Path,
    config: &RlConfig,
    agent: &mut Sac,
    buffer: &mut ReplayBuffer,
    progress: &mut Progress,
    rng: &mut StdRng,
    mut reader: Option<&mut Reader>,
) -> crate::Result<(f64, bool, EpisodeDiagnostics)> {
    let episode = progress.episodes.len() as u64;
    let mut env = DoorEnv::new(
        config.env.clone(),
        config.setting,
        config.seed.wrapping_mul(1_000_003).wrapping_add(episode),
    );
    let mut obs = env.observation();
    if let Some(reader) = reader.as_deref_mut() {
        reader.observe(&env, &mut obs, 0)?;
    }
    let (mut total, mut success) = (0.0, false);
    let mut diag = EpisodeDiagnostics::default();
    let (mut steps, mut updates) = (0usize, 0usize);
    let (mut q_sum, mut clipped_sum) = (0.0, 0.0);
    loop {
        let action = if progress.env_steps < config.sac.warmup_steps {
            agent.random_action()
        } else {
            agent.act(&obs, false)
        };
        let a = [action[0], action[1], action[2], action[3]];
        diag.saturation += a.iter().filter(|v| v.abs() > 0.99).count() as f64 / a.len() as f64;
        let mut step = env.step(&a);
        diag.at_joint_limit += env.at_joint_limit(LIMIT_MARGIN) as u8 as f64;
        steps += 1;
        if let Some(reader) = reader.as_deref_mut() {
            reader.observe(&env, &mut step.observation, steps)?;
        }
        total += step.reward;
        success |= step.success;
        buffer
            .push(&Transition {
                obs: std::mem::take(&mut obs),
                action,
                reward: step.reward as f32,
                next_obs: step.observation.clone(),
                terminal: false,
            })
            .map_err(|problem| Error::Invalid {
                path: dir.to_path_buf(),
                problem,
            })?;
        obs = step.observation;
        progress.env_steps += 1;
        if progress.env_steps >= config.sac.warmup_steps {
            for _ in 0..config.sac.updates_per_step {
                if let Some(batch) = buffer.sample(config.sac.batch_size, rng) {
                    let stats = agent.update(&batch);
                    diag.entropy += stats.entropy;
                    diag.log_std_pinned += stats.log_std_pinned;
                    q_sum += stats.q_mean;
                    clipped_sum += stats.target_clipped;
                    updates += 1;
                    progress.updates += 1;
                }
            }
        }
        if step.done {
            let updated = updates > 0;
            let (steps, updates) = (steps.max(1) as f64, updates.max(1) as f64);
            diag.saturation /= steps;
            diag.at_joint_limit /= steps;
            diag.entropy /= updates;
            diag.log_std_pinned /= updates;
            if updated {
                diag.q_mean = Some(q_sum / updates);
                diag.target_clipped = config.sac.reward_max.map(|_| clipped_sum / updates);
            }
            diag.perception = reader.as_ref().map(|r| r.stats);
            diag.alpha = agent.alpha();
            return Ok((total, success, diag));
        }
    }
}

/// Success rate over `trials` randomised doors, with the policy's deterministic action.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalResult {
    pub trials: usize,
    pub successes: usize,
    /// How well the decomposer read the door, when it supplied the articulation states.
    #[serde(default)]
    pub perception: Option<PerceptionStats>,
    /// Each door, in trial order, so that a failure can be told apart: never unlatched, or unlatched and not
    /// swung.
    #[serde(default)]
    pub doors: Vec<DoorOutcome>,
}

/// How one evaluation door went.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DoorOutcome {
    /// The door's seed (`rl eval` draws door k from a seed no training episode uses).
    pub seed: u64,
    /// The control step at which the door passed the success angle.
    pub opened_at: Option<usize>,
    /// The farthest the lever turned, radians (it unlatches past `env.latch_threshold`).
    pub max_handle: f64,
    /// The farthest the door swung, radians.
    pub max_hinge: f64,
    /// Whether the lever ever passed the latch (`env.latch_threshold`).
    pub unlatched: bool,
    /// The share of steps with an arm joint within 0.05 rad of a limit.
    pub at_joint_limit: f64,
}

impl EvalResult {
    pub fn rate(&self) -> f64 {
        self.successes as f64 / self.trials.max(1) as f64
    }

    /// The doors not opened: how many never had the lever past the latch, and how many did.
    pub fn failures(&self) -> (usize, usize) {
        let failed = self.doors.iter().filter(|d| d.opened_at.is_none());
        let latched = failed.clone().filter(|d| !d.unlatched).count();
        (latched, failed.count() - latched)
    }
}

pub fn evaluate(
    dir: &Path,
    trials: usize,
    device: &Device,
    quiet: bool,
) -> crate::Result<EvalResult> {
    evaluate_with(dir, trials, device, quiet, None)
}

/// [`evaluate`], with the handle and hinge angles in the observation read by the decomposer from a cloud of the
/// door: always for a `with-predicted-arti` run (with the decomposer and reading its config names), and for a
/// `with-arti` run when `reader` is given (its policy was trained on the simulator's angles).
pub fn evaluate_with(
    dir: &Path,
    trials: usize,
    device: &Device,
    quiet: bool,
    reader: Option<Reader>,
) -> crate::Result<EvalResult> {
    let config: RlConfig = read_json(&dir.join("config.json"))?;
    if reader.is_some() && config.setting != Setting::WithArti {
        return Err(Error::Invalid {
            path: dir.join("config.json"),
            problem: format!(
                "a decomposer is given only to a with-arti run, whose policy reads the angles; a {} run {}",
                config.setting.name(),
                if config.setting.predicted() {
                    "reads with the decomposer its config names"
                } else {
                    "has no angles to read"
                }
            ),
        });
    }
    let mut reader = match reader {
        Some(reader) => Some(reader),
        None => config
            .estimator(dir, device)?
            .map(|e| Reader::new(e, &config.perception.unwrap_or_default())),
    };
    // A run's last checkpoint, or a bare `agent/` beside the config (a policy copied out of its run).
    let progress_file = dir.join("progress.json");
    let agent_dir = if progress_file.exists() {
        read_json::<Progress>(&progress_file)?.agent_dir(dir)
    } else {
        dir.join("agent")
    };
    let mut agent = Sac::load_policy(
        config.sac.clone(),
        observation_dim(config.setting),
        ACTION_DIM,
        device,
        &agent_dir,
    )?;
    let bar = crate::progress::bar(trials as u64, "trials");
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut stats = PerceptionStats::default();
    let mut successes = 0;
    let mut doors = Vec::with_capacity(trials);
    for k in 0..trials {
        let seed = EVAL_SEED_BASE + k as u64;
        let mut env = DoorEnv::new(config.env.clone(), config.setting, seed);
        let mut obs = env.observation();
        if let Some(reader) = reader.as_mut() {
            reader.start_episode(seed);
            reader.observe(&env, &mut obs, 0)?;
        }
        let mut door = DoorOutcome {
            seed,
            opened_at: None,
            max_handle: env.handle_angle(),
            max_hinge: env.hinge_angle(),
            unlatched: false,
            at_joint_limit: 0.0,
        };
        for step in 1.. {
            let a = agent.act(&obs, true);
            let next = env.step(&[a[0], a[1], a[2], a[3]]);
            door.max_handle = door.max_handle.max(env.handle_angle());
            door.max_hinge = door.max_hinge.max(env.hinge_angle());
            door.at_joint_limit += env.at_joint_limit(LIMIT_MARGIN) as u8 as f64;
            if next.success || next.done {
                door.at_joint_limit /= step as f64;
            }
            if next.success {
                successes += 1;
                door.opened_at = Some(step);
                break;
            }
            if next.done {
                break;
            }
            obs = next.observation;
            if let Some(reader) = reader.as_mut() {
                reader.observe(&env, &mut obs, step)?;
            }
        }
        if let Some(reader) = reader.as_ref() {
            stats.merge(&reader.stats);
            bar.set_message(format!(
                "{successes} opened; hinge read to {:.1}°",
                stats.hinge_error_deg
            ));
        }
        door.unlatched = door.max_handle > config.env.latch_threshold;
        doors.push(door);
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(EvalResult {
        trials,
        successes,
        perception: (stats.readings > 0).then_some(stats),
        doors,
    })
}

/// One row of Table 2.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table2Row {
    pub setting: Setting,
    /// A `with-arti` policy, trained on the simulator's angles, evaluated on the decomposer's.
    #[serde(default)]
    pub predicted: bool,
    pub seed: u64,
    pub episodes: usize,
    pub env_steps: usize,
    pub success_rate: f64,
    pub train_seconds: f64,
    #[serde(default)]
    pub perception: Option<PerceptionStats>,
}

impl Table2Row {
    pub fn name(&self) -> &'static str {
        if self.predicted {
            "with-arti, read at evaluation"
        } else {
            self.setting.name()
        }
    }
}

/// Both settings over `seeds`, each trained to `base.episodes` in `out/<setting>-seed<S>` (resuming what is
/// there) and evaluated over `trials` doors; with `decomposer` (a run trained on the environment's door), each
/// `with-arti` policy is evaluated on its readings too.
pub fn experiment(
    out: &Path,
    base: &RlConfig,
    seeds: &[u64],
    trials: usize,
    decomposer: Option<&Path>,
    device: &Device,
    quiet: bool,
) -> crate::Result<Vec<Table2Row>> {
    // Train (or resume) each run, one after another: every run already uses the cores it was given.
    let mut runs = Vec::new();
    let mut settings = vec![Setting::WithoutArti, Setting::WithArti];
    if decomposer.is_some() {
        settings.push(Setting::WithPredictedArti);
    }
    for setting in settings {
        for &seed in seeds {
            let dir: PathBuf = out.join(format!("{}-seed{seed}", setting.name()));
            let mut config = base.clone();
            config.setting = setting;
            config.seed = seed;
            // Only a run that reads the door records how it reads, as `rl train` writes it.
            if setting.predicted() {
                config.decomposer = decomposer.map(Path::to_path_buf);
                config.perception = Some(base.perception.unwrap_or_default());
            } else {
                config.perception = None;
            }
            let progress = train(&dir, &config, device, quiet)?;
            runs.push((dir, config, progress));
        }
    }
    // Evaluate every run, and each with-arti one again on the decomposer's readings, spread over the cores.
    let jobs: Vec<(usize, bool)> = runs
        .iter()
        .enumerate()
        .flat_map(|(i, (_, config, _))| {
            let predicted = decomposer.is_some() && config.setting == Setting::WithArti;
            std::iter::once((i, false)).chain(predicted.then_some((i, true)))
        })
        .collect();
    let bar = crate::progress::bar(jobs.len() as u64, "evaluations");
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let evals = crate::parallel::try_map(&jobs, |&(i, predicted)| {
        let (dir, _, _) = &runs[i];
        let eval = match decomposer.filter(|_| predicted) {
            Some(run) => {
                let reader = reader_for_run(dir, run, base.perception, device)?;
                evaluate_with(dir, trials, device, true, Some(reader))
            }
            None => evaluate_with(dir, trials, device, true, None),
        };
        bar.inc(1);
        eval
    })?;
    bar.finish_and_clear();
    let mut rows = jobs
        .iter()
        .zip(evals)
        .map(|(&(i, predicted), eval)| {
            let (_, config, progress) = &runs[i];
            Table2Row {
                setting: config.setting,
                predicted,
                seed: config.seed,
                episodes: progress.episodes.len(),
                env_steps: progress.env_steps,
                success_rate: eval.rate(),
                train_seconds: progress.episodes.iter().map(|e| e.seconds).sum(),
                perception: eval.perception,
            }
        })
        .collect::<Vec<_>>();
    rows.sort_by_key(|r| (r.setting as u8, r.predicted, r.seed));
    let curves: Vec<Curve> = runs
        .iter()
        .map(|(_, config, progress)| run_curve(config, progress))
        .collect();
    plot_curves(
        &out.join("curves.png"),
        "SAC on the latched door (Figure E.2)",
        &curves,
    )?;
    Ok(rows)
}

/// Plots every run under `out` (the folders holding a `progress.json`) into `out/curves.png`; returns how many.
pub fn plot_runs(out: &Path) -> crate::Result<usize> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(out)
        .map_err(|e| Error::io(out, e))?
        .filter_map(|entry| Some(entry.ok()?.path()))
        .filter(|dir| dir.join("progress.json").exists())
        .collect();
    dirs.sort();
    let mut curves = Vec::new();
    for dir in &dirs {
        let config: RlConfig = read_json(&dir.join("config.json"))?;
        let progress: Progress = read_json(&dir.join("progress.json"))?;
        curves.push(run_curve(&config, &progress));
    }
    plot_curves(
        &out.join("curves.png"),
        "SAC on the latched door (Figure E.2)",
        &curves,
    )?;
    Ok(curves.len())
}

/// Table 2 as Markdown: per run, then the mean over seeds per setting beside the paper's.
pub fn table2_markdown(rows: &[Table2Row], trials: usize) -> String {
    let mut out = format!(
        "| setting | seed | episodes | env steps | train time | success ({trials} trials) |\n|---|---|---|---|---|---|\n"
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {:.1} min | {:.1}% |\n",
            r.name(),
            r.seed,
            r.episodes,
            r.env_steps,
            r.train_seconds / 60.0,
            100.0 * r.success_rate
        ));
    }
    out.push_str("\n| setting | ours, mean over seeds | paper |\n|---|---|---|\n");
    for (name, paper) in [
        ("without-arti", "0%"),
        ("with-arti", "49.4%"),
        ("with-predicted-arti", "— (left to future work)"),
        ("with-arti, read at evaluation", "—"),
    ] {
        let runs: Vec<&Table2Row> = rows.iter().filter(|r| r.name() == name).collect();
        if runs.is_empty() {
            continue;
        }
        let mean = runs.iter().map(|r| r.success_rate).sum::<f64>() / runs.len() as f64;
        out.push_str(&format!(
            "| {name} | {:.1}% ({} seeds) | {paper} |\n",
            100.0 * mean,
            runs.len()
        ));
    }
    let read: Vec<&Table2Row> = rows.iter().filter(|r| r.perception.is_some()).collect();
    if !read.is_empty() {
        out.push_str(
            "\nThe decomposer's readings in with-predicted-arti, over every control step of the evaluation:\n\n\
             | setting | seed | readings | handle error | hinge error | tree accuracy | time per reading |\n|---|---|---|---|---|---|---|\n",
        );
        for r in read {
            let p = r.perception.unwrap_or_default();
            out.push_str(&format!(
                "| {} | {} | {} | {:.1}° | {:.1}° | {:.3} | {:.1} ms |\n",
                r.name(),
                r.seed,
                p.readings,
                p.handle_error_deg,
                p.hinge_error_deg,
                p.tree_accuracy,
                p.ms_per_reading
            ));
        }
    }
    out
}

/// The reader of the door of the run in `run` with the trained decomposer in `decomposer_dir`, taking readings
/// as `perception` says, else as the run's config does (every step, one posed capture, unless it says otherwise).
pub fn reader_for_run(
    run: &Path,
    decomposer_dir: &Path,
    perception: Option<PerceptionConfig>,
    device: &Device,
) -> crate::Result<Reader> {
    let config = RlConfig::of_run(run)?;
    let model = Decomposer::load(decomposer_dir, device)?;
    let perception = perception.or(config.perception).unwrap_or_default();
    let estimator =
        ArtiEstimator::new(&config.env, model, decomposer_dir, config.seed, &perception)?;
    Ok(Reader::new(estimator, &perception))
}

/// Table 2 of `rows` with the budget it used (at least `base`'s episodes per run, `minutes` of wall time),
/// written to `out/table2.md` and `out/table2.json`. Returns the markdown.
pub fn write_table2(
    out: &Path,
    rows: &[Table2Row],
    trials: usize,
    base: &RlConfig,
    minutes: f64,
) -> crate::Result<String> {
    let mut table = table2_markdown(rows, trials);
    table.push_str(&format!(
        "\nBudget: every run trained to at least {} episodes of {} steps (each run's count is in \
         the table; the paper's was 2,000). This command's wall time: {minutes:.1} min; runs already trained \
         that far were only evaluated.\n",
        base.episodes, base.env.horizon,
    ));
    write_atomic(&out.join("table2.md"), table.as_bytes())?;
    let json_path = out.join("table2.json");
    let json = serde_json::to_string_pretty(rows).map_err(|e| json_error(&json_path, e))?;
    write_atomic(&json_path, json.as_bytes())?;
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A resumed run compares its first episodes with the ones it wrote, so progress.json must give back every
    /// f64 bit for bit. This reward came back one ulp off before serde_json's `float_roundtrip`.
    #[test]
    fn progress_json_round_trips_every_bit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("progress.json");
        let progress = Progress {
            episodes: [0.000_120_336_727_271_131_81, 1.0 / 3.0, 5e-324, 0.1 + 0.2]
                .into_iter()
                .map(|reward| EpisodeRecord {
                    reward,
                    success: false,
                    seconds: reward * 7.0,
                    diagnostics: None,
                })
                .collect(),
            env_steps: 3,
            updates: 1,
            snapshot: Some(4),
        };
        write_json(&path, &progress).unwrap();
        let back: Progress = read_json(&path).unwrap();
        assert_eq!(back.episodes.len(), progress.episodes.len());
        for (a, b) in progress.episodes.iter().zip(&back.episodes) {
            assert_eq!(a.reward.to_bits(), b.reward.to_bits());
            assert_eq!(a.seconds.to_bits(), b.seconds.to_bits());
        }
    }
}
