//! `decompose`: a labeled scan (PLY or `x y z label` text) in; part names, the kinematic tree, joint types,
//! states, axes and pivots out, as a table on stdout, as JSON (`--json`), as a PartNet-Mobility folder a
//! simulator or this project loads (`--out`), and as a picture (`--png`).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use artigraph::Decomposer;
use artigraph::atomic::write_atomic;
use artigraph::device::DeviceChoice;
use artigraph::export::{DecompositionJson, draw_decomposition, joints_table};
use artigraph::graph::NameTable;
use artigraph::scan::{Scan, Up};
use clap::Parser;

#[derive(Debug, Parser)]
#[command(about = "Decompose a labeled point cloud into named parts and joints, and write it out")]
struct Args {
    /// The scan: PLY (ASCII or binary) with float x, y, z and an integer label per vertex, or text lines
    /// `x y z label`.
    scan: PathBuf,
    /// A run folder written by `train`.
    #[arg(long, default_value = "checkpoints/default")]
    run: PathBuf,
    /// The vertex property holding the part label (default: the first of label, part, part_id, segment,
    /// instance).
    #[arg(long)]
    label_field: Option<String>,
    /// Which of the scan's axes points up: x, y, z, -x, -y or -z.
    #[arg(long, default_value = "z")]
    up: Up,
    /// A name table in the format of datasets/part_name_embeddings.json to name parts from, instead of the
    /// run's own.
    #[arg(long)]
    names: Option<PathBuf>,
    /// Write the answer as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write the object here in the PartNet-Mobility format (mobility.urdf, semantics.txt, meta.json,
    /// textured_objs/), its parts in the closed configuration.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Draw the parts, axes and names from two viewpoints into this PNG.
    #[arg(long)]
    png: Option<PathBuf>,
    /// ndarray, flex, or with their cargo features wgpu[:N|:cpu] and cuda[:N].
    #[arg(long, default_value = "ndarray")]
    device: DeviceChoice,
}

fn main() -> Result<()> {
    let args = Args::parse();
    if !args.run.join("config.json").exists() {
        bail!(
            "{}: no trained run here. Make the default one with `cargo run --release --bin train` (about 5 \
             minutes on 2 cores), or name another with --run",
            args.run.display()
        );
    }
    let scan = Scan::read(&args.scan, args.label_field.as_deref())?;
    let part_labels = scan.part_labels();
    let cloud = scan.part_cloud(args.up);
    let device = args.device.device();
    let mut decomposer = Decomposer::load(&args.run, &device)?;
    if let Some(path) = &args.names {
        decomposer = decomposer.with_names(NameTable::load(path)?)?;
    }
    let decomposition = decomposer
        .decompose(&cloud)
        .with_context(|| format!("decomposing {}", args.scan.display()))?;
    let json = DecompositionJson::new(
        &decomposition,
        |l| part_labels[l as usize],
        &args.up.from_z(),
    );
    print!("{}", joints_table(&json));
    if let Some(path) = &args.json {
        write_atomic(path, serde_json::to_string_pretty(&json)?.as_bytes())?;
        println!("wrote {}", path.display());
    }
    if let Some(dir) = &args.out {
        decomposition.write_object(&cloud, dir, |l| part_labels[l as usize])?;
        println!("wrote {} (z up: the scan turned by --up)", dir.display());
    }
    if let Some(path) = &args.png {
        draw_decomposition(&decomposition, &cloud, path, |l| part_labels[l as usize])?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
