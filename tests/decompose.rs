//! `decompose` and what it is made of: the object written out at rest and loaded back, the joint axis head
//! beside the paper's four, and the command on a labeled PLY scan.

mod common;

use std::path::Path;
use std::process::Command;

use artigraph::asset::synthetic::{Category, generate};
use artigraph::cloud::{CaptureConfig, SurfaceModel};
use artigraph::device::DeviceChoice;
use artigraph::export::DecompositionJson;
use artigraph::graph::{GraphSample, JointType, pose_rng};
use artigraph::train::run::{
    ensure_data, ensure_gnn, ensure_gnn_in, ensure_part_embeddings, ensure_tokenizer,
    save_run_config,
};
use artigraph::{Decomposition, Joint, Part, PartCloud};

/// Mean nearest-neighbour distance from `a` to `b`, both ways, averaged.
fn chamfer(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let one = |a: &[[f32; 3]], b: &[[f32; 3]]| {
        a.iter()
            .map(|p| {
                b.iter()
                    .map(|q| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f32>())
                    .fold(f32::INFINITY, f32::min)
                    .sqrt() as f64
            })
            .sum::<f64>()
            / a.len() as f64
    };
    (one(a, b) + one(b, a)) / 2.0
}

/// A capture of `model` at `q` in object units, its labels, and its graph sample with the object-frame centre
/// the sample's cloud units are taken about.
struct Capture {
    points: Vec<[f32; 3]>,
    labels: Vec<u32>,
    sample: GraphSample,
    centre: [f32; 3],
}

fn object_points(model: &SurfaceModel, q: &[f64], seed: usize) -> Capture {
    let mut rng = pose_rng(7, model.object.id(), seed);
    let capture = CaptureConfig::new().with_num_points(1024);
    let cloud = model.capture(q, &capture, &mut rng).unwrap();
    let sample = GraphSample::new(model, cloud.clone(), q, &common::name_table()).unwrap();
    let points = cloud
        .points
        .iter()
        .map(|p| std::array::from_fn(|a| p[a] * cloud.scale as f32 + cloud.centre[a] as f32))
        .collect();
    Capture {
        points,
        labels: cloud.labels,
        sample,
        centre: cloud.centre.map(|v| v as f32),
    }
}

/// The true decomposition of a sample, as the decomposer would answer it, in object units.
fn truth(sample: &GraphSample, centre: [f32; 3]) -> Decomposition {
    let n = sample.num_nodes;
    let parts = (0..n)
        .map(|k| Part {
            label: k as u32,
            embedding: Vec::new(),
            name: sample.node_names[k].clone(),
            name_similarity: 1.0,
        })
        .collect();
    let mut joints = Vec::new();
    let mut has_parent = vec![false; n];
    for (&[i, j], e) in sample.edge_index.iter().zip(&sample.edges) {
        if !e.connected {
            continue;
        }
        has_parent[j as usize] = true;
        let joint_type = e.joint_type.unwrap_or(JointType::Prismatic);
        let range = e.range.unwrap_or([0.0, 0.0]);
        let state = e.state.unwrap_or(0.0);
        let to_object = |p: [f32; 3]| std::array::from_fn(|a| p[a] * sample.scale + centre[a]);
        joints.push(Joint {
            parent: i,
            child: j,
            confidence: 1.0,
            joint_type,
            type_probability: 1.0,
            state,
            range: Some(range),
            value: Some(range[0] + state * (range[1] - range[0])),
            axis: Some(e.axis.unwrap_or([0.0, 0.0, 1.0])),
            pivot: e
                .pivot
                .filter(|_| joint_type == JointType::Revolute)
                .map(to_object),
        });
    }
    Decomposition {
        parts,
        joints,
        root: has_parent.iter().position(|h| !h).map(|r| r as u32),
    }
}

#[test]
fn a_written_object_loads_back_and_poses_into_its_scan() {
    let dir = tempfile::tempdir().unwrap();
    let object = generate(Category::StorageFurniture, 3, 5);
    object.write(dir.path()).unwrap();
    let model = SurfaceModel::load(&dir.path().join(&object.id)).unwrap();
    // Every joint well open: 0.8 of its range.
    let q: Vec<f64> = model
        .object
        .joints()
        .iter()
        .map(|j| {
            j.finite_range()
                .map_or(0.0, |l| l.lower + 0.8 * (l.upper - l.lower))
        })
        .collect();
    let Capture {
        points,
        labels,
        sample,
        centre,
    } = object_points(&model, &q, 0);
    let decomposition = truth(&sample, centre);
    let scan = PartCloud {
        points: points.clone(),
        labels,
        ranges: Vec::new(),
    };
    let out = dir.path().join("written");
    let rest = decomposition
        .write_object(&scan, &out, |l| 100 + l as i64)
        .unwrap();
    assert_eq!(rest.points.len(), sample.num_nodes);

    // The project's own loader reads it back, with one part per input part.
    let loaded = SurfaceModel::load(&out).unwrap();
    assert_eq!(loaded.parts.parts.len(), sample.num_nodes);
    let summary = artigraph::asset::DatasetSummary::of_folder(&out).unwrap();
    assert_eq!((summary.objects, summary.parts), (1, sample.num_nodes));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("meta.json")).unwrap()).unwrap();
    assert_eq!(
        meta["link_labels"]["link_0"],
        100 + decomposition.root.unwrap() as i64
    );
    let observed: Vec<f64> = loaded
        .object
        .joints()
        .iter()
        .map(|j| meta["observed_state"][&j.name].as_f64().unwrap_or(0.0))
        .collect();

    // Posed at the observed state it covers the scan; at rest it does not.
    let posed = object_points(&loaded, &observed, 1).points;
    let closed = object_points(&loaded, &vec![0.0; observed.len()], 1).points;
    let scale = sample.scale as f64;
    let near = chamfer(&points, &posed) / scale;
    let far = chamfer(&points, &closed) / scale;
    let truth_rest = object_points(&model, &vec![0.0; q.len()], 2).points;
    let against_truth = chamfer(&truth_rest, &closed) / scale;
    let truth_posed = chamfer(&points, &object_points(&model, &q, 3).points) / scale;
    // Two captures of the same true object differ by `truth_posed` (sampling); the hulls add some more.
    let figures = format!(
        "posed {near:.4}, at rest {far:.4}, rest against the true closed object {against_truth:.4}, two true \
         captures {truth_posed:.4} (of the object's radius)"
    );
    assert!(near < 1.6 * truth_posed, "{figures}");
    assert!(far > 1.5 * near, "{figures}");
    // The rest pose is the true closed configuration: each axis's sign was chosen right.
    assert!(against_truth < 1.3 * truth_posed, "{figures}");
}

#[test]
fn the_axis_head_changes_nothing_of_the_paper_heads_and_decompose_writes_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let config = common::tiny_run_config(dir.path());
    let d = DeviceChoice::Ndarray.device();
    save_run_config(&config).unwrap();
    ensure_data(&config.tokenizer_data, &config.generate).unwrap();
    let (tokenizer, _) = ensure_tokenizer(&config, &d, false).unwrap();
    let parts = ensure_part_embeddings(&config, &tokenizer, &d).unwrap();

    // The paper's four heads are the same, to the bit, with the head at weight 0, trained, or left out.
    let mut paper = config.gnn.clone();
    paper.model.axis_hidden = None;
    paper.weights.axis = None;
    paper.weights.pivot = None;
    paper.weights.span = None;
    let without = ensure_gnn_in(
        &config,
        &paper,
        &dir.path().join("paper"),
        &parts,
        &d,
        false,
    )
    .unwrap();
    let mut silent = config.gnn.clone();
    silent.weights.axis = Some(0.0);
    silent.weights.pivot = Some(0.0);
    silent.weights.span = Some(0.0);
    let with = ensure_gnn_in(
        &config,
        &silent,
        &dir.path().join("silent"),
        &parts,
        &d,
        false,
    )
    .unwrap();
    assert!(without.axis_err_deg.is_none() && with.axis_err_deg.is_some());
    let four = |m: &artigraph::eval::metrics::DecompositionMetrics| {
        [
            m.lang_acc,
            m.conf_acc,
            m.type_acc,
            m.rev_err_deg,
            m.pris_err_cm,
            m.edge_f1,
            m.tree_acc,
        ]
        .map(|v| v.to_bits())
    };
    assert_eq!(four(&without), four(&with));
    let mut orphan = paper.clone();
    orphan.weights.axis = Some(1.0);
    let err = ensure_gnn_in(
        &config,
        &orphan,
        &dir.path().join("orphan"),
        &parts,
        &d,
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("axis_hidden"), "{err}");

    // The run itself, with the head trained, reports the axis and pivot errors; the head's input is detached,
    // so the four heads are still the paper network's.
    let metrics = ensure_gnn(&config, &parts, &d, false).unwrap();
    assert_eq!(four(&metrics), four(&without));
    let axis = metrics.axis_err_deg.unwrap();
    assert!((0.0..=90.0).contains(&axis), "{axis}");
    // The tiny test split may hold no revolute joint; where it does, the pivot error is a distance.
    assert!(metrics.pivot_err_cm.is_none_or(|p| p >= 0.0), "{metrics:?}");
    let written = std::fs::read_to_string(config.run_dir().join("metrics.json")).unwrap();
    assert!(written.contains("axis_err_deg"), "{written}");

    decompose_command(dir.path(), &config.run_dir());
}

/// `decompose` on a binary PLY of an unseen object with labels far from 0..n, then on bad input.
fn decompose_command(dir: &Path, run: &Path) {
    let object = generate(Category::StorageFurniture, 0, 4242);
    object.write(dir).unwrap();
    let model = SurfaceModel::load(&dir.join(&object.id)).unwrap();
    let q = vec![0.3; model.object.joints().len()];
    let Capture {
        points,
        labels,
        sample,
        ..
    } = object_points(&model, &q, 0);
    let mut ply = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property uint segment\nend_header\n",
        points.len()
    )
    .into_bytes();
    for (p, &l) in points.iter().zip(&labels) {
        for v in p {
            ply.extend(v.to_le_bytes());
        }
        ply.extend((4_000_000_000u32 - 10 * l).to_le_bytes());
    }
    let scan = dir.join("scan.ply");
    std::fs::write(&scan, ply).unwrap();
    let (json, out, png) = (
        dir.join("answer.json"),
        dir.join("object"),
        dir.join("answer.png"),
    );
    let output = Command::new(env!("CARGO_BIN_EXE_decompose"))
        .arg(&scan)
        .args(["--run", &run.display().to_string()])
        .args(["--json", &json.display().to_string()])
        .args(["--out", &out.display().to_string()])
        .args(["--png", &png.display().to_string()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("parent") && stdout.contains("axis"),
        "{stdout}"
    );

    let answer: DecompositionJson =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let mut wanted: Vec<i64> = labels
        .iter()
        .map(|&l| 4_000_000_000 - 10 * l as i64)
        .collect();
    wanted.sort_unstable();
    wanted.dedup();
    assert_eq!(
        answer.parts.iter().map(|p| p.label).collect::<Vec<_>>(),
        wanted
    );
    assert_eq!(answer.joints.len(), sample.num_nodes - 1);
    for j in &answer.joints {
        assert!(j.axis.is_some() && j.value.is_some());
        assert_eq!(j.pivot.is_some(), j.joint_type == "revolute");
        assert!(["revolute", "prismatic"].contains(&j.joint_type.as_str()));
    }
    let text = std::fs::read_to_string(&json).unwrap();
    for field in [
        "\"root\"",
        "\"name_similarity\"",
        "\"confidence\"",
        "\"state\"",
        "\"type\"",
    ] {
        assert!(text.contains(field), "{field} missing from {text}");
    }
    let loaded = SurfaceModel::load(&out).unwrap();
    assert_eq!(loaded.parts.parts.len(), sample.num_nodes);
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);

    // A missing run says how to make one; a bad scan is one error naming it.
    let missing = Command::new(env!("CARGO_BIN_EXE_decompose"))
        .arg(&scan)
        .args(["--run", &dir.join("nowhere").display().to_string()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&missing.stderr);
    assert!(
        !missing.status.success() && err.contains("cargo run --release --bin train"),
        "{err}"
    );
    std::fs::write(dir.join("bad.txt"), "1 2 3 4\n1 2 nan 5\n").unwrap();
    let bad = Command::new(env!("CARGO_BIN_EXE_decompose"))
        .arg(dir.join("bad.txt"))
        .args(["--run", &run.display().to_string()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success() && err.contains("bad.txt") && err.contains("not finite"),
        "{err}"
    );
}
