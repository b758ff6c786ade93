//! The metrics on predictions built from the truth: perfect, then with known errors.

mod common;

use artigraph::asset::synthetic::Category;
use artigraph::cloud::{CaptureConfig, sample_state};
use artigraph::eval::metrics::{MetricsAccumulator, ObjectPrediction};
use artigraph::graph::{EdgeTarget, GraphSample, JointType, pair_index, pose_rng};

fn sample(category: Category, index: usize) -> GraphSample {
    let dir = tempfile::tempdir().unwrap();
    let model = common::synthetic_model(dir.path(), category, index, 4);
    let mut rng = pose_rng(0, model.object.id(), 0);
    let q = sample_state(&model.object, &mut rng);
    let cloud = model
        .capture(&q, &CaptureConfig::new().with_num_points(128), &mut rng)
        .unwrap();
    GraphSample::new(&model, cloud, &q, &common::name_table()).unwrap()
}

fn perfect(s: &GraphSample, table: &artigraph::graph::NameTable) -> ObjectPrediction {
    ObjectPrediction {
        lang: s
            .node_name_index
            .iter()
            .flat_map(|&i| table.embedding(i).to_vec())
            .collect(),
        conf_logit: s
            .edges
            .iter()
            .map(|e| if e.connected { 8.0 } else { -8.0 })
            .collect(),
        type_logits: s
            .edges
            .iter()
            .map(|e| match e.joint_type {
                Some(JointType::Revolute) => [-1.0, 1.0],
                _ => [1.0, -1.0],
            })
            .collect(),
        states: s
            .edges
            .iter()
            .map(|e| [e.state.unwrap_or(0.0); 2])
            .collect(),
    }
}

#[test]
fn a_perfect_prediction_scores_perfectly() {
    let table = common::name_table();
    let mut acc = MetricsAccumulator::default();
    for (c, i) in [
        (Category::StorageFurniture, 1),
        (Category::Door, 0),
        (Category::Table, 2),
    ] {
        let s = sample(c, i);
        acc.add(&s, &perfect(&s, &table), &table);
    }
    let m = acc.summary();
    assert_eq!(
        (m.lang_acc, m.conf_acc, m.type_acc, m.edge_f1, m.tree_acc),
        (1.0, 1.0, 1.0, 1.0, 1.0)
    );
    assert!(
        m.rev_err_deg.abs() < 1e-4 && m.pris_err_cm.abs() < 1e-4,
        "{m:?}"
    );
}

#[test]
fn known_errors_give_known_figures() {
    let table = common::name_table();
    // A door with a lever: frame → door (revolute), door → handle (revolute).
    let s = (0..)
        .map(|i| sample(Category::Door, i))
        .find(|s| {
            let revolute = |e: &&EdgeTarget| e.joint_type == Some(JointType::Revolute);
            s.edges.iter().filter(revolute).count() == 2
        })
        .unwrap();
    let mut p = perfect(&s, &table);
    // The hinge is the joint out of the root, the one node that is nobody's child.
    let is_child = |n: u32| {
        s.edge_index
            .iter()
            .zip(&s.edges)
            .any(|(&[_, j], e)| e.connected && j == n)
    };
    let hinge = (0..s.num_edges())
        .find(|&e| s.edges[e].connected && !is_child(s.edge_index[e][0]))
        .unwrap();
    let [lower, upper] = s.edges[hinge].range.unwrap();
    p.states[hinge][1] += 0.1;
    // Reverse the hinge: the door is now predicted as the frame's parent, and so the root.
    let [i, j] = s.edge_index[hinge];
    p.conf_logit[hinge] = -8.0;
    p.conf_logit[pair_index(s.num_nodes, j as usize, i as usize)] = 8.0;
    let mut acc = MetricsAccumulator::default();
    acc.add(&s, &p, &table);
    let m = acc.summary();
    let pairs = (s.num_nodes * (s.num_nodes - 1)) as f64;
    assert!((m.conf_acc - (pairs - 2.0) / pairs).abs() < 1e-9);
    assert_eq!(m.tree_acc, 0.0);
    // One of two joints right, one wrong: precision = recall = 1/2.
    assert!((m.edge_f1 - 0.5).abs() < 1e-9, "{m:?}");
    // Two revolute joints, one off by 0.1 of its range.
    let expected = (0.1 * (upper - lower) as f64).to_degrees() / 2.0;
    assert!(
        (m.rev_err_deg - expected).abs() < 1e-3,
        "{} vs {expected}",
        m.rev_err_deg
    );
    assert!(m.pris_err_cm.is_nan(), "a door has no prismatic joint");
}
