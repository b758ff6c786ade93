//! One SAC run on the door per folder: its `config.json`, checkpoints, replay buffer, `progress.json` and the
//! reward curve `curve.csv`; resumed from its last checkpoint after a kill. Evaluation and the Table 2 experiment.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::prelude::*;
use rand::SeedableRng;
use rand::rngs::StdRng;

use super::door_cloud::{ArtiEstimator, PerceptionStats};
use super::door_env::{DoorConfig, DoorEnv, PROPRIO_DIM, Setting, observation_dim};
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

#[derive(Config, Debug)]
pub struct RlConfig {
    #[config(default = "Setting::WithArti")]
    pub setting: Setting,
    #[config(default = 0)]
    pub seed: u64,
    #[config(default = 750)]
    pub episodes: usize,
    #[config(default = "SacConfig::new()")]
    pub sac: SacConfig,
    #[config(default = "DoorConfig::default()")]
    pub env: DoorConfig,
    /// Episodes between checkpoints.
    #[config(default = 10)]
    pub checkpoint_every: usize,
}

impl RlConfig {
    /// The config a run folder was started with.
    pub fn of_run(dir: &Path) -> crate::Result<Self> {
        read_json(&dir.join("config.json"))
    }
}

/// One training episode's outcome.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeRecord {
    pub reward: f64,
    /// The hinge passed the success angle at some step.
    pub success: bool,
    pub seconds: f64,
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
        label: format!("{} seed {}", setting_name(config.setting), config.seed),
        group: config.setting.informed() as usize,
        points: (0..progress.episodes.len())
            .map(|k| ((k + 1) as f64, moving_mean(&progress.episodes, k)))
            .collect(),
    }
}

/// Writes a checkpoint: the agent and buffer under names numbered by the episode count, then `progress.json`,
/// which names them, atomically and last. A kill at any moment leaves the previous `progress.json` with the files
/// it names, so a resume always starts from one consistent checkpoint; the older files go once the new one is in.
fn checkpoint(
    dir: &Path,
    agent: &Sac,
    buffer: &ReplayBuffer,
    progress: &mut Progress,
) -> crate::Result<()> {
    let before = progress.snapshot;
    progress.snapshot = Some(progress.episodes.len());
    agent.save(&progress.agent_dir(dir))?;
    write_atomic(&progress.buffer_file(dir), &buffer.to_bytes())?;
    write_atomic(&dir.join("curve.csv"), curve_csv(progress).as_bytes())?;
    write_json(&dir.join("progress.json"), progress)?;
    if before != progress.snapshot {
        let old = Progress {
            snapshot: before,
            ..Progress::default()
        };
        let agent_dir = old.agent_dir(dir);
        if agent_dir.exists() {
            std::fs::remove_dir_all(&agent_dir).map_err(|e| Error::io(&agent_dir, e))?;
        }
        let buffer_file = old.buffer_file(dir);
        if buffer_file.exists() {
            std::fs::remove_file(&buffer_file).map_err(|e| Error::io(&buffer_file, e))?;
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
    let (mut agent, mut buffer, mut progress) = open_run(dir, config, device)?;
    let bar = crate::progress::bar(config.episodes as u64, "episodes");
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_position(progress.episodes.len() as u64);
    while progress.episodes.len() < config.episodes {
        let start = Instant::now();
        let seed = episode_seed(config.seed, progress.episodes.len());
        agent.reseed(seed);
        let mut rng = StdRng::seed_from_u64(seed.rotate_left(17));
        let (reward, success) = run_episode(
            dir,
            config,
            &mut agent,
            &mut buffer,
            &mut progress,
            &mut rng,
        )?;
        progress.episodes.push(EpisodeRecord {
            reward,
            success,
            seconds: start.elapsed().as_secs_f64(),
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
    if !dir.join("progress.json").exists() {
        write_json(&config_path, config)?;
        return Ok((
            Sac::new(config.sac.clone(), obs_dim, ACTION_DIM, device, config.seed),
            ReplayBuffer::new(config.sac.buffer_capacity, obs_dim, ACTION_DIM),
            Progress::default(),
        ));
    }
    let saved: RlConfig = read_json(&config_path)?;
    if saved.setting != config.setting
        || saved.seed != config.seed
        || serde_json::to_value(&saved.sac).ok() != serde_json::to_value(&config.sac).ok()
        || saved.env != config.env
    {
        return Err(Error::Invalid {
            path: config_path,
            problem: "this run was started with another config; use a new --out folder".into(),
        });
    }
    let progress: Progress = read_json(&dir.join("progress.json"))?;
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
/// agent's updates once the warm-up is over. Returns the episode's total reward and whether it opened the door.
fn run_episode(
    dir: &Path,
    config: &RlConfig,
    agent: &mut Sac,
    buffer: &mut ReplayBuffer,
    progress: &mut Progress,
    rng: &mut StdRng,
) -> crate::Result<(f64, bool)> {
    let episode = progress.episodes.len() as u64;
    let mut env = DoorEnv::new(
        config.env.clone(),
        config.setting,
        config.seed.wrapping_mul(1_000_003).wrapping_add(episode),
    );
    let mut obs = env.observation();
    let (mut total, mut success) = (0.0, false);
    loop {
        let action = if progress.env_steps < config.sac.warmup_steps {
            agent.random_action()
        } else {
            agent.act(&obs, false)
        };
        let a = [action[0], action[1], action[2], action[3]];
        let step = env.step(&a);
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
                    agent.update(&batch);
                    progress.updates += 1;
                }
            }
        }
        if step.done {
            return Ok((total, success));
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
}

impl EvalResult {
    pub fn rate(&self) -> f64 {
        self.successes as f64 / self.trials.max(1) as f64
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

/// [`evaluate`], with the handle and hinge angles in the observation read by `perception` from a cloud of the
/// door at every control step instead of taken from the simulator (`with-predicted-arti`). The run must be a
/// `with-arti` one: its policy is the one that reads those angles.
pub fn evaluate_with(
    dir: &Path,
    trials: usize,
    device: &Device,
    quiet: bool,
    mut perception: Option<&mut ArtiEstimator>,
) -> crate::Result<EvalResult> {
    let config: RlConfig = read_json(&dir.join("config.json"))?;
    if perception.is_some() && config.setting != Setting::WithArti {
        return Err(Error::Invalid {
            path: dir.join("config.json"),
            problem: "predicted articulation states need a with-arti run, whose policy reads them"
                .into(),
        });
    }
    // A run's last checkpoint, or a bare `agent/` beside the config (a policy copied out of its run).
    let progress_file = dir.join("progress.json");
    let agent_dir = if progress_file.exists() {
        read_json::<Progress>(&progress_file)?.agent_dir(dir)
    } else {
        dir.join("agent")
    };
    let mut agent = Sac::load(
        config.sac.clone(),
        observation_dim(config.setting),
        ACTION_DIM,
        device,
        0,
        &agent_dir,
    )?;
    let bar = crate::progress::bar(trials as u64, "trials");
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut stats = PerceptionStats::default();
    // The simulator's angles in `obs`, replaced by what the decomposer reads when it is there.
    let mut perceive = |env: &DoorEnv, obs: &mut [f32], stats: &mut PerceptionStats| {
        let Some(estimator) = perception.as_deref_mut() else {
            return Ok(());
        };
        let (handle, hinge) = (env.handle_angle(), env.hinge_angle());
        let estimate = estimator.estimate(handle, hinge)?;
        stats.add(&estimate, handle, hinge);
        obs[PROPRIO_DIM] = estimate.handle as f32;
        obs[PROPRIO_DIM + 1] = estimate.hinge as f32;
        crate::Result::Ok(())
    };
    let mut successes = 0;
    for k in 0..trials {
        let mut env = DoorEnv::new(
            config.env.clone(),
            config.setting,
            EVAL_SEED_BASE + k as u64,
        );
        let mut obs = env.observation();
        perceive(&env, &mut obs, &mut stats)?;
        loop {
            let a = agent.act(&obs, true);
            let step = env.step(&[a[0], a[1], a[2], a[3]]);
            if step.success {
                successes += 1;
                break;
            }
            if step.done {
                break;
            }
            obs = step.observation;
            perceive(&env, &mut obs, &mut stats)?;
        }
        bar.inc(1);
        if stats.readings > 0 {
            bar.set_message(format!(
                "{successes} opened; hinge read to {:.1}°",
                stats.hinge_error_deg
            ));
        }
    }
    bar.finish_and_clear();
    Ok(EvalResult {
        trials,
        successes,
        perception: (stats.readings > 0).then_some(stats),
    })
}

/// One row of Table 2.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table2Row {
    pub setting: Setting,
    /// A `with-arti` policy evaluated on the decomposer's angles (`with-predicted-arti`).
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
            "with-predicted-arti"
        } else {
            setting_name(self.setting)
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
    for setting in [Setting::WithoutArti, Setting::WithArti] {
        for &seed in seeds {
            let dir: PathBuf = out.join(format!("{}-seed{seed}", setting_name(setting)));
            let mut config = base.clone();
            config.setting = setting;
            config.seed = seed;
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
        let (dir, config, _) = &runs[i];
        let eval = match decomposer.filter(|_| predicted) {
            Some(run) => {
                let model = Decomposer::load(run, device)?;
                let mut estimator = ArtiEstimator::new(&config.env, model, run, config.seed)?;
                evaluate_with(dir, trials, device, true, Some(&mut estimator))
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
    rows.sort_by_key(|r| (r.setting == Setting::WithArti, r.predicted, r.seed));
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

pub fn setting_name(setting: Setting) -> &'static str {
    match setting {
        Setting::WithoutArti => "without-arti",
        Setting::WithArti => "with-arti",
    }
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
             | seed | readings | handle error | hinge error | tree accuracy | time per reading |\n|---|---|---|---|---|---|\n",
        );
        for r in read {
            let p = r.perception.unwrap_or_default();
            out.push_str(&format!(
                "| {} | {} | {:.1}° | {:.1}° | {:.3} | {:.1} ms |\n",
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

/// The estimator that reads the door of the run in `run` with the trained decomposer in `decomposer_dir`.
pub fn estimator_for_run(
    run: &Path,
    decomposer_dir: &Path,
    device: &Device,
) -> crate::Result<ArtiEstimator> {
    let config = RlConfig::of_run(run)?;
    let model = Decomposer::load(decomposer_dir, device)?;
    ArtiEstimator::new(&config.env, model, decomposer_dir, config.seed)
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
