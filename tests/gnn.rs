//! The GNN stage on tiny data: the Learner run writes its folder, resumes, and the checkpoint round-trips.

mod common;

use std::sync::Arc;

use artigraph::asset::synthetic::Category;
use artigraph::cloud::{CaptureConfig, sample_state};
use artigraph::device::DeviceChoice;
use artigraph::graph::pose_rng;
use artigraph::model::mpnn::MpnnConfig;
use artigraph::train::gnn::{
    Features, GnnTrainingConfig, PartDataset, PartSample, evaluate_gnn, load_gnn, train_gnn,
};
use artigraph::train::learner::latest_checkpoint;

fn parts(count: usize, dim: usize) -> PartDataset {
    let dir = tempfile::tempdir().unwrap();
    let table = common::name_table();
    let items = (0..count)
        .map(|i| {
            let model = common::synthetic_model(dir.path(), Category::ALL[i % 6], i, 1);
            let mut rng = pose_rng(0, model.object.id(), 0);
            let q = sample_state(&model.object, &mut rng);
            let cloud = model
                .capture(&q, &CaptureConfig::new().with_num_points(64), &mut rng)
                .unwrap();
            let sample = artigraph::graph::GraphSample::new(&model, cloud, &q, &table).unwrap();
            // ψ stands in for the tokenizer: a fixed pseudo-random vector per part name; the part geometry follows.
            let psi: Vec<f32> = sample
                .node_name_index
                .iter()
                .flat_map(|&n| (0..dim).map(move |k| ((n * 31 + k * 7) as f32).sin()))
                .collect();
            PartSample::new(
                sample,
                &psi,
                Features {
                    part: true,
                    pairs: true,
                },
            )
        })
        .collect();
    PartDataset { items }
}

#[test]
fn the_gnn_stage_trains_resumes_and_round_trips() {
    let d = DeviceChoice::Ndarray.device();
    let table = Arc::new(common::name_table());
    let (train, valid) = (parts(12, 8), parts(6, 8));
    let config = GnnTrainingConfig::new()
        .with_model(
            MpnnConfig::new()
                .with_input_dim(8)
                .with_hidden(16)
                .with_edge_hidden(16)
                .with_iterations(1),
        )
        .with_num_epochs(1)
        .with_batch_size(4);
    let dir = tempfile::tempdir().unwrap();
    let model = train_gnn(
        dir.path(),
        &train,
        &valid,
        table.clone(),
        &config,
        &d,
        false,
    )
    .unwrap();
    assert!(dir.path().join("gnn.bpk").exists() && dir.path().join("config.json").exists());
    assert_eq!(latest_checkpoint(dir.path()), Some(1));
    let metrics = evaluate_gnn(&model, &valid, table.clone(), &d);
    assert!((0.0..=1.0).contains(&metrics.conf_acc) && (0.0..=1.0).contains(&metrics.tree_acc));

    // The saved checkpoint gives the same answers; another config is refused with the file named.
    let loaded = load_gnn(&dir.path().join("gnn.bpk"), &config, &d).unwrap();
    assert_eq!(evaluate_gnn(&loaded, &valid, table.clone(), &d), metrics);
    let other = config
        .clone()
        .with_model(config.model.clone().with_hidden(24));
    let err = load_gnn(&dir.path().join("gnn.bpk"), &other, &d).unwrap_err();
    assert!(err.to_string().contains("gnn.bpk"), "{err}");

    // Resuming a 2-epoch run after epoch 1 trains epoch 2.
    train_gnn(
        dir.path(),
        &train,
        &valid,
        table,
        &config.with_num_epochs(2),
        &d,
        true,
    )
    .unwrap();
    assert_eq!(latest_checkpoint(dir.path()), Some(2));
}
