//! Throughput and latency of the hot paths at fixed, documented shapes, on a chosen device. `bench` prints them;
//! `quick` shrinks the repetitions so that a test can check the harness runs without timing anything.

use std::time::Instant;

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use burn::tensor::Distribution;

use crate::asset::synthetic::{Category, generate};
use crate::cloud::{CaptureConfig, SurfaceModel, sample_state};
use crate::decomposer::{Decomposer, PartCloud, StageTimes};
use crate::device::DeviceChoice;
use crate::graph::pose_rng;
use crate::graph::{NameTable, candidate_pairs};
use crate::model::dvae::DvaeConfig;
use crate::model::gine::Aggregation;
use crate::model::mpnn::{Mpnn, MpnnConfig};
use crate::train::run::RunConfig;
use crate::train::tokens::{GroupedCloud, grouped_tensors};

/// One measured case.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BenchResult {
    pub case: String,
    pub device: String,
    /// What one repetition processes, and the shapes.
    pub shape: String,
    /// Mean seconds per repetition after warm-up.
    pub seconds: f64,
    /// The figure the case reports, in `unit`.
    pub value: f64,
    pub unit: String,
    /// The process's peak resident memory over the case, in MiB, where the case measures it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_mib: Option<f64>,
}

/// Repetitions after `warmup` untimed ones.
#[derive(Debug, Clone, Copy)]
pub struct Repeats {
    pub warmup: usize,
    pub timed: usize,
}

impl Repeats {
    pub fn new(quick: bool) -> Self {
        if quick {
            Self {
                warmup: 0,
                timed: 1,
            }
        } else {
            Self {
                warmup: 5,
                timed: 30,
            }
        }
    }
}

impl Repeats {
    /// At most 1 warm-up and 5 timed repetitions, for the cases whose one repetition takes most of a second.
    pub fn few(self) -> Self {
        Self {
            warmup: self.warmup.min(1),
            timed: self.timed.min(5),
        }
    }
}

/// Seconds per call of `f`, waiting for `device`'s queued work before the clock starts and stops: a GPU backend
/// returns from a step before it has run. `None` for work that reads its result back to the host anyway.
fn time(repeats: Repeats, device: Option<&Device>, mut f: impl FnMut()) -> f64 {
    let sync = || {
        if let Some(device) = device {
            let _ = device.sync();
        }
    };
    for _ in 0..repeats.warmup {
        f();
    }
    sync();
    let start = Instant::now();
    for _ in 0..repeats.timed.max(1) {
        f();
    }
    sync();
    start.elapsed().as_secs_f64() / repeats.timed.max(1) as f64
}

/// Seconds per optimiser step (`loss`, backward, Adam) of `model`, as [`time`] counts them. The step is taken on
/// a clone while the model itself stays alive until it returns, as Burn's Learner does
/// (`self.model = self.model().optimize(..)`), so the optimiser meets every parameter shared, as in `train`.
fn time_steps<M: Module>(repeats: Repeats, model: M, loss: impl Fn(&M) -> Tensor<1>) -> f64 {
    let device = model.devices().first().cloned().unwrap_or_default();
    let mut model = model;
    let mut optim = crate::ops::adam_optimizer(&AdamConfig::new());
    time(repeats, Some(&device), || {
        let grads = GradientsParams::from_grads(loss(&model).backward(), &model);
        model = optim.step(1e-3, model.clone(), grads);
    })
}

/// `configs/dvae_paper.json`'s tokenizer: Point-BERT's widths, 8192 tokens of 768.
pub fn paper_dvae() -> DvaeConfig {
    let run: RunConfig = serde_json::from_str(include_str!("../configs/dvae_paper.json"))
        .expect("configs/dvae_paper.json is checked by a test");
    run.tokenizer.model
}

/// The paper's network at the peer's shapes: ψ of 768, hidden 256, language 384, GINE's sum, no geometry, and
/// the paper's four heads alone, as the peer has (the joint axis head is this project's).
pub fn paper_mpnn(iterations: usize) -> MpnnConfig {
    MpnnConfig::new()
        .with_input_dim(768)
        .with_geometry_dim(0)
        .with_pair_geometry_dim(0)
        .with_aggregation(Aggregation::Sum)
        .with_iterations(iterations)
        .with_axis_hidden(None)
}

/// `graphs` complete graphs of `parts` parts: [2, graphs · parts · (parts − 1)] edge index.
fn complete_graphs(graphs: usize, parts: usize, device: &Device) -> Tensor<2, Int> {
    let pairs = candidate_pairs(parts);
    let mut sources = Vec::new();
    let mut targets = Vec::new();
    for g in 0..graphs {
        for &[i, j] in &pairs {
            sources.push((g * parts + i as usize) as i64);
            targets.push((g * parts + j as usize) as i64);
        }
    }
    let e = sources.len();
    sources.extend(targets);
    Tensor::from_data(TensorData::new(sources, [2, e]), device)
}

/// A stand-in for the four loss terms' cost: squared outputs, so backward reaches every weight.
fn stand_in_loss(model: &Mpnn, psi: &Tensor<2>, edges: &Tensor<2, Int>) -> Tensor<1> {
    let out = model.forward(psi.clone(), edges.clone());
    out.lang.powi_scalar(2).mean() + out.chi.powi_scalar(2).mean()
}

/// mpnn_train: one optimiser step (forward, backward, Adam) on 32 graphs of 4 parts, every ordered pair a
/// candidate edge, at [`paper_mpnn`]'s shapes.
pub fn mpnn_train(choice: DeviceChoice, iterations: usize, repeats: Repeats) -> BenchResult {
    mpnn_train_graphs(choice, iterations, 32, 4, repeats)
}

/// The graphs per step of the scaling rows at `parts` parts: about 4,000 ordered pairs, so that the rows do
/// comparable work and their cost per pair can be read side by side (the peer's `scaling_graphs`).
pub fn scaling_graphs(parts: usize) -> usize {
    (4000 / (parts * parts.saturating_sub(1)).max(1)).max(1)
}

/// The part counts of the `mpnn_train` scaling rows.
pub const TRAIN_SCALING_PARTS: [usize; 2] = [16, 64];

/// mpnn_train T=3 (N parts): [`mpnn_train`] on [`scaling_graphs`] complete graphs of `parts` parts.
pub fn mpnn_train_parts(choice: DeviceChoice, parts: usize, repeats: Repeats) -> BenchResult {
    mpnn_train_graphs(choice, 3, scaling_graphs(parts), parts, repeats)
}

fn mpnn_train_graphs(
    choice: DeviceChoice,
    iterations: usize,
    graphs: usize,
    parts: usize,
    repeats: Repeats,
) -> BenchResult {
    let device = choice.device().autodiff();
    let edges = complete_graphs(graphs, parts, &device);
    let psi = Tensor::<2>::random(
        [graphs * parts, 768],
        Distribution::Normal(0.0, 1.0),
        &device,
    );
    let seconds = time_steps(repeats, paper_mpnn(iterations).init(&device), |m| {
        stand_in_loss(m, &psi, &edges)
    });
    let pairs = graphs * parts * (parts - 1);
    let (case, shape) = if (graphs, parts) == (32, 4) {
        (
            format!("mpnn_train T={iterations}"),
            "32 graphs x 4 parts, psi 768, hidden 256, lang 384".to_string(),
        )
    } else {
        (
            format!("mpnn_train T={iterations} ({parts} parts)"),
            format!(
                "{graphs} graphs x {parts} parts, {pairs} pairs, psi 768, hidden 256, lang 384; {:.2} us/pair",
                seconds / pairs as f64 * 1e6
            ),
        )
    };
    BenchResult {
        case,
        device: choice.to_string(),
        shape,
        seconds,
        value: graphs as f64 / seconds,
        unit: "graphs/s".into(),
        peak_mib: None,
    }
}

/// mpnn_infer: one object of 4 parts through T = 3 rounds, no autodiff.
pub fn mpnn_infer(choice: DeviceChoice, repeats: Repeats) -> BenchResult {
    let device = choice.device();
    let edges = complete_graphs(1, 4, &device);
    let psi = Tensor::<2>::random([4, 768], Distribution::Normal(0.0, 1.0), &device);
    let model = paper_mpnn(3).init(&device);
    let seconds = time(repeats, Some(&device), || {
        let out = model.forward(psi.clone(), edges.clone());
        let _: Vec<f32> = out.chi.into_data().try_to_vec_as().unwrap_or_default();
    });
    BenchResult {
        case: "mpnn_infer T=3".into(),
        device: choice.to_string(),
        shape: "1 object x 4 parts, psi 768".into(),
        seconds,
        value: seconds * 1e3,
        unit: "ms/object".into(),
        peak_mib: None,
    }
}

/// Grouped clouds of synthetic cabinets for the tokenizer cases.
fn grouped_clouds(count: usize, config: &DvaeConfig) -> Vec<GroupedCloud> {
    let dir = std::env::temp_dir().join("artigraph-bench");
    let capture = CaptureConfig::new();
    (0..count)
        .filter_map(|i| {
            let object = generate(Category::StorageFurniture, i % 8, 7);
            object.write(&dir).ok()?;
            let model = SurfaceModel::load(&dir.join(&object.id)).ok()?;
            let mut rng = pose_rng(7, model.object.id(), i);
            let q = sample_state(&model.object, &mut rng);
            let cloud = model.capture(&q, &capture, &mut rng).ok()?;
            Some(GroupedCloud::new(
                cloud.points,
                cloud.labels,
                &config.grouping,
                config.neighbours(),
                i as u64,
            ))
        })
        .collect()
}

/// dvae_train: one optimiser step on 32 clouds of 1024 points at `config`'s sizes; `label` names the config in
/// the case ("dvae_train (paper)"), none for the default one.
pub fn dvae_train(
    choice: DeviceChoice,
    config: &DvaeConfig,
    label: Option<&str>,
    repeats: Repeats,
) -> BenchResult {
    let device = choice.device().autodiff();
    let clouds = grouped_clouds(32, config);
    let input = grouped_tensors(&clouds, &device);
    let seconds = time_steps(repeats, config.init(&device), |m| {
        m.loss(&input, &m.forward(&input, 1.0, false), 0.1, None)
            .total
    });
    BenchResult {
        case: match label {
            Some(label) => format!("dvae_train ({label})"),
            None => "dvae_train".into(),
        },
        device: choice.to_string(),
        shape: format!(
            "{} clouds x 1024 points, {} x {} groups, {} tokens of {}",
            clouds.len(),
            config.grouping.num_groups,
            config.grouping.group_size,
            config.num_tokens,
            config.token_dim
        ),
        seconds,
        value: clouds.len() as f64 / seconds,
        unit: "clouds/s".into(),
        peak_mib: None,
    }
}

/// data: generating a synthetic cabinet and capturing one labeled 1024-point cloud of it, on one thread.
pub fn data(repeats: Repeats) -> BenchResult {
    let dir = std::env::temp_dir().join("artigraph-bench-data");
    let capture = CaptureConfig::new();
    let mut index = 0usize;
    let seconds = time(repeats, None, || {
        let object = generate(Category::StorageFurniture, index, 11);
        index += 1;
        if object.write(&dir).is_ok()
            && let Ok(model) = SurfaceModel::load(&dir.join(&object.id))
        {
            let mut rng = pose_rng(11, model.object.id(), 0);
            let q = sample_state(&model.object, &mut rng);
            let _ = model.capture(&q, &capture, &mut rng);
        }
    });
    let _ = std::fs::remove_dir_all(&dir);
    BenchResult {
        case: "data".into(),
        device: "host".into(),
        shape: "generate + write + load + capture 1024 of 4096 points".into(),
        seconds,
        value: 1.0 / seconds,
        unit: "clouds/s".into(),
        peak_mib: None,
    }
}

/// decompose: end to end from a 1024-point labeled cloud of a 4-part cabinet (grouping, tokenizer, pooling,
/// message passing, decoding), with the default run's shapes or the paper's tokenizer (`paper`). Weights are
/// freshly initialised: the work is the same as a trained model's.
pub fn decompose(
    choice: DeviceChoice,
    paper: bool,
    repeats: Repeats,
) -> crate::Result<(BenchResult, StageTimes)> {
    let device = choice.device();
    let mut config = RunConfig::new();
    if paper {
        config.tokenizer.model = paper_dvae();
        config.gnn.model = config.gnn.model.clone().with_input_dim(768);
    }
    let names = NameTable::load(std::path::Path::new(&config.parts_data.name_table))?;
    let decomposer = Decomposer::with_initial_weights(config, names, &device);
    let cloud = four_part_cloud()?;
    let (seconds, mean) = time_decompose(&decomposer, &cloud, repeats)?;
    let which = if paper { "paper tokenizer" } else { "default" };
    Ok((
        BenchResult {
            case: format!("decompose ({which})"),
            device: choice.to_string(),
            shape: format!("1024 points, 4 parts; ms: {}", stage_ms(&mean)),
            seconds,
            value: seconds * 1e3,
            unit: "ms/object".into(),
            peak_mib: None,
        },
        mean,
    ))
}

/// The paper tokenizer's logits product alone, as `decompose` runs it on one cloud: Wᵀ [8192, 2304] · fᵀ
/// [2304, 64] (`OutputRows`), on the same device, so that the decomposition's time can be read against it.
pub fn logits_product(choice: DeviceChoice, repeats: Repeats) -> BenchResult {
    let device = choice.device();
    let config = paper_dvae();
    let (tokens, inputs) = (
        config.num_tokens,
        18 * config.dgcnn_width, // the DGCNN's concatenated levels
    );
    let groups = config.grouping.num_groups;
    let w_t = Tensor::<2>::random([tokens, inputs], Distribution::Default, &device);
    let f = Tensor::<2>::random([groups, inputs], Distribution::Default, &device);
    let seconds = time(repeats, Some(&device), || {
        let out = w_t.clone().matmul(f.clone().transpose()).transpose();
        let _ = out.into_data();
    });
    let gflop = 2.0 * (tokens * inputs * groups) as f64 / 1e9;
    BenchResult {
        case: "logits product (paper)".into(),
        device: choice.to_string(),
        shape: format!(
            "[{tokens}, {inputs}] · [{inputs}, {groups}], {gflop:.2} GFLOP ({:.0} GFLOP/s)",
            gflop / seconds.max(1e-12)
        ),
        seconds,
        value: seconds * 1e3,
        unit: "ms".into(),
        peak_mib: None,
    }
}

/// Seconds per decomposition of `cloud`, and the mean seconds of each stage.
fn time_decompose(
    decomposer: &Decomposer,
    cloud: &PartCloud,
    repeats: Repeats,
) -> crate::Result<(f64, StageTimes)> {
    let mut total = StageTimes::default();
    let mut runs = 0usize;
    let mut failure = None;
    let seconds = time(repeats, None, || match decomposer.decompose_timed(cloud) {
        Ok((_, t)) => {
            runs += 1;
            total.prepare += t.prepare;
            total.grouping += t.grouping;
            total.encode += t.encode;
            total.pooling += t.pooling;
            total.message_passing += t.message_passing;
            total.decode += t.decode;
        }
        Err(e) => failure = Some(e),
    });
    if let Some(e) = failure {
        return Err(e);
    }
    let n = runs.max(1) as f64;
    let mean = StageTimes {
        prepare: total.prepare / n,
        grouping: total.grouping / n,
        encode: total.encode / n,
        pooling: total.pooling / n,
        message_passing: total.message_passing / n,
        decode: total.decode / n,
    };
    Ok((seconds, mean))
}

fn stage_ms(t: &StageTimes) -> String {
    format!(
        "grouping {:.1}, encode {:.1}, pooling {:.1}, mpnn {:.1}, decode {:.1}, other {:.1}",
        t.grouping * 1e3,
        t.encode * 1e3,
        t.pooling * 1e3,
        t.message_passing * 1e3,
        t.decode * 1e3,
        t.prepare * 1e3
    )
}

/// The part counts of the scaling rows: real objects reach 116 parts (Keyboard).
pub const SCALING_PARTS: [usize; 4] = [4, 16, 64, 128];

/// decompose (N parts): the default run's shapes on a cloud of `parts` separated blobs of 64 points each, with the
/// complete candidate graph of N(N−1) ordered pairs, and the peak memory over the case.
pub fn decompose_parts(
    choice: DeviceChoice,
    parts: usize,
    repeats: Repeats,
) -> crate::Result<BenchResult> {
    crate::progress::reset_peak_memory();
    let device = choice.device();
    let config = RunConfig::new();
    let names = NameTable::load(std::path::Path::new(&config.parts_data.name_table))?;
    let decomposer = Decomposer::with_initial_weights(config, names, &device);
    let cloud = blob_cloud(parts, 64);
    let (seconds, mean) = time_decompose(&decomposer, &cloud, repeats)?;
    let peak_mib = crate::progress::peak_memory_bytes().map(|b| b as f64 / (1u64 << 20) as f64);
    Ok(BenchResult {
        case: format!("decompose ({parts} parts)"),
        device: choice.to_string(),
        shape: format!(
            "{} points, {} pairs; ms: {}; peak {}",
            cloud.points.len(),
            parts * (parts - 1),
            stage_ms(&mean),
            peak_mib.map_or("?".into(), |m| format!("{m:.0} MiB"))
        ),
        seconds,
        value: seconds * 1e3,
        unit: "ms/object".into(),
        peak_mib,
    })
}

/// `parts` blobs of `per_part` points on a grid 0.3 apart, each a jittered sphere shell of radius 0.08.
fn blob_cloud(parts: usize, per_part: usize) -> PartCloud {
    let mut cloud = PartCloud::default();
    let side = (parts as f64).cbrt().ceil() as usize;
    for k in 0..parts {
        let centre = [k % side, k / side % side, k / (side * side)].map(|c| c as f32 * 0.3);
        for i in 0..per_part {
            // A Fibonacci sphere: evenly spread, and the same on every run.
            let t = (i as f32 + 0.5) / per_part as f32;
            let (z, phi) = (1.0 - 2.0 * t, i as f32 * 2.399_963);
            let r = (1.0 - z * z).sqrt() * 0.08;
            let p = [r * phi.cos(), r * phi.sin(), z * 0.08];
            cloud.push(
                [centre[0] + p[0], centre[1] + p[1], centre[2] + p[2]],
                k as u32,
            );
        }
    }
    cloud
}

/// A captured cabinet with exactly four parts, in object units.
fn four_part_cloud() -> crate::Result<PartCloud> {
    let dir = std::env::temp_dir().join("artigraph-bench-decompose");
    for index in 0..200 {
        let object = generate(Category::StorageFurniture, index, 5);
        object.write(&dir)?;
        let model = SurfaceModel::load(&dir.join(&object.id))?;
        if model.parts.parts.len() != 4 {
            continue;
        }
        let mut rng = pose_rng(5, model.object.id(), 0);
        let q = sample_state(&model.object, &mut rng);
        let cloud = model.capture(&q, &CaptureConfig::new(), &mut rng)?;
        let mut out = PartCloud::default();
        for (p, &l) in cloud.points.iter().zip(&cloud.labels) {
            let s = cloud.scale as f32;
            let c = cloud.centre.map(|v| v as f32);
            out.push([p[0] * s + c[0], p[1] * s + c[1], p[2] * s + c[2]], l);
        }
        return Ok(out);
    }
    Err(crate::Error::Invalid {
        path: dir,
        problem: "no 4-part cabinet among the first 200 generated".into(),
    })
}

/// The cases, by name: `cases` selects some (all when empty).
pub const CASES: [&str; 6] = [
    "mpnn_train",
    "mpnn_infer",
    "dvae_train",
    "decompose",
    "decompose_parts",
    "data",
];

/// Every case named in `cases` (all when empty) on each of `devices`.
pub fn run_all(devices: &[DeviceChoice], quick: bool, cases: &[String]) -> Vec<BenchResult> {
    let repeats = Repeats::new(quick);
    let wanted = |case: &str| cases.is_empty() || cases.iter().any(|c| c == case);
    let dvae = if quick {
        DvaeConfig::new().with_num_tokens(16).with_token_dim(16)
    } else {
        DvaeConfig::new()
    };
    let mut results = Vec::new();
    for &choice in devices {
        if wanted("mpnn_train") {
            for t in [1, 3, 5] {
                results.push(mpnn_train(choice, t, repeats));
            }
            // A step at 64 parts takes a good part of a second.
            for parts in TRAIN_SCALING_PARTS {
                results.push(mpnn_train_parts(choice, parts, repeats.few()));
            }
        }
        if wanted("mpnn_infer") {
            results.push(mpnn_infer(choice, repeats));
        }
        if wanted("dvae_train") {
            results.push(dvae_train(choice, &dvae, None, repeats));
            // Seconds a step at Point-BERT's sizes: a few repetitions say enough.
            if !quick {
                let few = Repeats {
                    warmup: 1,
                    timed: 3,
                };
                results.push(dvae_train(choice, &paper_dvae(), Some("paper"), few));
            }
        }
        if wanted("decompose") {
            for paper in [false, true] {
                if quick && paper {
                    continue;
                }
                match decompose(choice, paper, repeats) {
                    Ok((result, _)) => results.push(result),
                    Err(e) => eprintln!("decompose: {e}"),
                }
            }
            if !quick {
                // Beside the paper-size decomposition, in the same run: issue 12 reads one against the other.
                let mut product = logits_product(choice, repeats);
                if let Some(whole) = results
                    .iter()
                    .rev()
                    .find(|r| r.case == "decompose (paper tokenizer)")
                {
                    let ratio = whole.seconds / product.seconds.max(1e-12);
                    product.shape = format!(
                        "{}; decompose (paper tokenizer) is {ratio:.2}× this",
                        product.shape
                    );
                }
                results.push(product);
            }
        }
        if wanted("decompose_parts") {
            // The 128-part row takes a good part of a second.
            let few = repeats.few();
            for parts in SCALING_PARTS {
                match decompose_parts(choice, parts, few) {
                    Ok(result) => results.push(result),
                    Err(e) => eprintln!("decompose ({parts} parts): {e}"),
                }
            }
        }
    }
    if wanted("data") {
        results.push(data(repeats));
    }
    results
}

/// The results as a Markdown table.
pub fn markdown(results: &[BenchResult]) -> String {
    let mut out = String::from("| case | device | shape | result |\n|---|---|---|---|\n");
    for r in results {
        out.push_str(&format!(
            "| {} | {} | {} | {:.1} {} |\n",
            r.case, r.device, r.shape, r.value, r.unit
        ));
    }
    out
}
