//! `dataset`: inspect a folder of objects.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use artigraph::asset::{DatasetSummary, object_dirs};
use artigraph::atomic::write_atomic;
use artigraph::cloud::{
    CaptureConfig, ChamferFloor, GroupingConfig, SurfaceModel, chamfer_floor, forward_kinematics,
    sample_state,
};
use artigraph::graph::{DEFAULT_NAME_TABLE, GraphDataset, NameTable};
use artigraph::progress::bar;
use artigraph::scan::write_ply;
use clap::{Parser, Subcommand};
use rand::SeedableRng;
use rand::rngs::StdRng;

#[derive(Parser)]
#[command(about = "Inspect folders of articulated objects in the PartNet-Mobility format")]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Load every object (meshes included) and report objects, categories, parts, joints and failures. A folder
    /// that is itself an object (`decompose --out`) is reported as one.
    Summary {
        dir: PathBuf,
        /// Also write the summary as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Build labeled graph samples from every object and report their count and throughput.
    Samples {
        dir: PathBuf,
        /// Joint states drawn per instance.
        #[arg(long, default_value_t = 10)]
        poses: usize,
        /// Points per cloud.
        #[arg(long, default_value_t = 1024)]
        points: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, default_value = DEFAULT_NAME_TABLE)]
        names: PathBuf,
    },
    /// One object captured as a labeled scan for `decompose`: a binary PLY in the URDF's world frame (z up),
    /// labels 10 × link index + 3, in a joint state drawn within the limits.
    Scan {
        /// The object folder.
        dir: PathBuf,
        /// The PLY to write.
        out: PathBuf,
        #[arg(long, default_value_t = 20_000)]
        points: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Also write the true joints (type, value, axis, pivot in the same frame) as JSON here.
        #[arg(long)]
        truth: Option<PathBuf>,
    },
    /// The Chamfer-L1 floor of group reconstruction: every object captured twice per pose, independently, and the
    /// two compared group by group beside the centroid baseline, with the default tokenizer's capture and grouping.
    ChamferFloor {
        dir: PathBuf,
        /// Joint states drawn per object.
        #[arg(long, default_value_t = 2)]
        poses: usize,
        /// Objects whose folder name starts with this (for example `storage_furniture`); all by default.
        #[arg(long)]
        prefix: Option<String>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

fn main() -> Result<()> {
    match Args::parse().command {
        Command::Summary { dir, json } => {
            let summary = DatasetSummary::of_folder(&dir)?;
            print!("{}", summary.render());
            if let Some(path) = json {
                write_atomic(&path, serde_json::to_string_pretty(&summary)?.as_bytes())?;
            }
        }
        Command::Samples {
            dir,
            poses,
            points,
            seed,
            names,
        } => {
            let table = Arc::new(NameTable::load(&names)?);
            let load_start = std::time::Instant::now();
            let models = object_dirs(&dir)?
                .iter()
                .map(|d| SurfaceModel::load(d))
                .collect::<artigraph::Result<Vec<_>>>()
                .with_context(|| format!("loading {}", dir.display()))?;
            let load_s = load_start.elapsed().as_secs_f64();
            let capture = CaptureConfig::new().with_num_points(points);
            let refs: Vec<&SurfaceModel> = models.iter().collect();
            let start = std::time::Instant::now();
            let dataset = GraphDataset::build(&refs, poses, &capture, seed, &table)?;
            let secs = start.elapsed().as_secs_f64();
            let n = dataset.samples.len();
            let nodes: usize = dataset.samples.iter().map(|s| s.num_nodes).sum();
            println!(
                "objects          {} (loaded in {load_s:.2} s)",
                models.len()
            );
            println!("samples          {n} ({poses} poses each, {points} points)");
            println!("nodes per sample {:.2}", nodes as f64 / n.max(1) as f64);
            let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
            println!(
                "labeled clouds/s {:.1} ({secs:.2} s on {threads} threads)",
                n as f64 / secs
            );
        }
        Command::Scan {
            dir,
            out,
            points,
            seed,
            truth,
        } => {
            let model = SurfaceModel::load(&dir)?;
            let mut rng = StdRng::seed_from_u64(seed);
            let q = sample_state(&model.object, &mut rng);
            let capture = CaptureConfig::new().with_num_points(points);
            let cloud = model.capture(&q, &capture, &mut rng)?;
            let world: Vec<[f64; 3]> = cloud
                .points
                .iter()
                .map(|p| std::array::from_fn(|a| p[a] as f64 * cloud.scale + cloud.centre[a]))
                .collect();
            let labels: Vec<i64> = cloud
                .labels
                .iter()
                .map(|&l| 10 * model.parts.parts[cloud.label_part[l as usize]].link as i64 + 3)
                .collect();
            write_ply(&out, &world, &labels)?;
            if let Some(path) = &truth {
                write_atomic(path, scan_truth(&model, &q).to_string().as_bytes())?;
            }
            println!(
                "wrote {} ({} points, {} parts)",
                out.display(),
                world.len(),
                cloud.label_part.len()
            );
        }
        Command::ChamferFloor {
            dir,
            poses,
            prefix,
            seed,
        } => {
            let mut dirs = object_dirs(&dir)?;
            if let Some(prefix) = &prefix {
                dirs.retain(|d| {
                    d.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with(prefix.as_str()))
                });
            }
            let capture = CaptureConfig::new();
            let grouping = GroupingConfig::new();
            let mut rng = StdRng::seed_from_u64(seed);
            let mut floor = ChamferFloor::default();
            let progress = bar((dirs.len() * poses) as u64, "chamfer floor");
            for d in &dirs {
                let model = SurfaceModel::load(d)?;
                for _ in 0..poses {
                    floor.add(chamfer_floor(&model, &capture, &grouping, &mut rng)?);
                    progress.inc(1);
                }
            }
            progress.finish_and_clear();
            let per = |sum: f64| sum / floor.groups.max(1) as f64 * 1e3;
            println!(
                "objects {} x {poses} poses, {} groups of {} ({} points per cloud)",
                dirs.len(),
                floor.groups,
                grouping.group_size,
                capture.num_points
            );
            println!("cd_l1_centroid  {:.2} (1e-3)", per(floor.centroid));
            println!("cd_l1_resample  {:.2} (1e-3)", per(floor.resample));
            println!("resample / centroid  {:.3}", floor.ratio());
        }
    }
    Ok(())
}

/// The object's movable joints at state `q`, under the labels `dataset scan` writes: type, value, and the axis
/// and a point on it in the URDF's world frame.
fn scan_truth(model: &SurfaceModel, q: &[f64]) -> serde_json::Value {
    let poses = forward_kinematics(&model.object, q);
    let label = |part: usize| 10 * model.parts.parts[part].link as i64 + 3;
    let joints: Vec<serde_json::Value> = model
        .parts
        .edges
        .iter()
        .filter_map(|edge| {
            let jt = edge.joint?;
            let joint = &model.object.joints()[jt];
            joint.kind.is_movable().then(|| {
                let child = &poses[model.object.joint_links(jt).1];
                let axis = child.rotation * joint.axis.into_inner();
                let pivot = child.translation.vector;
                serde_json::json!({
                    "parent": label(edge.parent),
                    "child": label(edge.child),
                    "type": joint.kind.as_str(),
                    "value": q[jt],
                    "axis": [axis.x, axis.y, axis.z],
                    "pivot": [pivot.x, pivot.y, pivot.z],
                })
            })
        })
        .collect();
    serde_json::json!({ "joints": joints })
}
