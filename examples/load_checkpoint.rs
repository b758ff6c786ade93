//! Loads a trained run and decomposes a storage-furniture object it has never seen, printing the prediction beside
//! the truth.
//!
//! cargo run --release --example load_checkpoint -- [RUN_DIR]   (default checkpoints/default, written by `train`)

use std::path::PathBuf;

use artigraph::asset::synthetic::{Category, generate};
use artigraph::cloud::{SurfaceModel, sample_state};
use artigraph::device::DeviceChoice;
use artigraph::graph::{GraphSample, NameTable, pose_rng};
use artigraph::{Decomposer, PartCloud};

fn main() -> anyhow::Result<()> {
    let run = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("checkpoints/default"), PathBuf::from);
    let device = DeviceChoice::Ndarray.device();
    let decomposer = Decomposer::load(&run, &device)?;

    // A fresh object (seed 424242 is not one the default data uses), in a random joint state.
    let dir = std::env::temp_dir().join("artigraph-example");
    let object = generate(Category::StorageFurniture, 0, 424242);
    object.write(&dir)?;
    let model = SurfaceModel::load(&dir.join(&object.id))?;
    let mut rng = pose_rng(0, model.object.id(), 0);
    let q = sample_state(&model.object, &mut rng);
    let capture = &decomposer.config().parts_data.capture;
    let cloud = model.capture(&q, capture, &mut rng)?;
    let table = NameTable::load(&run.join("names.json"))?;
    let truth = GraphSample::new(&model, cloud.clone(), &q, &table)?;

    // Back to object units (metres), as a sensor would give them, with the true ranges declared.
    let mut input = PartCloud::default();
    for (p, &label) in cloud.points.iter().zip(&cloud.labels) {
        let s = cloud.scale as f32;
        let c = cloud.centre.map(|v| v as f32);
        input.push([p[0] * s + c[0], p[1] * s + c[1], p[2] * s + c[2]], label);
    }
    for (e, target) in truth.edges.iter().enumerate() {
        if let Some(range) = target.range {
            let [i, j] = truth.edge_index[e];
            input.set_range(i, j, range);
        }
    }
    let result = decomposer.decompose(&input)?;

    println!("{}: {} parts", object.id, result.parts.len());
    for part in &result.parts {
        println!(
            "  part {}: {} (cosine {:.2}), truly {}",
            part.label, part.name, part.name_similarity, truth.node_names[part.label as usize]
        );
    }
    println!("predicted joints (root {:?}):", result.root);
    for j in &result.joints {
        println!(
            "  {} -> {}: conf {:.2}, {:?} (p {:.2}), state {:.2}, value {:?}",
            j.parent, j.child, j.confidence, j.joint_type, j.type_probability, j.state, j.value
        );
    }
    println!("true joints:");
    for (e, target) in truth.edges.iter().enumerate() {
        if target.connected {
            let [i, j] = truth.edge_index[e];
            println!(
                "  {i} -> {j}: {:?}, state {:?}",
                target.joint_type, target.state
            );
        }
    }
    Ok(())
}
