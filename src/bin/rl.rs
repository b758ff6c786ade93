//! `rl`: the paper's Table 2. `rl train` trains SAC on the latched door in one setting and seed, `rl eval` prints
//! a run's success rate over randomised doors, and `rl experiment` runs every setting over 3 seeds and prints the
//! table with the budget it used. Runs resume from their last checkpoint.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use artigraph::device::{DeviceChoice, keep_freed_memory, on_pool};
use artigraph::rl::door_cloud::{PerceptionConfig, compare_readings, write_door_dataset};
use artigraph::rl::door_env::Setting;
use artigraph::rl::run::{
    Reader, RlConfig, evaluate_with, experiment, plot_runs, reader_for_run, train, write_table2,
};
use burn::prelude::Device;
use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    about = "Soft Actor-Critic on the latched door, with and without articulation information"
)]
struct Args {
    #[command(subcommand)]
    command: Command,
    /// ndarray, flex, or with their cargo features wgpu[:N|:cpu] and cuda[:N].
    #[arg(long, default_value = "flex", global = true)]
    device: DeviceChoice,
    /// No progress bars.
    #[arg(long, global = true)]
    quiet: bool,
    /// Worker threads for the tensor ops; all cores by default. Two runs side by side with 1 each use two cores
    /// better than one run with 2: these networks are too small to split well.
    #[arg(long, global = true)]
    threads: Option<usize>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Train one run (or resume it) in --out.
    Train {
        #[arg(long, value_enum, default_value = "with-arti")]
        setting: Setting,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, default_value_t = 350)]
        episodes: usize,
        #[arg(long)]
        out: PathBuf,
        /// with-predicted-arti: the decomposer run (configs/rl_door.json's) the policy's angles come from.
        #[arg(long, default_value = "checkpoints/rl/decomposer")]
        decomposer: PathBuf,
        /// with-predicted-arti: control steps per reading, the last reading held in between.
        #[arg(long, default_value_t = 1)]
        read_every: usize,
    },
    /// The success rate of a trained run over randomised doors.
    Eval {
        #[arg(long)]
        run: PathBuf,
        #[arg(long, default_value_t = 100)]
        trials: usize,
        /// A with-arti run read by a decomposer run trained on the environment's door (configs/rl_door.json):
        /// the handle and hinge angles come from it, read off a cloud of the door at every control step. A
        /// with-predicted-arti run reads with the decomposer its config names, without this flag.
        #[arg(long)]
        decomposer: Option<PathBuf>,
        /// With --decomposer: control steps per reading.
        #[arg(long, default_value_t = 1)]
        read_every: usize,
        /// With --decomposer: sample the door's surface afresh at every reading instead of posing one capture.
        #[arg(long)]
        resample: bool,
        /// Writes each door's outcome to this CSV: its seed, the step it opened at, the lever's and the door's
        /// farthest angles, and the share of steps with a joint at a limit.
        #[arg(long)]
        doors: Option<PathBuf>,
    },
    /// Both settings over --seeds, then Table 2 (to stdout and OUT/table2.md, rows in OUT/table2.json).
    Experiment {
        #[arg(long, default_value_t = 350)]
        episodes: usize,
        #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
        seeds: Vec<u64>,
        #[arg(long, default_value_t = 100)]
        trials: usize,
        #[arg(long, default_value = "checkpoints/rl")]
        out: PathBuf,
        /// Adds `with-predicted-arti`, trained and evaluated on this decomposer run's readings, and each
        /// with-arti policy evaluated on them.
        #[arg(long)]
        decomposer: Option<PathBuf>,
        /// with-predicted-arti: control steps per reading.
        #[arg(long, default_value_t = 1)]
        read_every: usize,
    },
    /// Writes varied copies of the environment's door, the training set of the decomposer that
    /// `--decomposer` reads the door's state with (train it with configs/rl_door.json).
    DoorData {
        #[arg(long, default_value = "datasets/rl_door")]
        out: PathBuf,
        #[arg(long, default_value_t = 300)]
        instances: usize,
        /// Each dimension varies by up to this fraction of the environment's.
        #[arg(long, default_value_t = 0.2)]
        spread: f64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// The decomposer's readings of random door states, sampled afresh at every reading and posed from one
    /// capture: errors and time per reading.
    Readings {
        #[arg(long, default_value = "checkpoints/rl/decomposer")]
        decomposer: PathBuf,
        #[arg(long, default_value_t = 150)]
        states: usize,
        /// Posed captures to compare, each drawn from its own seed.
        #[arg(long, default_value_t = 5)]
        captures: u64,
        /// Draw the states with the door shut (hinge at 0) and the lever anywhere: the latched door a policy
        /// works on until it opens it, where uniform states leave it rare.
        #[arg(long)]
        shut: bool,
    },
    /// Plots the reward curves of every run under --out into OUT/curves.png.
    Plot {
        #[arg(long, default_value = "checkpoints/rl")]
        out: PathBuf,
    },
}

fn main() -> Result<()> {
    keep_freed_memory();
    let args = Args::parse();
    let device = args.device.device();
    let quiet = args.quiet;
    on_pool(args.threads, || -> Result<()> {
        match args.command {
            Command::Train {
                setting,
                seed,
                episodes,
                out,
                decomposer,
                read_every,
            } => {
                let mut config = RlConfig::new()
                    .with_setting(setting)
                    .with_seed(seed)
                    .with_episodes(episodes);
                if setting.predicted() {
                    config.decomposer = Some(decomposer);
                    config.perception = Some(perception(read_every));
                }
                train_command(&config, &out, &device, quiet)?;
            }
            Command::Eval {
                run,
                trials,
                decomposer,
                read_every,
                resample,
                doors,
            } => {
                let perception = PerceptionConfig {
                    resample,
                    ..perception(read_every)
                };
                let reader = match decomposer {
                    Some(dir) => Some(reader_for_run(&run, &dir, Some(perception), &device)?),
                    None => None,
                };
                eval_command(&run, trials, reader, doors.as_deref(), &device, quiet)?;
            }
            Command::DoorData {
                out,
                instances,
                spread,
                seed,
            } => {
                let config = RlConfig::new().env;
                let written = write_door_dataset(&out, instances, spread, seed, &config)?;
                println!(
                    "{written} doors written ({} already there) into {}",
                    instances - written,
                    out.display()
                );
            }
            Command::Readings {
                decomposer,
                states,
                captures,
                shut,
            } => {
                let env = RlConfig::new().env;
                let rows = compare_readings(&env, &decomposer, &device, states, captures, shut, 9)?;
                let which = if shut { "shut door" } else { "random door" };
                println!(
                    "{states} {which} states read by {}:\n",
                    decomposer.display()
                );
                println!(
                    "| reading | handle error | hinge error | tree accuracy | time per reading |"
                );
                println!("|---|---|---|---|---|");
                for (label, p) in rows {
                    println!(
                        "| {label} | {:.1}° | {:.1}° | {:.3} | {:.2} ms |",
                        p.handle_error_deg, p.hinge_error_deg, p.tree_accuracy, p.ms_per_reading
                    );
                }
            }
            Command::Plot { out } => {
                let runs = plot_runs(&out)?;
                println!(
                    "{runs} runs plotted in {}",
                    out.join("curves.png").display()
                );
            }
            Command::Experiment {
                episodes,
                seeds,
                trials,
                out,
                decomposer,
                read_every,
            } => {
                let start = Instant::now();
                let mut base = RlConfig::new().with_episodes(episodes);
                if decomposer.is_some() {
                    base.perception = Some(perception(read_every));
                }
                let rows = experiment(
                    &out,
                    &base,
                    &seeds,
                    trials,
                    decomposer.as_deref(),
                    &device,
                    quiet,
                )?;
                let minutes = start.elapsed().as_secs_f64() / 60.0;
                print!("{}", write_table2(&out, &rows, trials, &base, minutes)?);
                println!("Reward curves: {}", out.join("curves.png").display());
            }
        }
        Ok(())
    })
}

/// Readings every `read_every` steps, of one capture posed at each.
fn perception(read_every: usize) -> PerceptionConfig {
    PerceptionConfig {
        read_every: read_every.max(1),
        ..PerceptionConfig::default()
    }
}

/// Trains one SAC run and says what it did.
fn train_command(config: &RlConfig, out: &Path, device: &Device, quiet: bool) -> Result<()> {
    let progress = train(out, config, device, quiet)?;
    let successes = progress.episodes.iter().filter(|e| e.success).count();
    println!(
        "{} episodes, {} env steps, {} updates; {successes} training episodes opened the door; curve in {} and curve.png",
        progress.episodes.len(),
        progress.env_steps,
        progress.updates,
        out.join("curve.csv").display()
    );
    Ok(())
}

/// Evaluates a trained policy, on the simulator's state or on the decomposer's readings, and says how it did.
fn eval_command(
    run: &Path,
    trials: usize,
    reader: Option<Reader>,
    doors: Option<&Path>,
    device: &Device,
    quiet: bool,
) -> Result<()> {
    let result = evaluate_with(run, trials, device, quiet, reader)?;
    let (latched, unlatched) = result.failures();
    if latched + unlatched > 0 {
        println!(
            "not opened: {latched} with the lever never past the latch, {unlatched} unlatched but not swung open"
        );
    }
    if let Some(file) = doors {
        let mut csv =
            String::from("seed,opened_at,max_handle_rad,max_hinge_rad,unlatched,at_joint_limit\n");
        for d in &result.doors {
            csv += &format!(
                "{},{},{:.4},{:.4},{},{:.3}\n",
                d.seed,
                d.opened_at.map(|s| s.to_string()).unwrap_or_default(),
                d.max_handle,
                d.max_hinge,
                d.unlatched,
                d.at_joint_limit
            );
        }
        artigraph::atomic::write_atomic(file, csv.as_bytes())?;
        println!("each door's outcome in {}", file.display());
    }
    // Last, as the success rate is the line a check reads.
    println!(
        "success rate {:.1}% ({} of {} randomised doors)",
        100.0 * result.rate(),
        result.successes,
        result.trials
    );
    if let Some(p) = result.perception {
        println!(
            "decomposer readings: {}; handle error {:.1}°, hinge error {:.1}°, tree accuracy {:.3}, {:.1} ms per reading",
            p.readings, p.handle_error_deg, p.hinge_error_deg, p.tree_accuracy, p.ms_per_reading
        );
        println!(
            "what the policy saw over {} steps: handle error {:.1}°, hinge error {:.1}°",
            p.steps, p.seen_handle_error_deg, p.seen_hinge_error_deg
        );
    }
    Ok(())
}
