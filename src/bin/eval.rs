//! `eval`: a trained run on its test split or on another data folder (`--run`, `--data`), or the paper's ablations
//! (`--ablation iterations` for Table 1, `--ablation categories` for Table 3). Markdown goes to stdout and to a
//! file beside the results; `--json` writes one object per row.

use std::path::PathBuf;

use anyhow::Result;
use artigraph::atomic::write_atomic;
use artigraph::device::{DeviceChoice, keep_freed_memory, on_pool};
use artigraph::eval::evaluate::{
    ablation_iterations, evaluate_data, evaluate_run_heading, evaluate_run_split,
};
use artigraph::eval::report::{confusions_markdown, rows_json, table1_markdown};
use artigraph::eval::table3::{Table3Config, ablation_categories, table3_markdown};
use artigraph::train::run::{HeldOut, RunConfig};
use clap::{Parser, ValueEnum};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Ablation {
    /// Table 1: T = 1, 3, 5 on one shared tokenizer.
    Iterations,
    /// Table 3: per group of the paper's Appendix C, our model (trained per category) beside A-SDF on the same
    /// test poses, with both methods' inference times.
    Categories,
}

/// The heading each evaluated cloud is seen at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Yaw {
    /// The objects' own heading.
    Canonical,
    /// Each cloud turned by a random heading about z, as a robot's scan comes.
    Random,
}

#[derive(Debug, Parser)]
#[command(about = "Evaluate a trained run, or run the paper's ablations")]
struct Args {
    /// A run folder written by `train` (holds config.json, tokenizer/, gnn/).
    #[arg(long, default_value = "checkpoints/default")]
    run: PathBuf,
    /// Evaluate on every object of this folder (for example ../shared/partnet-mobility) instead of the run's
    /// test split.
    #[arg(long)]
    data: Option<PathBuf>,
    /// Joint states drawn per object with `--data`.
    #[arg(long, default_value_t = 10)]
    poses: usize,
    #[arg(long, value_enum)]
    ablation: Option<Ablation>,
    /// The base config of an ablation; without it, the embedded configs/default.json.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Where `--ablation categories` looks for `<category>.json`.
    #[arg(long, default_value = "configs")]
    configs: PathBuf,
    /// `--ablation categories`: test objects per group that both methods run on, the first by id (0: all).
    #[arg(long, default_value_t = 10)]
    compared_objects: usize,
    /// `--ablation categories`: poses of each compared object (the GNN's test poses 0, 1, ...).
    #[arg(long, default_value_t = 1)]
    compared_poses: usize,
    /// `--ablation categories`: only these groups' categories (default: all six).
    #[arg(long, value_delimiter = ',')]
    categories: Vec<String>,
    /// T values of the ablations.
    #[arg(long, value_delimiter = ',', default_value = "1,3,5")]
    iterations: Vec<usize>,
    /// ndarray, flex, or with their cargo features wgpu[:N|:cpu] and cuda[:N].
    #[arg(long, default_value = "ndarray")]
    device: DeviceChoice,
    /// The clouds of the run's test split or of `--data` at the objects' own heading or each at a random one
    /// (default: the run's test split as it was trained, `--data` at the objects' own heading).
    #[arg(long, value_enum)]
    yaw: Option<Yaw>,
    /// Without `--data`: the run's test split, or its validation split, on which reading choices are tuned
    /// (its further turns are encoded on first use, beside the test split's).
    #[arg(long, value_enum, default_value = "test")]
    split: HeldOut,
    /// Also write the rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

fn main() -> Result<()> {
    keep_freed_memory();
    let args = Args::parse();
    // Tensor ops run on a rayon worker, not handed to the pool op by op (see `on_pool`).
    on_pool(None, || run(args))
}

/// Rows of the misread-names table under a run's figures.
const MISREAD_SHOWN: usize = 15;

fn run(args: Args) -> Result<()> {
    let device = args.device.device();
    let base = || -> Result<RunConfig> {
        Ok(match &args.config {
            Some(path) => RunConfig::load(path)?,
            None => RunConfig::embedded(),
        })
    };
    let (json, markdown, file): (String, String, PathBuf) = match args.ablation {
        Some(Ablation::Iterations) => {
            let config = base()?;
            let rows = ablation_iterations(&config, &args.iterations, &device)?;
            let md = table1_markdown("T", &rows);
            (
                rows_json(&rows),
                md,
                config.run_dir().join("ablation").join("iterations.md"),
            )
        }
        Some(Ablation::Categories) => {
            let config = base()?;
            let table3 = Table3Config::new()
                .with_iterations(args.iterations.clone())
                .with_compared_objects(args.compared_objects)
                .with_categories(args.categories.clone());
            let table3 = Table3Config {
                asdf_eval: table3.asdf_eval.clone().with_poses(args.compared_poses),
                ..table3
            };
            let rows = ablation_categories(&config, &args.configs, &table3, &device)?;
            let md = table3_markdown(&rows);
            (
                serde_json::to_string_pretty(&rows).unwrap_or_default(),
                md,
                config.run_dir().join("ablation").join("categories.md"),
            )
        }
        None => match &args.data {
            Some(data) => {
                let turned = args.yaw == Some(Yaw::Random);
                let result = evaluate_data(&args.run, data, args.poses, turned, &device)?;
                let mut md = table1_markdown("data", &result.rows);
                md.push_str(&confusions_markdown(&result.confusions, MISREAD_SHOWN));
                if !result.skipped.is_empty() {
                    md.push_str(&format!("\nskipped {} objects:\n", result.skipped.len()));
                    for s in &result.skipped {
                        md.push_str(&format!("- {}: {}\n", s.path.display(), s.reason));
                    }
                }
                (rows_json(&result.rows), md, args.run.join("eval-data.md"))
            }
            None => {
                let (rows, confusions, file) = match args.yaw {
                    None => {
                        let split = evaluate_run_split(&args.run, args.split, true, &device)?;
                        let file = match args.split {
                            HeldOut::Test => "eval.md",
                            HeldOut::Valid => "eval-valid.md",
                        };
                        (split.rows, split.confusions, file)
                    }
                    Some(yaw) => {
                        let turned = yaw == Yaw::Random;
                        let row = evaluate_run_heading(&args.run, turned, &device)?;
                        (
                            vec![row],
                            Vec::new(),
                            if turned {
                                "eval-yaw-random.md"
                            } else {
                                "eval-yaw-canonical.md"
                            },
                        )
                    }
                };
                let mut md = table1_markdown("run", &rows);
                md.push_str(&confusions_markdown(&confusions, MISREAD_SHOWN));
                (rows_json(&rows), md, args.run.join(file))
            }
        },
    };
    print!("{markdown}");
    write_atomic(&file, markdown.as_bytes())?;
    if let Some(path) = &args.json {
        write_atomic(path, json.as_bytes())?;
    }
    Ok(())
}
