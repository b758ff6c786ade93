//! The A-SDF baseline: per-instance codes, test-time fitting, clamping to the limits, training on the Learner.

mod common;

use artigraph::device::DeviceChoice;
use artigraph::model::asdf::{Asdf, AsdfConfig, FitConfig, SdfBatch, fit_codes};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use rand::{RngExt, SeedableRng};

fn device() -> Device {
    DeviceChoice::Ndarray.device().autodiff()
}

fn code(model: &Asdf, i: usize) -> Vec<f32> {
    model.code(i).into_data().try_to_vec_as().unwrap()
}

/// A sphere of radius 0.3 whose centre slides along x with the one joint: centre (a − 0.5, 0, 0).
fn sliding_sphere(a: f64, n: usize, rng: &mut impl rand::Rng) -> (Vec<[f32; 3]>, Vec<f32>) {
    let points: Vec<[f32; 3]> = (0..n)
        .map(|_| std::array::from_fn(|_| rng.random_range(-1.0f32..1.0)))
        .collect();
    let sdf = points
        .iter()
        .map(|p| {
            let d = [p[0] - (a as f32 - 0.5), p[1], p[2]];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - 0.3
        })
        .collect();
    (points, sdf)
}

/// One pose's samples: points, signed distances, the joint state, the instance.
type PoseSamples = (Vec<[f32; 3]>, Vec<f32>, f64, usize);

fn batch(samples: &[PoseSamples], device: &Device) -> SdfBatch {
    let (mut xs, mut ds, mut arts, mut instances) = (vec![], vec![], vec![], vec![]);
    for (points, sdf, a, instance) in samples {
        xs.extend(points.iter().flatten().copied());
        ds.extend(sdf.iter().copied());
        arts.extend(std::iter::repeat_n(*a as f32, sdf.len()));
        instances.extend(std::iter::repeat_n(*instance, sdf.len()));
    }
    let n = ds.len();
    SdfBatch {
        points: Tensor::from_data(TensorData::new(xs, [n, 3]), device),
        sdf: Tensor::from_data(TensorData::new(ds, [n]), device),
        articulation: Tensor::from_data(TensorData::new(arts, [n, 1]), device),
        instances,
    }
}

/// The backend's generator is one per process: tests that initialise models from it take turns.
static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn a_step_moves_only_the_codes_of_the_instances_in_the_batch() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let d = device();
    let mut model = AsdfConfig::new()
        .with_num_instances(4)
        .with_num_joints(1)
        .with_hidden(16)
        .init(&d);
    let mut optim = AdamConfig::new().init();
    let mut rng = rand::rngs::StdRng::seed_from_u64(0);
    let before: Vec<Vec<f32>> = (0..4).map(|i| code(&model, i)).collect();
    let (p, s) = sliding_sphere(0.5, 64, &mut rng);
    let step = |model: Asdf, instances: &[usize], optim: &mut ModuleOptimizer| {
        let samples: Vec<_> = instances
            .iter()
            .map(|&i| (p.clone(), s.clone(), 0.5, i))
            .collect();
        let loss = model.loss(&batch(&samples, &d), 0.1, 1e-4);
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        optim.step(1e-2, model, grads)
    };
    model = step(model, &[1, 3], &mut optim);
    let after: Vec<Vec<f32>> = (0..4).map(|i| code(&model, i)).collect();
    assert_eq!(after[0], before[0]);
    assert_eq!(after[2], before[2]);
    assert_ne!(after[1], before[1]);
    assert_ne!(after[3], before[3]);
    // No momentum carries codes 1 and 3 on while the next batch holds only instance 0.
    model = step(model, &[0], &mut optim);
    assert_ne!(code(&model, 0), before[0]);
    assert_eq!(code(&model, 1), after[1]);
    assert_eq!(code(&model, 3), after[3]);
}

#[test]
fn test_time_fitting_recovers_a_planted_state_and_clamps_to_the_limits() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let d = device();
    let mut model = AsdfConfig::new()
        .with_num_instances(1)
        .with_num_joints(1)
        .with_hidden(64)
        .with_shape_dim(4)
        .init(&d);
    let mut optim = AdamConfig::new().init();
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let states = [0.0, 0.25, 0.5, 0.75, 1.0];
    let data: Vec<_> = states
        .iter()
        .map(|&a| {
            let (p, s) = sliding_sphere(a, 1000, &mut rng);
            (p, s, a, 0)
        })
        .collect();
    let b = batch(&data, &d);
    // δ = 1: tanh's range, so the clamp leaves every prediction a gradient on this coarse toy.
    for step in 0..200 {
        let lr = if step < 150 { 3e-3 } else { 3e-4 };
        let loss = model.loss(&b, 1.0, 1e-4);
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(lr, model, grads);
    }
    let (points, sdf) = sliding_sphere(0.85, 2000, &mut rng);
    let config = FitConfig::new()
        .with_iterations(100)
        .with_samples_per_step(1000)
        .with_delta(1.0);
    let mut steps = 0;
    let (_, a) = fit_codes(
        &model.decoder,
        &points,
        &sdf,
        &[(0.0, 1.0)],
        &config,
        &d,
        || steps += 1,
    )
    .unwrap();
    assert_eq!(steps, 200);
    assert!(
        (a[0] - 0.85).abs() < 0.08,
        "fitted {a:?}, planted 0.85, started at 0.5"
    );
    // The same pose with limits that exclude it: the answer is clamped to the nearer limit.
    let (_, a) = fit_codes(
        &model.decoder,
        &points,
        &sdf,
        &[(0.0, 0.3)],
        &config,
        &d,
        || {},
    )
    .unwrap();
    assert!(a[0] <= 0.3 && a[0] > 0.25, "{a:?}, started at 0.15");
    // Limits that do not match the decoder's joints are an error, not a panic.
    assert!(fit_codes(&model.decoder, &points, &sdf, &[], &config, &d, || {}).is_err());
}

#[test]
fn a_group_trains_on_the_learner_with_checkpoints_and_resumes() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    use artigraph::asset::synthetic::Category;
    use artigraph::sdf::SdfSamplesConfig;
    use artigraph::train::asdf::{AsdfDataset, AsdfTrainingConfig, train_asdf};
    use artigraph::train::learner::latest_checkpoint;
    let dir = tempfile::tempdir().unwrap();
    let models: Vec<_> = (0..2)
        .map(|i| common::synthetic_model(dir.path(), Category::Laptop, i, 4))
        .collect();
    let samples = SdfSamplesConfig::new()
        .with_near_surface(200)
        .with_uniform(50);
    let cache = dir.path().join("sdf");
    let train = AsdfDataset::build(&models, 2, 0, &samples, &cache, 0).unwrap();
    let valid = AsdfDataset::build(&models, 1, 2, &samples, &cache, 0).unwrap();
    assert_eq!(train.items.len(), 4);
    assert_eq!(train.num_joints(), 1);
    // Cached: six files, and a second build reads them back unchanged.
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 6);
    let again = AsdfDataset::build(&models, 2, 0, &samples, &cache, 0).unwrap();
    assert_eq!(again.items[3].samples, train.items[3].samples);
    // Every articulation code lies in [0, 1].
    assert!(
        train
            .items
            .iter()
            .all(|i| i.articulation.iter().all(|&a| (0.0..=1.0).contains(&a)))
    );

    let run = dir.path().join("asdf");
    let config = AsdfTrainingConfig::new()
        .with_model(AsdfConfig::new().with_hidden(16).with_shape_dim(4))
        .with_num_epochs(2)
        .with_batch_size(2)
        .with_samples_per_pose(64);
    let d = DeviceChoice::Ndarray.device();
    let model = train_asdf(&run, &train, &valid, 2, &config, &d, false).unwrap();
    assert_eq!(model.num_instances(), 2);
    assert_eq!(latest_checkpoint(&run), Some(2));
    assert!(run.join("asdf.bpk").is_file() && run.join("config.json").is_file());
    // A longer run resumes from epoch 2.
    let resumed = train_asdf(
        &run,
        &train,
        &valid,
        2,
        &config.clone().with_num_epochs(3),
        &d,
        true,
    )
    .unwrap();
    assert_eq!(latest_checkpoint(&run), Some(3));
    // At a constant learning rate, two epochs resumed to three are three epochs run at once, to the bit.
    let whole = train_asdf(
        &dir.path().join("whole"),
        &train,
        &valid,
        2,
        &config.with_num_epochs(3),
        &d,
        false,
    )
    .unwrap();
    assert!(common::weight_bits(&whole) == common::weight_bits(&resumed));
}

#[test]
fn a_group_whose_objects_differ_in_joint_count_is_an_error_naming_the_object() {
    use artigraph::asset::synthetic::Category;
    use artigraph::sdf::SdfSamplesConfig;
    use artigraph::train::asdf::AsdfDataset;
    let dir = tempfile::tempdir().unwrap();
    let models = vec![
        common::synthetic_model(dir.path(), Category::Laptop, 0, 4),
        common::synthetic_model(dir.path(), Category::StorageFurniture, 0, 4),
    ];
    let samples = SdfSamplesConfig::new()
        .with_near_surface(20)
        .with_uniform(5);
    let err = AsdfDataset::build(&models, 1, 0, &samples, &dir.path().join("sdf"), 0)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("storage_furniture") && err.contains("movable joints"),
        "{err}"
    );
}
