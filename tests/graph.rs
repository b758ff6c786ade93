//! Graph samples, splits and batches.

mod common;

use std::collections::BTreeSet;
use std::sync::Arc;

use artigraph::asset::synthetic::Category;
use artigraph::cloud::{CaptureConfig, sample_state};
use artigraph::graph::{
    GraphBatcher, GraphSample, JointType, Split, cosine, dot, pair_index, pose_rng, split_instances,
};
use burn::data::dataloader::batcher::Batcher;

fn samples(seed: u64, count: usize) -> Vec<GraphSample> {
    let dir = tempfile::tempdir().unwrap();
    let table = common::name_table();
    let capture = CaptureConfig::new().with_num_points(64);
    (0..count)
        .map(|i| {
            let category = Category::ALL[i % 6];
            let model = common::synthetic_model(dir.path(), category, i, seed);
            let mut rng = pose_rng(seed, model.object.id(), 0);
            let q = sample_state(&model.object, &mut rng);
            let cloud = model.capture(&q, &capture, &mut rng).unwrap();
            GraphSample::new(&model, cloud, &q, &table).unwrap()
        })
        .collect()
}

#[test]
fn targets_form_a_tree_over_all_ordered_pairs() {
    for s in samples(1, 12) {
        let n = s.num_nodes;
        assert_eq!(s.num_edges(), n * (n - 1));
        for (k, &[i, j]) in s.edge_index.iter().enumerate() {
            assert_ne!(i, j);
            assert_eq!(pair_index(n, i as usize, j as usize), k);
        }
        // Every node but the root has exactly one parent; no pair is connected both ways.
        let mut parents = vec![0; n];
        for (&[i, j], e) in s.edge_index.iter().zip(&s.edges) {
            if e.connected {
                parents[j as usize] += 1;
                assert!(!s.edges[pair_index(n, j as usize, i as usize)].connected);
            } else {
                assert!(e.joint_type.is_none() && e.state.is_none());
            }
            if let Some(state) = e.state {
                assert!((0.0..=1.0).contains(&state));
                assert!(e.joint_type.is_some() && e.range.is_some());
            }
        }
        assert_eq!(
            parents.iter().filter(|&&p| p == 0).count(),
            1,
            "{}",
            s.object_id
        );
        assert!(parents.iter().all(|&p| p <= 1));
        let body = [
            "furniture_body",
            "door_frame",
            "laptop_base",
            "glasses_body",
            "trashcan_body",
        ];
        let root = parents.iter().position(|&p| p == 0).unwrap();
        assert!(
            body.contains(&s.node_names[root].as_str()),
            "{}",
            s.node_names[root]
        );
    }
}

#[test]
fn relabelling_permutes_the_targets() {
    // Two clouds of the same object and joint state with different label orders carry the same targets.
    let dir = tempfile::tempdir().unwrap();
    let table = common::name_table();
    let model = common::synthetic_model(dir.path(), Category::StorageFurniture, 5, 2);
    let capture = CaptureConfig::new().with_num_points(64);
    let q = sample_state(&model.object, &mut pose_rng(0, "q", 0));
    let mut by_part = Vec::new();
    for seed in 0..6 {
        let cloud = model
            .capture(&q, &capture, &mut pose_rng(seed, "cloud", 0))
            .unwrap();
        let label_part = cloud.label_part.clone();
        let s = GraphSample::new(&model, cloud, &q, &table).unwrap();
        let n = s.num_nodes;
        let mut targets = BTreeSet::new();
        for (&[i, j], e) in s.edge_index.iter().zip(&s.edges) {
            if e.connected {
                let key = (label_part[i as usize], label_part[j as usize]);
                targets.insert(format!("{key:?} {:?} {:?}", e.joint_type, e.state));
            }
        }
        let names: Vec<(usize, String)> = (0..n)
            .map(|k| (label_part[k], s.node_names[k].clone()))
            .collect();
        let mut names = names;
        names.sort();
        by_part.push((targets, names));
    }
    assert!(by_part.windows(2).all(|w| w[0] == w[1]));
}

#[test]
fn batching_offsets_nodes_edges_and_points() {
    let items = samples(3, 4);
    let table = Arc::new(common::name_table());
    let device = artigraph::device::DeviceChoice::Ndarray.device();
    let batch = GraphBatcher::new(table.clone()).batch(items.clone(), &device);
    let nodes: usize = items.iter().map(|s| s.num_nodes).sum();
    let edges: usize = items.iter().map(|s| s.num_edges()).sum();
    assert_eq!(batch.num_graphs, 4);
    assert_eq!(batch.points.dims(), [4 * 64, 3]);
    assert_eq!(batch.edge_index.dims(), [2, edges]);
    assert_eq!(batch.lang_target.dims(), [nodes, table.dim()]);
    assert_eq!(batch.range.dims(), [edges, 2]);
    assert_eq!(*batch.node_ptr.last().unwrap(), nodes);

    let edge_index: Vec<i64> = batch
        .edge_index
        .clone()
        .into_data()
        .try_to_vec_as()
        .unwrap();
    let node_batch: Vec<i64> = batch.batch.clone().into_data().try_to_vec_as().unwrap();
    let point_node: Vec<i64> = batch
        .point_node
        .clone()
        .into_data()
        .try_to_vec_as()
        .unwrap();
    let point_batch: Vec<i64> = batch
        .point_batch
        .clone()
        .into_data()
        .try_to_vec_as()
        .unwrap();
    // Every edge and point stays inside its own graph.
    for e in 0..edges {
        let (s, t) = (edge_index[e] as usize, edge_index[edges + e] as usize);
        assert_eq!(node_batch[s], node_batch[t]);
    }
    for (p, &node) in point_node.iter().enumerate() {
        assert_eq!(node_batch[node as usize], point_batch[p]);
    }
    // The masks agree with the samples' targets.
    let type_mask: Vec<f32> = batch.type_mask.clone().into_data().try_to_vec_as().unwrap();
    let typed = items
        .iter()
        .flat_map(|s| &s.edges)
        .filter(|e| e.joint_type.is_some())
        .count();
    assert_eq!(type_mask.iter().filter(|&&m| m == 1.0).count(), typed);
    let types: Vec<i64> = batch
        .type_target
        .clone()
        .into_data()
        .try_to_vec_as()
        .unwrap();
    let revolute = items
        .iter()
        .flat_map(|s| &s.edges)
        .filter(|e| e.joint_type == Some(JointType::Revolute))
        .count();
    assert_eq!(types.iter().filter(|&&t| t == 1).count(), revolute);
    let lang: Vec<f32> = batch
        .lang_target
        .clone()
        .into_data()
        .try_to_vec_as()
        .unwrap();
    let first = items[0].node_name_index[0];
    assert_eq!(&lang[..table.dim()], table.embedding(first));
}

#[test]
fn splits_are_by_instance_and_deterministic() {
    let instances: Vec<(String, String)> = (0..50)
        .map(|i| (format!("sf_{i}"), "StorageFurniture".into()))
        .chain((0..20).map(|i| (format!("lp_{i}"), "laptop".into())))
        .collect();
    let a = split_instances(&instances, 4, 0.1, 0.2);
    assert_eq!(a, split_instances(&instances, 4, 0.1, 0.2));
    assert_ne!(a, split_instances(&instances, 5, 0.1, 0.2));
    let count =
        |range: std::ops::Range<usize>, s: Split| a[range].iter().filter(|&&x| x == s).count();
    assert_eq!(
        (count(0..50, Split::Test), count(0..50, Split::Valid)),
        (10, 5)
    );
    assert_eq!(
        (count(50..70, Split::Test), count(50..70, Split::Valid)),
        (4, 2)
    );
    // Adding another category leaves this one's split untouched.
    let fewer: Vec<(String, String)> = instances[..50].to_vec();
    assert_eq!(split_instances(&fewer, 4, 0.1, 0.2), a[..50].to_vec());
}

#[test]
fn a_dataset_config_builds_three_disjoint_splits() {
    let dir = tempfile::tempdir().unwrap();
    artigraph::asset::synthetic::write_dataset(
        dir.path(),
        &[Category::StorageFurniture, Category::Laptop],
        10,
        0,
    )
    .unwrap();
    let mut config = artigraph::graph::DatasetConfig::new()
        .with_root(dir.path().display().to_string())
        .with_poses_per_instance(3)
        .with_capture(CaptureConfig::new().with_num_points(64));
    config.name_table = format!(
        "{}/datasets/part_name_embeddings.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let splits = config.build().unwrap();
    // Only storage_furniture is selected by default: 10 instances cut 7 / 1 / 2, three poses each.
    assert_eq!(
        (
            splits.train.samples.len(),
            splits.valid.samples.len(),
            splits.test.samples.len()
        ),
        (21, 3, 6)
    );
    let ids = |d: &artigraph::graph::GraphDataset| {
        d.samples
            .iter()
            .map(|s| s.object_id.clone())
            .collect::<BTreeSet<_>>()
    };
    assert!(ids(&splits.train).is_disjoint(&ids(&splits.test)));
    assert!(ids(&splits.train).is_disjoint(&ids(&splits.valid)));
    assert!(
        splits
            .train
            .samples
            .iter()
            .all(|s| s.category == "StorageFurniture")
    );
    assert_eq!(
        splits.train.samples,
        config.build().unwrap().train.samples,
        "deterministic"
    );

    config.categories = vec!["sofa".into()];
    assert!(config.build().unwrap_err().to_string().contains("sofa"));
}

#[test]
fn each_sample_records_the_pose_its_joint_state_was_drawn_for() {
    use artigraph::graph::GraphDataset;
    let dir = tempfile::tempdir().unwrap();
    let table = common::name_table();
    let capture = CaptureConfig::new().with_num_points(64);
    let models: Vec<_> = (0..2)
        .map(|i| common::synthetic_model(dir.path(), Category::Laptop, i, 3))
        .collect();
    let refs: Vec<_> = models.iter().collect();
    let data = GraphDataset::build(&refs, 3, &capture, 7, &table).unwrap();
    let poses: Vec<usize> = data.samples.iter().map(|s| s.pose).collect();
    assert_eq!(poses, [0, 1, 2, 0, 1, 2]);
    // The state is the one `pose_rng` draws for that pose, so another method can be given the same one.
    for s in &data.samples {
        let model = models
            .iter()
            .find(|m| m.object.id() == s.object_id)
            .unwrap();
        let q = sample_state(&model.object, &mut pose_rng(7, &s.object_id, s.pose));
        let (j, joint) = model
            .object
            .joints()
            .iter()
            .enumerate()
            .find(|(_, j)| j.kind.is_movable())
            .unwrap();
        let expected = joint.finite_range().unwrap().fraction(q[j]) as f32;
        let state = s.edges.iter().find_map(|e| e.state).unwrap();
        assert_eq!(state, expected, "{} pose {}", s.object_id, s.pose);
    }
}

#[test]
fn a_name_is_nearest_to_its_own_scaled_embedding_and_agrees_with_cosine() {
    let table = common::name_table();
    for row in [0, table.len() / 2, table.len() - 1] {
        let x: Vec<f32> = table.embedding(row).iter().map(|v| 3.0 * v).collect();
        let (name, similarity) = table.nearest(&x);
        assert_eq!(name, table.names()[row]);
        assert!((similarity - 1.0).abs() < 1e-5, "{similarity}");
    }
    // A vector off every name: the pick is the argmax of the plain cosine, with its value.
    let x: Vec<f32> = (0..table.dim())
        .map(|i| ((i * 7) % 11) as f32 - 5.0)
        .collect();
    let (best, cos) = (0..table.len())
        .map(|r| (r, cosine(&x, table.embedding(r))))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let (row, similarity) = table.nearest_among(&x, None);
    assert_eq!(row, best);
    assert!((similarity - cos).abs() < 1e-6);
    // An odd length exercises the tail after the running sums' lanes.
    let a = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0];
    assert_eq!(dot(&a, &a), 506.0);
    assert_eq!(cosine(&a, &[0.0; 11]), 0.0);
}
