//! A whole tiny run (data, tokenizer, ψ cache, GNN) trained through the run functions, then used as `eval` and as
//! a library: `Decomposer::load(run)?.decompose(&cloud)?`.

mod common;

use std::path::Path;

use artigraph::cloud::{principal_heading, turn_about_z};
use artigraph::device::DeviceChoice;
use artigraph::eval::evaluate::{
    ablation_iterations, evaluate_run, evaluate_run_heading, evaluate_run_split,
};
use artigraph::graph::NameTable;
use artigraph::train::run::{
    HeldOut, RunConfig, ensure_category_metrics, ensure_data, ensure_gnn, ensure_part_embeddings,
    ensure_tokenizer, save_run_config,
};
use artigraph::train::timings::read_timings;
use artigraph::{Decomposer, Decomposition, PartCloud};

fn train(config: &RunConfig) -> artigraph::eval::metrics::DecompositionMetrics {
    let d = DeviceChoice::Ndarray.device();
    save_run_config(config).unwrap();
    ensure_data(&config.tokenizer_data, &config.generate).unwrap();
    let (tokenizer, report) = ensure_tokenizer(config, &d, false).unwrap();
    // The report measures reconstruction against the floor of its own validation objects, written with it.
    let floor = report
        .cd_l1_floor
        .expect("a freshly trained tokenizer reports its floor");
    assert!(floor > 0.0 && floor < report.cd_l1_centroid, "{report:?}");
    let written = std::fs::read_to_string(config.run_dir().join("tokenizer/metrics.json")).unwrap();
    assert!(written.contains("cd_l1_floor"), "{written}");
    let parts = ensure_part_embeddings(config, &tokenizer, &d).unwrap();
    ensure_gnn(config, &parts, &d, false).unwrap()
}

/// A cloud of an unseen object, in object units, with its labels renamed by `rename`.
fn object_cloud(dir: &Path, rename: impl Fn(u32) -> u32) -> PartCloud {
    common::unseen_cabinet_cloud(dir, 300, rename)
}

/// Metrics compared as JSON, where a figure with nothing to count (NaN) is `null` on both sides.
fn json(m: &artigraph::eval::metrics::DecompositionMetrics) -> String {
    serde_json::to_string(m).unwrap()
}

#[test]
fn a_trained_run_evaluates_and_decomposes_from_other_code() {
    let dir = tempfile::tempdir().unwrap();
    let config = common::tiny_run_config(dir.path());
    let metrics = train(&config);
    let d = DeviceChoice::Ndarray.device();
    let run = config.run_dir();

    // Every stage that worked left its time, memory and size; reusing the outputs leaves those records alone.
    let timings = read_timings(&run).unwrap();
    let names: Vec<&str> = timings.iter().map(|t| t.stage.as_str()).collect();
    assert_eq!(
        names,
        [
            "tokenizer data",
            "tokenizer",
            "tokenizer floor",
            "parts data",
            "part embeddings",
            "gnn"
        ]
    );
    for t in &timings {
        assert!(t.seconds > 0.0 && t.objects > 0 && t.clouds > 0, "{t:?}");
        assert!(!t.resumed, "{t:?}");
        if cfg!(target_os = "linux") {
            assert!(t.peak_mib.is_some_and(|m| m > 1.0), "{t:?}");
        }
    }

    // One category: its row of the per-category metrics is the whole test split's, and it is written.
    let (tokenizer, _) = ensure_tokenizer(&config, &d, false).unwrap();
    let parts = ensure_part_embeddings(&config, &tokenizer, &d).unwrap();
    assert_eq!(read_timings(&run).unwrap(), timings);
    let by_category = ensure_category_metrics(&config, &parts, &d).unwrap();
    assert_eq!(by_category.len(), 1);
    assert_eq!(json(&by_category[0].metrics), json(&metrics));
    assert!(run.join("metrics_by_category.json").exists());

    // `eval --run` recomputes what `train` reported, the whole split and per category.
    let row = evaluate_run(&run, &d).unwrap();
    assert_eq!(json(&row.metrics), json(&metrics));
    assert!(row.samples > 0 && row.objects > 0);
    let split = evaluate_run_split(&run, HeldOut::Test, true, &d).unwrap();
    assert_eq!(split.rows.len(), 2);
    assert_eq!(json(&split.rows[1].metrics), json(&by_category[0].metrics));
    assert_eq!(split.rows[1].label, by_category[0].category);

    // The T ablation reuses the run's own GNN for its T and trains the others in their own folders.
    let rows = ablation_iterations(&config, &[1, 2], &d).unwrap();
    assert_eq!(json(&rows[0].metrics), json(&metrics));
    assert!(run.join("ablation/iterations/T2/gnn.bpk").exists());

    // Read at three turns, which changes no weight: train's figures and eval's agree, and each further turn's ψ
    // of the test split is cached beside the split's own.
    let mut three = config.clone();
    three.gnn.model.turns = Some(3);
    save_run_config(&three).unwrap();
    let parts = ensure_part_embeddings(&three, &tokenizer, &d).unwrap();
    assert_eq!(parts.test_turns.len(), 2);
    assert!(run.join("embeddings/test-turn2of3.f32").exists());
    let turned_metrics = ensure_gnn(&three, &parts, &d, false).unwrap();
    assert_eq!(
        json(&evaluate_run(&run, &d).unwrap().metrics),
        json(&turned_metrics)
    );
    // The validation split reads the same way, on its own clouds, its further turns encoded on first use.
    assert!(!run.join("embeddings/valid-turn1of3.f32").exists());
    let valid = evaluate_run_split(&run, HeldOut::Valid, false, &d).unwrap();
    assert!(run.join("embeddings/valid-turn2of3.f32").exists());
    let own = &valid.rows[0];
    assert!(own.samples > 0 && own.samples == parts.splits.valid.samples.len());
    assert!(own.label.ends_with("(validation split)"), "{}", own.label);

    // Captured at random headings, the run reads its held-out clouds at their principal headings, as Decomposer
    // reads a scan, under their own cache names: so `eval --yaw` gives one answer at either heading.
    let mut headed = three.clone();
    headed.parts_data.capture.random_yaw = Some(true);
    save_run_config(&headed).unwrap();
    let parts = ensure_part_embeddings(&headed, &tokenizer, &d).unwrap();
    assert!(run.join("embeddings/test-principal-turn2of3.f32").exists());
    for s in &parts.held_out(HeldOut::Test).samples {
        let heading = principal_heading(&s.points);
        assert!(
            heading.sin().abs() < 1e-3 && heading.cos() > 0.0,
            "{heading}"
        );
    }
    let canonical = evaluate_run_heading(&run, false, &d).unwrap().metrics;
    let random = evaluate_run_heading(&run, true, &d).unwrap().metrics;
    // The same points up to rounding: each figure agrees to far below a reading's differences between headings.
    let figures = |m: &artigraph::eval::metrics::DecompositionMetrics| {
        let v: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&json(m)).unwrap();
        v.into_iter()
            .map(|(k, v)| (k, v.as_f64()))
            .collect::<Vec<_>>()
    };
    for ((key, a), (_, b)) in figures(&canonical).into_iter().zip(figures(&random)) {
        let same = match (a, b) {
            (Some(a), Some(b)) => (a - b).abs() <= 1e-4 * a.abs().max(1.0),
            (a, b) => a == b,
        };
        assert!(
            same,
            "{key}: {a:?} at the canonical heading, {b:?} at a random one"
        );
    }
    save_run_config(&config).unwrap();

    // From other code: labels are arbitrary integers and come back as given.
    let decomposer = Decomposer::load(&run, &d).unwrap();
    let mut cloud = object_cloud(dir.path(), |l| 10 * (l + 1));
    let mut labels = cloud.labels.clone();
    labels.sort_unstable();
    labels.dedup();
    cloud.set_range(labels[0], labels[1], [0.0, 0.5]);
    let result = decomposer.decompose(&cloud).unwrap();
    assert_eq!(
        result.parts.iter().map(|p| p.label).collect::<Vec<_>>(),
        labels
    );
    assert!(
        result
            .parts
            .iter()
            .all(|p| !p.name.is_empty() && p.embedding.len() == 384)
    );
    assert_spanning_tree(&result, &labels);
    assert_renaming_renames_only(&decomposer, dir.path(), &result);
    assert_bad_clouds_are_refused(&decomposer, &cloud);

    // A run whose config no longer matches its checkpoint is refused, naming the file.
    let mut changed = config.clone();
    changed.gnn.model.hidden = 24;
    save_run_config(&changed).unwrap();
    let err = Decomposer::load(&run, &d).unwrap_err().to_string();
    assert!(err.contains("gnn.bpk"), "{err}");
}

/// Every part but the root has exactly one parent, every figure is in its range, the joint whose range was
/// declared (the first two labels) has its value within it, and every joint has a unit axis and, when revolute,
/// a pivot from the joint axis head.
fn assert_spanning_tree(result: &Decomposition, labels: &[u32]) {
    assert_eq!(result.joints.len(), labels.len() - 1);
    let root = result.root.unwrap();
    assert!(result.joints.iter().all(|j| j.child != root));
    for j in &result.joints {
        assert!((0.0..=1.0).contains(&j.state) && (0.0..=1.0).contains(&j.confidence));
        assert!((0.5..=1.0).contains(&j.type_probability));
        let declared = j.parent == labels[0] && j.child == labels[1];
        let v = j
            .value
            .expect("the head predicts a range where none is declared");
        if declared {
            assert_eq!(j.range, Some([0.0, 0.5]));
            assert!((v - 0.5 * j.state).abs() < 1e-6);
        }
        let axis = j.axis.unwrap();
        assert!(
            (axis.iter().map(|a| a * a).sum::<f32>() - 1.0).abs() < 1e-4,
            "{axis:?}"
        );
        assert_eq!(
            j.pivot.is_some(),
            j.joint_type == artigraph::graph::JointType::Revolute
        );
    }
}

/// Renaming the labels renames the answer and changes nothing else.
fn assert_renaming_renames_only(decomposer: &Decomposer, dir: &Path, result: &Decomposition) {
    let renamed = object_cloud(dir, |l| 1000 - 10 * (l + 1));
    let other = decomposer.decompose(&renamed).unwrap();
    let map = |l: u32| 1000 - l;
    for part in &result.parts {
        let twin = other
            .parts
            .iter()
            .find(|p| p.label == map(part.label))
            .unwrap();
        assert_eq!(twin.name, part.name);
        for (a, b) in twin.embedding.iter().zip(&part.embedding) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
    }
    for joint in &result.joints {
        let twin = other
            .joints
            .iter()
            .find(|j| j.parent == map(joint.parent) && j.child == map(joint.child))
            .unwrap();
        assert_eq!(twin.joint_type, joint.joint_type);
        assert!((twin.state - joint.state).abs() < 1e-3);
    }
}

/// Bad input is an error that says what is wrong.
fn assert_bad_clouds_are_refused(decomposer: &Decomposer, cloud: &PartCloud) {
    let single = PartCloud {
        points: cloud.points.clone(),
        labels: vec![4; cloud.points.len()],
        ranges: Vec::new(),
    };
    let err = decomposer.decompose(&single).unwrap_err().to_string();
    assert!(err.contains("at least 2 parts"), "{err}");
    let mut nan = cloud.clone();
    nan.points[5][1] = f32::NAN;
    let err = decomposer.decompose(&nan).unwrap_err().to_string();
    assert!(err.contains("point 5 is not finite"), "{err}");
    let mut short = cloud.clone();
    short.labels.pop();
    assert!(
        decomposer
            .decompose(&short)
            .unwrap_err()
            .to_string()
            .contains("labels")
    );
    let few = PartCloud {
        points: cloud.points[..4].to_vec(),
        labels: cloud.labels[..4].to_vec(),
        ranges: Vec::new(),
    };
    assert!(
        decomposer
            .decompose(&few)
            .unwrap_err()
            .to_string()
            .contains("at least")
    );
}

fn turned(v: [f32; 3], angle: f64) -> [f32; 3] {
    turn_about_z(&[v], angle)[0]
}

#[test]
fn a_run_trained_at_random_headings_reads_a_scan_alike_at_eight_headings() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = RunConfig::new();
    config.parts_data.capture = config
        .parts_data
        .capture
        .clone()
        .with_random_yaw(Some(true));
    let names = NameTable::load(Path::new(&config.parts_data.name_table)).unwrap();
    let d = DeviceChoice::Ndarray.device();
    let decomposer = Decomposer::with_initial_weights(config, names, &d);
    // As captured (below the model's 1024 points) and thinned from a denser scan.
    for points in [600, 3000] {
        let cloud = common::unseen_cabinet_cloud(dir.path(), points, |l| l);
        let offset = [0.7f32, -1.3, 0.2];
        let at = |angle: f64| {
            let mut c = PartCloud::default();
            for (p, &l) in cloud.points.iter().zip(&cloud.labels) {
                let q = turned(*p, angle);
                c.push(std::array::from_fn(|a| q[a] + offset[a]), l);
            }
            decomposer.decompose(&c).unwrap()
        };
        let first = at(0.0);
        assert!(first.joints.iter().all(|j| j.axis.is_some()));
        for k in 1..8 {
            let angle = k as f64 * std::f64::consts::FRAC_PI_4;
            let other = at(angle);
            let names = |d: &Decomposition| -> Vec<(u32, String)> {
                d.parts.iter().map(|p| (p.label, p.name.clone())).collect()
            };
            assert_eq!(
                names(&other),
                names(&first),
                "{points} points, heading {k}/8"
            );
            assert_eq!(other.root, first.root);
            assert_eq!(other.joints.len(), first.joints.len());
            for (a, b) in first.joints.iter().zip(&other.joints) {
                assert_eq!(
                    (a.parent, a.child, a.joint_type),
                    (b.parent, b.child, b.joint_type)
                );
                let expected = turned(a.axis.unwrap(), angle);
                let got = b.axis.unwrap();
                let cos: f32 = (0..3).map(|i| expected[i] * got[i]).sum();
                assert!(
                    cos > 0.9999,
                    "{points} points, heading {k}/8: {expected:?} against {got:?}"
                );
                if let (Some(p), Some(q)) = (a.pivot, b.pivot) {
                    let expected = turned(std::array::from_fn(|i| p[i] - offset[i]), angle);
                    let gap = (0..3)
                        .map(|i| (expected[i] + offset[i] - q[i]).powi(2))
                        .sum::<f32>()
                        .sqrt();
                    assert!(
                        gap < 1e-3,
                        "{points} points, heading {k}/8: pivot off by {gap}"
                    );
                }
                assert!((a.state - b.state).abs() < 1e-3);
            }
        }
    }
}

#[test]
fn a_run_read_at_four_turns_reads_a_scan_turned_by_one_of_them_as_the_same_answer_turned() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = RunConfig::new();
    config.gnn.model.turns = Some(4);
    let names = NameTable::load(Path::new(&config.parts_data.name_table)).unwrap();
    let d = DeviceChoice::Ndarray.device();
    let decomposer = Decomposer::with_initial_weights(config.clone(), names.clone(), &d);
    config.gnn.model.turns = None;
    let single = Decomposer::with_initial_weights(config, names, &d);
    let cloud = common::unseen_cabinet_cloud(dir.path(), 600, |l| l);
    let quarter = std::f64::consts::FRAC_PI_2;
    let mut turned_cloud = PartCloud::default();
    for (p, &l) in cloud.points.iter().zip(&cloud.labels) {
        turned_cloud.push(turned(*p, quarter), l);
    }
    let first = decomposer.decompose(&cloud).unwrap();
    let other = decomposer.decompose(&turned_cloud).unwrap();
    // The four views of the turned scan are the first scan's four, so only the frame differs.
    for (a, b) in first.parts.iter().zip(&other.parts) {
        assert_eq!((a.label, &a.name), (b.label, &b.name));
        let gap = a
            .embedding
            .iter()
            .zip(&b.embedding)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(gap < 1e-4, "embedding of part {} off by {gap}", a.label);
    }
    assert_eq!(first.root, other.root);
    assert_eq!(first.joints.len(), other.joints.len());
    for (a, b) in first.joints.iter().zip(&other.joints) {
        assert_eq!(
            (a.parent, a.child, a.joint_type),
            (b.parent, b.child, b.joint_type)
        );
        assert!((a.state - b.state).abs() < 1e-4);
        assert!((a.confidence - b.confidence).abs() < 1e-4);
        let expected = turned(a.axis.unwrap(), quarter);
        let cos: f32 = (0..3).map(|i| expected[i] * b.axis.unwrap()[i]).sum();
        assert!(cos.abs() > 0.9999, "{expected:?} against {:?}", b.axis);
    }
    // Four readings are not one: the average is another answer.
    let plain = single.decompose(&cloud).unwrap();
    assert!(
        plain
            .parts
            .iter()
            .zip(&first.parts)
            .any(|(a, b)| a.embedding != b.embedding)
    );
}
