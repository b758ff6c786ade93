//! `rl`: the paper's Table 2. `rl train` trains SAC on the latched door in one setting and seed, `rl eval` prints
//! a run's success rate over randomised doors, and `rl experiment` runs both settings over 3 seeds and prints the
//! table with the budget it used. Runs resume from their last checkpoint.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use artigraph::device::{DeviceChoice, keep_freed_memory, on_pool};
use artigraph::rl::door_cloud::write_door_dataset;
use artigraph::rl::door_env::Setting;
use artigraph::rl::run::{
    RlConfig, estimator_for_run, evaluate_with, experiment, plot_runs, train, write_table2,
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
        #[arg(long, default_value_t = 750)]
        episodes: usize,
        #[arg(long)]
        out: PathBuf,
    },
    /// The success rate of a trained run over randomised doors.
    Eval {
        #[arg(long)]
        run: PathBuf,
        #[arg(long, default_value_t = 100)]
        trials: usize,
        /// A decomposer run trained on the environment's door (configs/rl_door.json): the handle and hinge
        /// angles come from it, read off a cloud of the door at every control step (`with-predicted-arti`).
        #[arg(long)]
        decomposer: Option<PathBuf>,
    },
    /// Both settings over --seeds, then Table 2 (to stdout and OUT/table2.md, rows in OUT/table2.json).
    Experiment {
        #[arg(long, default_value_t = 750)]
        episodes: usize,
        #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
        seeds: Vec<u64>,
        #[arg(long, default_value_t = 100)]
        trials: usize,
        #[arg(long, default_value = "checkpoints/rl")]
        out: PathBuf,
        /// Adds `with-predicted-arti`: each with-arti policy on this decomposer run's readings.
        #[arg(long)]
        decomposer: Option<PathBuf>,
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
            } => {
                train_command(setting, seed, episodes, &out, &device, quiet)?;
            }
            Command::Eval {
                run,
                trials,
                decomposer,
            } => {
                eval_command(&run, trials, decomposer.as_deref(), &device, quiet)?;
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
            } => {
                let start = Instant::now();
                let base = RlConfig::new().with_episodes(episodes);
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

/// Trains one SAC run and says what it did.
fn train_command(
    setting: Setting,
    seed: u64,
    episodes: usize,
    out: &Path,
    device: &Device,
    quiet: bool,
) -> Result<()> {
    let config = RlConfig::new()
        .with_setting(setting)
        .with_seed(seed)
        .with_episodes(episodes);
    let progress = train(out, &config, device, quiet)?;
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
    decomposer: Option<&Path>,
    device: &Device,
    quiet: bool,
) -> Result<()> {
    let mut estimator = match decomposer {
        Some(dir) => Some(estimator_for_run(run, dir, device)?),
        None => None,
    };
    let result = evaluate_with(run, trials, device, quiet, estimator.as_mut())?;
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
    }
    Ok(())
}
