//! `bench`: throughput and latency of the hot paths on `--device ndarray`, `flex` or both, as a table and, with
//! `--json`, a file. Shapes are fixed and printed beside each figure; `--quick` runs each case once, to check the
//! harness, and measures nothing worth reading.

use std::path::PathBuf;

use anyhow::Result;
use artigraph::atomic::write_atomic;
use artigraph::bench::{CASES, markdown, run_all};
use artigraph::device::{DeviceChoice, keep_freed_memory, on_pool};
use clap::Parser;

#[derive(Debug, Parser)]
#[command(about = "Benchmark the hot paths on the CPU backends, or on any device given")]
struct Args {
    /// Devices to run on, both CPU backends by default: ndarray, flex, or with their cargo features
    /// wgpu[:N|:cpu] and cuda[:N].
    #[arg(long, value_delimiter = ',', default_value = "ndarray,flex")]
    device: Vec<DeviceChoice>,
    /// One repetition per case, no warm-up.
    #[arg(long)]
    quick: bool,
    /// Cases to run (mpnn_train, mpnn_infer, dvae_train, decompose, decompose_parts, data); all by default.
    #[arg(long, value_delimiter = ',', value_parser = clap::builder::PossibleValuesParser::new(CASES))]
    case: Vec<String>,
    /// Worker threads the tensor ops may use; all cores by default. 0 runs them as the caller's, outside any pool.
    /// Also caps ndarray's matrix products, which keep threads of their own (`MATMUL_NUM_THREADS`, unless set).
    #[arg(long)]
    threads: Option<usize>,
    #[arg(long)]
    json: Option<PathBuf>,
}

fn main() -> Result<()> {
    keep_freed_memory();
    let args = Args::parse();
    if let Some(n) = args.threads
        && std::env::var_os("MATMUL_NUM_THREADS").is_none()
    {
        // SAFETY: no other thread runs yet; matrixmultiply reads the variable at its first product.
        unsafe { std::env::set_var("MATMUL_NUM_THREADS", n.max(1).to_string()) };
    }
    let results = match args.threads {
        Some(0) => run_all(&args.device, args.quick, &args.case),
        threads => on_pool(threads, || run_all(&args.device, args.quick, &args.case)),
    };
    print!("{}", markdown(&results));
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&results)?;
        write_atomic(path, json.as_bytes())?;
    }
    Ok(())
}
