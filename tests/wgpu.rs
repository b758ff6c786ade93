//! The modules on a wgpu device, against ndarray: a few training steps of a tiny tokenizer and GNN, a whole tiny
//! run's Learner stages, and one decomposition.
//!
//! `cargo test --release --features wgpu --test wgpu`. Any Vulkan device serves; on a machine without a GPU,
//! Debian's `mesa-vulkan-drivers` (lavapipe) is one. wgpu runs the modules' composed tensor-op form
//! (`artigraph::ops::composed`), ndarray their fused host ops, so the two agree to rounding.
#![cfg(feature = "wgpu")]

mod common;

use artigraph::Decomposer;
use artigraph::device::{DeviceChoice, WgpuAdapter};
use artigraph::model::dvae::DiscreteVae;
use artigraph::model::loss::{LossTargets, LossWeights, decomposition_loss};
use artigraph::model::mpnn::Mpnn;
use artigraph::ops::adam_optimizer;
use artigraph::train::run::{
    ensure_data, ensure_gnn, ensure_part_embeddings, ensure_tokenizer, save_run_config,
};
use artigraph::train::tokens::{GroupedCloud, grouped_tensors};
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use rand::{RngExt, SeedableRng};

/// The tests seed ndarray's shared random stream before drawing initial weights, so they take turns.
static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn gpu() -> Device {
    let device = DeviceChoice::Wgpu(WgpuAdapter::Default).device();
    assert!(
        !artigraph::ops::host_ops(&device),
        "wgpu runs the composed ops"
    );
    device
}

fn cpu() -> Device {
    DeviceChoice::Ndarray.device()
}

/// Relative agreement of two loss curves, step by step.
fn assert_curves_agree(cpu: &[f32], gpu: &[f32], relative: f32) {
    assert_eq!(cpu.len(), gpu.len());
    for (step, (a, b)) in cpu.iter().zip(gpu).enumerate() {
        assert!(
            (a - b).abs() <= relative * a.abs().max(1e-6),
            "step {step}: ndarray {a} against wgpu {b} ({cpu:?} against {gpu:?})"
        );
    }
}

fn uniform(shape: [usize; 3], seed: u64) -> TensorData {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let values: Vec<f32> = (0..shape.iter().product())
        .map(|_| rng.random_range(1e-6f32..1.0))
        .collect();
    TensorData::new(values, shape)
}

/// Six Adam steps of a tiny tokenizer on the same clouds and the same Gumbel noise: the loss of every step,
/// from the same initial weights.
fn tokenizer_curve(model: &DiscreteVae, items: &[GroupedCloud], device: &Device) -> Vec<f32> {
    let device = device.clone().autodiff();
    let mut model = model.clone().fork(&device);
    let input = grouped_tensors(items, &device);
    let [batch, groups, _] = input.centres.dims();
    let mut optim = adam_optimizer(&AdamConfig::new());
    (0..6)
        .map(|step| {
            let noise =
                Tensor::<3>::from_data(uniform([batch, groups, model.num_tokens()], step), &device);
            let output = model.forward_with_noise(&input, noise, 0.8, step % 2 == 1);
            let loss = model.loss(&input, &output, 0.1, Some(0.05)).total;
            let value = loss.clone().into_scalar::<f32>();
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(3e-3, model.clone(), grads);
            value
        })
        .collect()
}

#[test]
fn tokenizer_steps_on_wgpu_follow_ndarray() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let config = common::tiny_tokenizer();
    let device = cpu().autodiff();
    device.seed(7);
    let model: DiscreteVae = config.init(&device);
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let items: Vec<GroupedCloud> = (0..4)
        .map(|i| {
            let points = (0..128)
                .map(|_| [0; 3].map(|_: i32| rng.random_range(-0.5f32..0.5)))
                .collect();
            GroupedCloud::new(
                points,
                vec![0; 128],
                &config.grouping,
                config.neighbours(),
                i,
            )
        })
        .collect();
    let on_cpu = tokenizer_curve(&model, &items, &device);
    let on_gpu = tokenizer_curve(&model, &items, &gpu());
    assert!(on_cpu[5] < on_cpu[0], "the loss falls: {on_cpu:?}");
    assert_curves_agree(&on_cpu, &on_gpu, 1e-3);
}

/// The loss of each of eight Adam steps of a tiny GNN on two graphs (3 and 2 parts, every ordered pair).
fn gnn_curve(model: &Mpnn, device: &Device) -> Vec<f32> {
    let d = device.clone().autodiff();
    let mut model = model.clone().fork(&d);
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let mut random = |shape: [usize; 2]| {
        let values: Vec<f32> = (0..shape[0] * shape[1])
            .map(|_| rng.random_range(-1.0f32..1.0))
            .collect();
        Tensor::<2>::from_data(TensorData::new(values, shape), &d)
    };
    let psi = random([5, 8]);
    let lang = random([5, 4]);
    let index: Vec<i64> = vec![0, 0, 1, 1, 2, 2, 3, 4, 1, 2, 0, 2, 0, 1, 4, 3];
    let edge_index = Tensor::<2, Int>::from_data(TensorData::new(index, [2, 8]), &d);
    let f1 = |v: [f32; 8]| Tensor::<1>::from_floats(v, &d);
    let targets = LossTargets {
        lang,
        conf: f1([1., 1., 0., 0., 0., 0., 1., 0.]),
        joint_type: Tensor::from_ints([0, 1, 0, 0, 0, 0, 1, 0], &d),
        type_mask: f1([1., 1., 0., 0., 0., 0., 1., 0.]),
        state: f1([0.3, 0.8, 0., 0., 0., 0., 0.1, 0.]),
        state_mask: f1([1., 1., 0., 0., 0., 0., 1., 0.]),
        joint_axis: None,
        names: None,
    };
    let weights = LossWeights::new();
    let mut optim = adam_optimizer(&AdamConfig::new());
    (0..8)
        .map(|_| {
            let out = model.forward(psi.clone(), edge_index.clone());
            let loss =
                decomposition_loss(out.lang, out.chi, out.joint_axis, &targets, &weights).total;
            let value = loss.clone().into_scalar::<f32>();
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(1e-2, model.clone(), grads);
            value
        })
        .collect()
}

#[test]
fn gnn_steps_on_wgpu_follow_ndarray() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let device = cpu().autodiff();
    device.seed(3);
    let model = common::tiny_mpnn()
        .with_iterations(2)
        .with_geometry_dim(0)
        .with_pair_geometry_dim(0)
        .with_lang_dim(4)
        .init(&device);
    let on_cpu = gnn_curve(&model, &device);
    let on_gpu = gnn_curve(&model, &gpu());
    assert!(on_cpu[7] < on_cpu[0], "the loss falls: {on_cpu:?}");
    assert_curves_agree(&on_cpu, &on_gpu, 1e-3);
}

/// A whole tiny run trained on wgpu through the Learner stages `train` runs, then one unseen cloud decomposed by
/// it on wgpu and on ndarray: the same parts, names and joints, states within rounding.
#[test]
fn a_run_trained_on_wgpu_decomposes_alike_on_wgpu_and_ndarray() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let config = common::tiny_run_config(dir.path());
    let gpu = gpu();
    save_run_config(&config).unwrap();
    ensure_data(&config.tokenizer_data, &config.generate).unwrap();
    let (tokenizer, _) = ensure_tokenizer(&config, &gpu, false).unwrap();
    let parts = ensure_part_embeddings(&config, &tokenizer, &gpu).unwrap();
    let metrics = ensure_gnn(&config, &parts, &gpu, false).unwrap();
    assert!(metrics.lang_acc.is_finite(), "{metrics:?}");

    let cloud = common::unseen_cabinet_cloud(dir.path(), 300, |l| l);
    let read = |device: &Device| {
        Decomposer::load(config.run_dir(), device)
            .unwrap()
            .decompose(&cloud)
            .unwrap()
    };
    let (on_gpu, on_cpu) = (read(&gpu), read(&cpu()));
    let names =
        |d: &artigraph::Decomposition| d.parts.iter().map(|p| p.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&on_gpu), names(&on_cpu));
    assert_eq!(on_gpu.root, on_cpu.root);
    assert_eq!(on_gpu.joints.len(), on_cpu.joints.len());
    for (g, c) in on_gpu.joints.iter().zip(&on_cpu.joints) {
        assert_eq!(
            (g.parent, g.child, g.joint_type),
            (c.parent, c.child, c.joint_type)
        );
        assert!((g.state - c.state).abs() < 1e-3, "{g:?} against {c:?}");
        assert!(
            (g.confidence - c.confidence).abs() < 1e-3,
            "{g:?} against {c:?}"
        );
    }
}

/// `train --devices wgpu:…,wgpu:…`: a tiny run's GNN on two wgpu devices (the same adapter twice) follows the
/// same GNN on two ndarray devices, which split each epoch alike.
#[test]
fn the_gnn_trains_on_two_wgpu_devices_as_on_two_ndarray_ones() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let config = common::tiny_run_config(dir.path());
    let parts = common::part_data_of(&config);
    // Both initialised on ndarray; the Learner moves each to its first device.
    let train = |device: DeviceChoice, name: &str| {
        common::gnn_trained_on(&config, &parts, Some(vec![device, device]), name)
    };
    let (on_cpu, w_cpu) = train(DeviceChoice::Ndarray, "ndarray x2");
    let (on_gpu, w_gpu) = train(DeviceChoice::Wgpu(WgpuAdapter::Default), "wgpu x2");
    assert_eq!(w_cpu.len(), w_gpu.len());
    assert_ne!(
        w_cpu, w_gpu,
        "wgpu's composed ops round otherwise than ndarray's fused ones"
    );
    for (a, b) in w_cpu.iter().zip(&w_gpu) {
        assert!((a - b).abs() <= 1e-3 * (1.0 + a.abs()), "{a} against {b}");
    }
    assert!(
        (on_cpu.conf_acc - on_gpu.conf_acc).abs() < 1e-6,
        "{on_cpu:?} against {on_gpu:?}"
    );
}
