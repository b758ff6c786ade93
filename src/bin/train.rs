//! `train`: the whole method from one config. With no arguments it runs `configs/default.json` (embedded).

use std::path::PathBuf;

use anyhow::{Result, bail};
use artigraph::device::{DeviceChoice, keep_freed_memory, on_pool};
use artigraph::eval::report::{ReportRow, table1_markdown};
use artigraph::train::run::{
    RunConfig, ensure_category_metrics, ensure_gnn, ensure_part_embeddings, ensure_run_data,
    ensure_tokenizer, save_run_config,
};
use artigraph::train::timings::{TIMINGS_FILE, read_timings};
use clap::{Parser, ValueEnum};

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Stage {
    /// Generate the synthetic data when the data folder is empty.
    Data,
    /// Pretrain the tokenizer (the data stage first).
    Dvae,
    /// Cache the part embeddings ψ of the part data (the stages before first).
    Embeddings,
    /// Train the GNN on the cached ψ and report the test metrics (the stages before first).
    Gnn,
    /// Every stage built so far.
    All,
}

#[derive(Parser)]
#[command(
    about = "Train artigraph: data, the tokenizer, the cached part embeddings, then the GNN and its test metrics"
)]
struct Args {
    /// A run config (JSON); without it, the embedded configs/default.json.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Overrides the config's run folder.
    #[arg(long)]
    run: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "all")]
    stage: Stage,
    /// ndarray, flex, or with their cargo features wgpu[:N|:cpu] and cuda[:N].
    #[arg(long, default_value = "ndarray")]
    device: DeviceChoice,
    /// Train the tokenizer and the GNN on several devices at once (Burn's multi-device strategy), for example
    /// `cuda:0,cuda:1`; the first is where the rest of the run goes. Sets both stages' `devices`.
    #[arg(long, value_delimiter = ',', conflicts_with = "device")]
    devices: Vec<DeviceChoice>,
    /// Continue an interrupted run from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Print the effective config as JSON and stop.
    #[arg(long)]
    print_config: bool,
    /// Print the code's default config (what configs/default.json holds) and stop.
    #[arg(long)]
    print_defaults: bool,
    /// Points the config's data source named NAME at PATH, in both data configs, for example
    /// `--source-root partnet=/data/partnet-mobility` for a full PartNet-Mobility download. Repeatable.
    #[arg(long, value_name = "NAME=PATH")]
    source_root: Vec<String>,
}

fn main() -> Result<()> {
    keep_freed_memory();
    let args = Args::parse();
    // Tensor ops run on a rayon worker, not handed to the pool op by op (see `on_pool`).
    on_pool(None, || run(args))
}

fn run(args: Args) -> Result<()> {
    if args.print_defaults {
        println!("{}", RunConfig::new());
        return Ok(());
    }
    let mut config = match &args.config {
        Some(path) => RunConfig::load(path)?,
        None => RunConfig::embedded(),
    };
    if let Some(run) = &args.run {
        config.run_dir = run.display().to_string();
    }
    for spec in &args.source_root {
        let Some((name, root)) = spec.split_once('=') else {
            bail!("--source-root takes NAME=PATH, not `{spec}`");
        };
        let changed = config.tokenizer_data.set_source_root(name, root)
            + config.parts_data.set_source_root(name, root);
        if changed == 0 {
            bail!("--source-root {spec}: the config has no data source named `{name}`");
        }
    }
    if !args.devices.is_empty() {
        config.tokenizer.devices = Some(args.devices.clone());
        config.gnn.devices = Some(args.devices.clone());
    }
    if args.print_config {
        println!("{config}");
        return Ok(());
    }
    let device = args.devices.first().unwrap_or(&args.device).device();
    save_run_config(&config)?;
    ensure_run_data(&config, &config.tokenizer_data, "data (tokenizer)")?;
    if args.stage == Stage::Data {
        return Ok(());
    }
    let (tokenizer, report) = ensure_tokenizer(&config, &device, args.resume)?;
    let coarse = report
        .cd_l1_coarse
        .map_or(String::new(), |c| format!("  coarse {c:.2}e-3"));
    let floor = report
        .cd_l1_floor
        .map_or(String::new(), |f| format!("  floor {f:.2}e-3"));
    println!(
        "tokenizer  cd_l1 {:.2}e-3{coarse}{floor}  centroid {:.2}e-3  kl {:.3}  tokens {}/{}  ({:.0} s)",
        report.cd_l1,
        report.cd_l1_centroid,
        report.kl,
        report.tokens_used,
        report.num_tokens,
        report.wall_time_s
    );
    if args.stage == Stage::Dvae {
        return Ok(());
    }
    ensure_run_data(&config, &config.parts_data, "data (parts)")?;
    let start = std::time::Instant::now();
    let parts = ensure_part_embeddings(&config, &tokenizer, &device)?;
    println!(
        "part embeddings  {} / {} / {} samples (train / valid / test), dim {}  ({:.1} s)",
        parts.train.len(),
        parts.valid.len(),
        parts.test.len(),
        parts.train.dim,
        start.elapsed().as_secs_f64()
    );
    if args.stage == Stage::Embeddings {
        return Ok(());
    }
    let m = ensure_gnn(&config, &parts, &device, args.resume)?;
    println!(
        "\n| lang acc | conf acc | type acc | rev err (°) | pris err (cm) | edge F1 | tree acc |"
    );
    println!("|---|---|---|---|---|---|---|");
    println!(
        "| {:.3} | {:.3} | {:.3} | {:.1} | {:.1} | {:.3} | {:.3} |",
        m.lang_acc, m.conf_acc, m.type_acc, m.rev_err_deg, m.pris_err_cm, m.edge_f1, m.tree_acc
    );
    let categories = ensure_category_metrics(&config, &parts, &device)?;
    if categories.len() > 1 {
        let rows: Vec<ReportRow> = categories.into_iter().map(ReportRow::from).collect();
        println!(
            "\ntest split by category:\n\n{}",
            table1_markdown("category", &rows)
        );
    }
    print_timings(&config);
    Ok(())
}

/// The run's stages with their time and peak memory, from `timings.json`.
fn print_timings(config: &RunConfig) {
    let Ok(stages) = read_timings(&config.run_dir()) else {
        return;
    };
    println!(
        "\n{} (time and peak memory of each stage):\n",
        config.run_dir().join(TIMINGS_FILE).display()
    );
    println!("| stage | objects | clouds | s | ms/object | peak MiB |");
    println!("|---|---|---|---|---|---|");
    let peak = stages.iter().filter_map(|t| t.peak_mib).fold(0.0, f64::max);
    for t in stages {
        let per_object = t
            .seconds_per_object()
            .map_or("–".into(), |s| format!("{:.0}", s * 1e3));
        let stage_peak = t.peak_mib.map_or("–".into(), |m| format!("{m:.0}"));
        let resumed = if t.resumed { " (resumed)" } else { "" };
        println!(
            "| {}{resumed} | {} | {} | {:.1} | {per_object} | {stage_peak} |",
            t.stage, t.objects, t.clouds, t.seconds
        );
    }
    // Each stage resets the kernel's high-water mark, so the run's peak is the largest stage's.
    println!("\npeak memory {peak:.0} MiB");
}
