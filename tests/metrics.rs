//! The metrics on predictions built from the truth: perfect, then with known errors.

mod common;

use artigraph::asset::synthetic::Category;
use artigraph::cloud::{CaptureConfig, joint_axis_candidates, part_directions, sample_state};
use artigraph::eval::metrics::{
    JointAxis, MetricsAccumulator, ObjectPrediction, snap_hinge_pivots, snap_joint_axes,
};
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
        joint_axis: s
            .edges
            .iter()
            .map(|e| {
                let a = e.axis.unwrap_or([0.0, 0.0, 1.0]);
                let p = e.pivot.unwrap_or([0.0; 3]);
                // The axis with its sign flipped, and the pivot slid along the axis: neither is an error.
                JointAxis::from_row(&[
                    -a[0],
                    -a[1],
                    -a[2],
                    p[0] + 0.3 * a[0],
                    p[1] + 0.3 * a[1],
                    p[2] + 0.3 * a[2],
                    1.0,
                ])
            })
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
    assert!(
        m.axis_err_deg.unwrap() < 0.05 && m.pivot_err_cm.unwrap() < 1e-3,
        "{m:?}"
    );
}

#[test]
fn a_turned_axis_and_a_moved_pivot_give_their_angle_and_distance() {
    let table = common::name_table();
    let s = sample(Category::Door, 0);
    let mut p = perfect(&s, &table);
    let scale = s.scale as f64;
    for (e, target) in s.edges.iter().enumerate() {
        let (Some(a), Some(pivot)) = (target.axis, target.pivot) else {
            continue;
        };
        let n = perpendicular(a);
        // 30° off the axis, and the pivot 5 cm (in object units) off the line.
        let (c, sn) = (30f32.to_radians().cos(), 30f32.to_radians().sin());
        let offset = (0.05 / scale) as f32;
        p.joint_axis[e] = JointAxis::from_row(&[
            c * a[0] + sn * n[0],
            c * a[1] + sn * n[1],
            c * a[2] + sn * n[2],
            pivot[0] + offset * n[0],
            pivot[1] + offset * n[1],
            pivot[2] + offset * n[2],
            1.0,
        ]);
    }
    let mut acc = MetricsAccumulator::default();
    acc.add(&s, &p, &table);
    let m = acc.summary();
    assert!((m.axis_err_deg.unwrap() - 30.0).abs() < 0.01, "{m:?}");
    assert!((m.pivot_err_cm.unwrap() - 5.0).abs() < 0.01, "{m:?}");
}

/// A unit vector perpendicular to `a` (unit).
fn perpendicular(a: [f32; 3]) -> [f32; 3] {
    let other = if a[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let dot: f32 = (0..3).map(|k| a[k] * other[k]).sum();
    let n: [f32; 3] = std::array::from_fn(|k| other[k] - dot * a[k]);
    let len = n.iter().map(|v| v * v).sum::<f32>().sqrt();
    n.map(|v| v / len)
}

#[test]
fn an_axis_read_near_a_parts_direction_is_snapped_onto_it() {
    let table = common::name_table();
    let dir = tempfile::tempdir().unwrap();
    let model = common::synthetic_model(dir.path(), Category::StorageFurniture, 2, 4);
    let mut rng = pose_rng(3, model.object.id(), 0);
    let q = sample_state(&model.object, &mut rng);
    // At a random heading, so that the drawers' axes are not the frame's.
    let capture = CaptureConfig::new()
        .with_num_points(1024)
        .with_random_yaw(Some(true));
    let cloud = model.capture(&q, &capture, &mut rng).unwrap();
    let s = GraphSample::new(&model, cloud, &q, &table).unwrap();
    let mut p = perfect(&s, &table);
    let (mut joints, mut horizontal) = (0, 0);
    for (e, target) in s.edges.iter().enumerate() {
        let Some(a) = target.axis else { continue };
        joints += 1;
        horizontal += usize::from(a[2].abs() < 0.5 && a[0].abs().max(a[1].abs()) < 0.99);
        let n = perpendicular(a);
        let (c, sn) = (15f32.to_radians().cos(), 15f32.to_radians().sin());
        let old = p.joint_axis[e];
        p.joint_axis[e].axis = std::array::from_fn(|k| c * a[k] + sn * n[k]);
        p.joint_axis[e].pivot = old.pivot;
    }
    assert!(
        joints >= 2 && horizontal >= 1,
        "{joints} joints, {horizontal} off the frame's axes"
    );
    let before = p.joint_axis.clone();
    let score = |p: &ObjectPrediction| {
        let mut acc = MetricsAccumulator::default();
        acc.add(&s, p, &table);
        acc.summary()
    };
    assert!((score(&p).axis_err_deg.unwrap() - 15.0).abs() < 0.01);
    snap_joint_axes(
        &mut p.joint_axis,
        &s.edge_index,
        &s.points,
        &s.labels,
        s.num_nodes,
    );
    // Drawers slide along their depth: 15° off, each is read as its part's direction, within what the
    // principal axes of 1024 points resolve (a drawer's footprint is nearly square, so about 3°).
    let snapped = score(&p);
    assert!(snapped.axis_err_deg.unwrap() < 4.0, "{snapped:?}");
    let directions = part_directions(&s.points, &s.labels, s.num_nodes);
    for ((a, b), &[i, j]) in before.iter().zip(&p.joint_axis).zip(&s.edge_index) {
        assert_eq!((a.pivot, a.span), (b.pivot, b.span));
        // One of the pair's candidates, on the prediction's side.
        let dot: f32 = (0..3).map(|k| a.axis[k] * b.axis[k]).sum();
        let mut candidates = joint_axis_candidates(&directions, i as usize, j as usize);
        assert!(
            dot > 0.0 && candidates.any(|c| c == b.axis || c.map(|v| -v) == b.axis),
            "{a:?} -> {b:?}"
        );
    }
}

#[test]
fn a_pivot_read_off_the_hinge_edge_comes_back_to_the_axis() {
    let table = common::name_table();
    let s = sample(Category::Door, 1);
    let mut p = perfect(&s, &table);
    let scale = s.scale as f64;
    let mut hinges = 0;
    for (e, target) in s.edges.iter().enumerate() {
        let (Some(a), Some(pivot)) = (target.axis, target.pivot) else {
            continue;
        };
        hinges += 1;
        // 10 cm (in object units) off the line, across it.
        let n = perpendicular(a);
        let offset = (0.10 / scale) as f32;
        p.joint_axis[e].pivot = std::array::from_fn(|k| pivot[k] + offset * n[k]);
    }
    assert!(hinges >= 1);
    let score = |p: &ObjectPrediction| {
        let mut acc = MetricsAccumulator::default();
        acc.add(&s, p, &table);
        acc.summary().pivot_err_cm.unwrap()
    };
    assert!((score(&p) - 10.0).abs() < 0.01);
    let before = p.joint_axis.clone();
    snap_hinge_pivots(
        &mut p.joint_axis,
        &s.edge_index,
        &s.points,
        &s.labels,
        s.num_nodes,
    );
    // A door turns about the edge of its slab beside the frame: read there, within what 128 points resolve.
    let snapped = score(&p);
    assert!(snapped < 1.0, "{snapped}");
    for (a, b) in before.iter().zip(&p.joint_axis) {
        assert_eq!((a.axis, a.span), (b.axis, b.span));
    }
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

#[test]
fn a_misread_name_is_counted_as_that_confusion() {
    let table = common::name_table();
    let s = sample(Category::Door, 0);
    let names = &s.node_name_index;
    // Read the first part as the name of the first part that is named differently.
    let other = names.iter().position(|&n| n != names[0]).unwrap();
    let mut p = perfect(&s, &table);
    let dim = table.dim();
    p.lang[..dim].copy_from_slice(table.embedding(names[other]));
    let mut acc = MetricsAccumulator::default();
    acc.add(&s, &p, &table);
    let of = names.iter().filter(|&&n| n == names[0]).count();
    assert!((acc.summary().lang_acc - (1.0 - 1.0 / names.len() as f64)).abs() < 1e-9);
    let confusions = acc.name_confusions(&table);
    assert_eq!(confusions.len(), 1, "{confusions:?}");
    let c = &confusions[0];
    assert_eq!(c.category, s.category);
    assert_eq!(c.truth, table.names()[names[0]]);
    assert_eq!(c.read_as, table.names()[names[other]]);
    assert_eq!((c.parts, c.of), (1, of));
}
