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
use artigraph::train::learner::{earlier_checkpoint_dir, latest_checkpoint};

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
                    ..Features::default()
                },
            )
        })
        .collect();
    PartDataset { items }
}

/// The small network and batches every training test here uses, for `epochs` epochs.
fn tiny_config(epochs: usize) -> GnnTrainingConfig {
    GnnTrainingConfig::new()
        .with_model(
            MpnnConfig::new()
                .with_input_dim(8)
                .with_hidden(16)
                .with_edge_hidden(16)
                .with_iterations(1),
        )
        .with_num_epochs(epochs)
        .with_batch_size(4)
}

/// The backend's RNG is one per process, so tests that seed it and initialise models take turns.
static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn the_gnn_stage_trains_resumes_and_round_trips() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let d = DeviceChoice::Ndarray.device();
    let table = Arc::new(common::name_table());
    let (train, valid) = (parts(12, 8), parts(6, 8));
    let config = tiny_config(1);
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

#[test]
fn an_ensemble_trains_through_the_learner_and_a_single_networks_checkpoint_is_not_one() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let d = DeviceChoice::Ndarray.device();
    let table = Arc::new(common::name_table());
    let (train, valid) = (parts(12, 8), parts(6, 8));
    let single = tiny_config(1);
    let ensemble = single
        .clone()
        .with_model(single.model.clone().with_members(Some(2)));
    let dir = tempfile::tempdir().unwrap();
    let model = train_gnn(
        &dir.path().join("ensemble"),
        &train,
        &valid,
        table.clone(),
        &ensemble,
        &d,
        false,
    )
    .unwrap();
    let metrics = evaluate_gnn(&model, &valid, table.clone(), &d);
    let loaded = load_gnn(&dir.path().join("ensemble/gnn.bpk"), &ensemble, &d).unwrap();
    assert_eq!(evaluate_gnn(&loaded, &valid, table.clone(), &d), metrics);

    train_gnn(
        &dir.path().join("single"),
        &train,
        &valid,
        table,
        &single,
        &d,
        false,
    )
    .unwrap();
    let err = load_gnn(&dir.path().join("single/gnn.bpk"), &ensemble, &d).unwrap_err();
    assert!(err.to_string().contains("gnn.bpk"), "{err}");
}

#[test]
fn a_resume_passes_over_a_torn_checkpoint_and_ends_bit_identical() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let d = DeviceChoice::Ndarray.device();
    let table = Arc::new(common::name_table());
    let (train, valid) = (parts(12, 8), parts(6, 8));
    let config = tiny_config(3);
    let run = |dir: &std::path::Path, resume: bool| {
        train_gnn(dir, &train, &valid, table.clone(), &config, &d, resume).unwrap()
    };
    let (whole, torn) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let reference = common::weight_bits(&run(whole.path(), false));
    run(torn.path(), false);
    // A kill while epoch 3's records were written: its model record is cut short and the result is missing.
    let model = torn.path().join("checkpoint/model-3.bpk");
    let bytes = std::fs::read(&model).unwrap();
    std::fs::write(&model, &bytes[..bytes.len() / 2]).unwrap();
    std::fs::remove_file(torn.path().join("gnn.bpk")).unwrap();
    assert_eq!(latest_checkpoint(torn.path()), Some(2));
    assert!(common::weight_bits(&run(torn.path(), true)) == reference);
}

#[test]
fn a_fresh_start_sets_an_unfinished_runs_checkpoints_aside() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let d = DeviceChoice::Ndarray.device();
    let table = Arc::new(common::name_table());
    let (train, valid) = (parts(8, 8), parts(4, 8));
    let run = |dir: &std::path::Path, epochs, resume| {
        train_gnn(
            dir,
            &train,
            &valid,
            table.clone(),
            &tiny_config(epochs),
            &d,
            resume,
        )
        .unwrap()
    };
    let dir = tempfile::tempdir().unwrap();
    // An earlier 3-epoch run, killed before its result was written.
    run(dir.path(), 3, false);
    std::fs::remove_file(dir.path().join("gnn.bpk")).unwrap();
    assert_eq!(latest_checkpoint(dir.path()), Some(3));
    // Started afresh for 1 epoch, then resumed for 2: the resume continues this run, not the earlier one's epoch 3.
    run(dir.path(), 1, false);
    assert_eq!(latest_checkpoint(dir.path()), Some(1));
    let earlier = earlier_checkpoint_dir(dir.path());
    assert!(
        earlier.join("model-3.bpk").exists(),
        "the earlier run's checkpoints are kept"
    );
    run(dir.path(), 2, true);
    assert_eq!(latest_checkpoint(dir.path()), Some(2));
    // A folder with no complete checkpoint is left as it is.
    let bare = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(bare.path().join("checkpoint")).unwrap();
    run(bare.path(), 1, false);
    assert!(!earlier_checkpoint_dir(bare.path()).exists());
}

/// A disk that fills while epoch 2's model record is written: `/dev/full` stands in for the full disk at that one
/// file. Training stops with an error naming the record, leaves no record of epoch 2 and no `gnn.bpk`, and once
/// there is room a resume ends where an uninterrupted run does.
#[test]
fn a_full_disk_stops_training_with_an_error_and_leaves_no_torn_checkpoint() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let d = DeviceChoice::Ndarray.device();
    let table = Arc::new(common::name_table());
    let (train, valid) = (parts(12, 8), parts(6, 8));
    let config = tiny_config(3);
    let run = |dir: &std::path::Path, resume: bool| {
        train_gnn(dir, &train, &valid, table.clone(), &config, &d, resume)
    };
    let (whole, full) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let reference = common::weight_bits(&run(whole.path(), false).unwrap());

    let checkpoints = full.path().join("checkpoint");
    std::fs::create_dir_all(&checkpoints).unwrap();
    std::os::unix::fs::symlink("/dev/full", checkpoints.join(".model-2.bpk.tmp")).unwrap();
    let err = run(full.path(), false).unwrap_err().to_string();
    assert!(err.contains("model-2.bpk"), "{err}");
    assert!(!checkpoints.join("model-2.bpk").exists());
    assert!(!checkpoints.join(".model-2.bpk.tmp").exists());
    assert!(!full.path().join("gnn.bpk").exists());
    assert_eq!(latest_checkpoint(full.path()), Some(1));

    assert!(common::weight_bits(&run(full.path(), true).unwrap()) == reference);
}

#[test]
fn the_live_batch_figures_match_the_reported_metrics() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    use artigraph::eval::batch_metrics::batch_figures;
    use artigraph::eval::metrics::{MetricsAccumulator, ObjectPrediction};
    use artigraph::graph::GraphBatcher;
    use burn::data::dataloader::batcher::Batcher;
    use burn::prelude::*;

    let d = DeviceChoice::Ndarray.device();
    let table = Arc::new(common::name_table());
    let samples: Vec<_> = parts(6, 4).items.into_iter().map(|p| p.sample).collect();
    let batch = GraphBatcher::new(table.clone()).batch(samples.clone(), &d);
    let nodes = batch.counts.nodes;
    let edges = batch.counts.edges;
    d.seed(3);
    let lang = Tensor::<2>::random(
        [nodes, table.dim()],
        burn::tensor::Distribution::Normal(0.0, 1.0),
        &d,
    );
    let raw = Tensor::<2>::random([edges, 5], burn::tensor::Distribution::Normal(0.0, 2.0), &d);
    // χ's states live in [0, 1], as the network's sigmoid leaves them.
    let chi = Tensor::cat(
        vec![
            raw.clone().narrow(1, 0, 3),
            burn::tensor::activation::sigmoid(raw.narrow(1, 3, 2)),
        ],
        1,
    );
    let figures = batch_figures(lang.clone(), chi.clone(), &batch);

    let lang_host: Vec<f32> = lang.into_data().try_to_vec_as().unwrap();
    let chi_host: Vec<f32> = chi.into_data().try_to_vec_as().unwrap();
    let mut acc = MetricsAccumulator::default();
    let (mut node, mut edge) = (0, 0);
    let dim = table.dim();
    for s in &samples {
        let rows = &chi_host[edge * 5..(edge + s.num_edges()) * 5];
        acc.add(
            s,
            &ObjectPrediction {
                lang: lang_host[node * dim..(node + s.num_nodes) * dim].to_vec(),
                conf_logit: rows.chunks(5).map(|r| r[0]).collect(),
                type_logits: rows.chunks(5).map(|r| [r[1], r[2]]).collect(),
                states: rows.chunks(5).map(|r| [r[3], r[4]]).collect(),
                joint_axis: Vec::new(),
            },
            &table,
        );
        node += s.num_nodes;
        edge += s.num_edges();
    }
    let m = acc.summary();
    let value = |(t, _): &(Tensor<1>, usize)| t.clone().into_scalar::<f32>() as f64;
    for (live, reported) in [
        (value(&figures.lang_acc), m.lang_acc),
        (value(&figures.conf_acc), m.conf_acc),
        (value(&figures.type_acc), m.type_acc),
        (value(&figures.rev_err_deg), m.rev_err_deg),
        (value(&figures.pris_err_cm), m.pris_err_cm),
    ] {
        assert!(
            (live - reported).abs() < 1e-3 * reported.abs().max(1.0),
            "{live} vs {reported}"
        );
    }
    assert!(figures.rev_err_deg.1 > 0 && figures.pris_err_cm.1 > 0);
}

#[test]
fn a_geometry_with_principal_directions_is_its_own_size() {
    use artigraph::cloud::{PART_DIRECTION_DIM, PART_GEOMETRY_DIM};
    let with = MpnnConfig::new().with_geometry_dim(PART_GEOMETRY_DIM + PART_DIRECTION_DIM);
    let f = Features::of(&with).unwrap();
    assert!(f.part && f.directions && f.pairs);
    let plain = Features::of(&MpnnConfig::new()).unwrap();
    assert!(plain.part && !plain.directions);
    let err = Features::of(&with.with_geometry_dim(20)).unwrap_err();
    assert!(
        err.contains("geometry_dim is 20") && err.contains("27"),
        "{err}"
    );
    // The node features grow by the directions, after ψ and the part geometry.
    let points = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.5],
        [0.0, 0.0, 1.0],
    ];
    let labels = [0, 0, 1, 1];
    let psi = vec![0.5f32; 2 * 4];
    let (nodes, _) = artigraph::train::gnn::cloud_features(&points, &labels, 2, &psi, f);
    assert_eq!(
        nodes.len(),
        2 * (4 + PART_GEOMETRY_DIM + PART_DIRECTION_DIM)
    );
    let (plain_nodes, _) = artigraph::train::gnn::cloud_features(&points, &labels, 2, &psi, plain);
    let width = 4 + PART_GEOMETRY_DIM;
    assert_eq!(nodes[..width], plain_nodes[..width]);
}
