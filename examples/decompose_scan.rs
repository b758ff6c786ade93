//! A scan file in, an articulated object out, through the library: what `decompose` does, for other Rust code.
//!
//! cargo run --release --example decompose_scan -- [RUN_DIR]   (default checkpoints/default, written by `train`)
//!
//! It captures a cabinet the run has never seen into a text scan (`x y z label`, labels 100, 200, ...), reads the
//! scan back, decomposes it, and writes the JSON answer, the object folder and a picture into a temporary folder.

use std::fmt::Write as _;
use std::path::PathBuf;

use artigraph::Decomposer;
use artigraph::asset::synthetic::{Category, generate};
use artigraph::atomic::write_atomic;
use artigraph::cloud::{CaptureConfig, SurfaceModel, sample_state};
use artigraph::device::DeviceChoice;
use artigraph::export::{DecompositionJson, draw_decomposition, joints_table};
use artigraph::graph::pose_rng;
use artigraph::scan::{Scan, Up};

fn main() -> anyhow::Result<()> {
    let run = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("checkpoints/default"), PathBuf::from);
    let device = DeviceChoice::Ndarray.device();
    let decomposer = Decomposer::load(&run, &device)?;

    // A scan as a sensor and a segmentation model would give it: object units, labels that are not 0..n.
    let dir = std::env::temp_dir().join("artigraph-decompose-scan");
    let object = generate(Category::StorageFurniture, 1, 515151);
    object.write(&dir)?;
    let model = SurfaceModel::load(&dir.join(&object.id))?;
    let mut rng = pose_rng(0, model.object.id(), 0);
    let q = sample_state(&model.object, &mut rng);
    let cloud = model.capture(&q, &CaptureConfig::new().with_num_points(4096), &mut rng)?;
    let mut text = String::new();
    for (p, &l) in cloud.points.iter().zip(&cloud.labels) {
        let x: [f64; 3] = std::array::from_fn(|a| p[a] as f64 * cloud.scale + cloud.centre[a]);
        writeln!(text, "{} {} {} {}", x[0], x[1], x[2], 100 * (l + 1))?;
    }
    let scan_path = dir.join("scan.txt");
    write_atomic(&scan_path, text.as_bytes())?;

    let scan = Scan::read(&scan_path, None)?;
    let labels = scan.part_labels();
    let input = scan.part_cloud(Up::Z);
    let result = decomposer.decompose(&input)?;
    let json = DecompositionJson::new(&result, |l| labels[l as usize], &Up::Z.from_z());
    print!("{}", joints_table(&json));

    write_atomic(
        &dir.join("answer.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    result.write_object(&input, &dir.join("decomposed"), |l| labels[l as usize])?;
    draw_decomposition(&result, &input, &dir.join("answer.png"), |l| {
        labels[l as usize]
    })?;
    println!(
        "wrote answer.json, decomposed/ and answer.png in {}",
        dir.display()
    );
    Ok(())
}
