//! The tokenizer's pieces: grouping, kNN, Chamfer distance, chamfer pooling, training and checkpoints.

mod common;

use std::collections::BTreeSet;

use artigraph::cloud::{Grouping, GroupingConfig, farthest_point_sampling, knn};
use artigraph::device::DeviceChoice;
use artigraph::model::chamfer::{chamfer_l1, chamfer_l2};
use artigraph::model::dvae::{DiscreteVae, DvaeConfig, GroupedClouds};
use artigraph::model::pooling::PoolingConfig;
use artigraph::train::dvae::load_tokenizer;
use artigraph::train::embeddings::{cloud_tensor, labels_tensor, members_tensor};
use artigraph::train::tokens::{GroupedCloud, grouped_tensors};
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use rand::{RngExt, SeedableRng};

fn cloud(n: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            [
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ]
        })
        .collect()
}

fn tiny() -> DvaeConfig {
    DvaeConfig::new()
        .with_grouping(GroupingConfig::new().with_num_groups(8).with_group_size(8))
        .with_encoder_hidden([16, 16, 32])
        .with_encoder_dim(16)
        .with_num_tokens(16)
        .with_token_dim(8)
        .with_dgcnn_width(8)
        .with_decoder_dim(16)
        .with_decoder_mlp_hidden(32)
        .with_decoder_fold_hidden(16)
        // These test clouds fill a cube of side 2 with groups of 8 points, ten times the spread of a real
        // cloud's groups, so they need no rescaling.
        .with_point_scale(1.0)
}

fn device() -> Device {
    DeviceChoice::Ndarray.device()
}

#[test]
fn grouping_picks_distinct_centres_and_a_seeded_first_one() {
    let points = cloud(300, 1);
    let config = GroupingConfig::new()
        .with_num_groups(32)
        .with_group_size(16);
    let a = Grouping::new(&points, &config, 17);
    assert_eq!(a.centres[0], points[17], "FPS starts where it is told");
    assert_eq!(a, Grouping::new(&points, &config, 17));
    let distinct: BTreeSet<[u32; 3]> = a.centres.iter().map(|c| c.map(f32::to_bits)).collect();
    assert_eq!(distinct.len(), 32);
    // Seeded starts differ between seeds but not between runs.
    let g1 = GroupedCloud::new(points.clone(), vec![0; 300], &config, 4, 5);
    let g2 = GroupedCloud::new(points.clone(), vec![0; 300], &config, 4, 5);
    assert_eq!(g1.grouping.centres[0], g2.grouping.centres[0]);
    // Each group holds its centre first, recentred to the origin.
    assert!(g1.neighbourhoods[..3].iter().all(|&v| v == 0.0));
}

#[test]
fn fps_matches_the_plain_loop_ties_included() {
    // A 6 × 6 × 6 grid less a few points: many distances tie, and the first of equals must win.
    let mut grid: Vec<[f32; 3]> = (0..216)
        .map(|i| [(i % 6) as f32, (i / 6 % 6) as f32, (i / 36) as f32])
        .collect();
    grid.truncate(203);
    for points in [grid, cloud(301, 4)] {
        let reference = {
            let mut dist = vec![f32::INFINITY; points.len()];
            let mut picked = vec![5];
            while picked.len() < 40 {
                let c = points[*picked.last().unwrap()];
                let (mut far, mut far_d) = (0, f32::NEG_INFINITY);
                for (k, p) in points.iter().enumerate() {
                    let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2);
                    dist[k] = dist[k].min(d2);
                    if dist[k] > far_d {
                        (far, far_d) = (k, dist[k]);
                    }
                }
                picked.push(far);
            }
            picked
        };
        assert_eq!(farthest_point_sampling(&points, 40, &[5]), reference);
    }
}

#[test]
fn knn_matches_brute_force() {
    let points = cloud(200, 2);
    let queries = cloud(20, 3);
    // Every point twice, so that each distance ties and the lower index must come first; and k above the count.
    let twice: Vec<[f32; 3]> = points.iter().chain(&points).copied().collect();
    for (points, k) in [(&points, 7), (&twice, 9), (&points, 250), (&points, 1)] {
        let got = knn(&queries, points, k);
        let k = k.min(points.len());
        assert_eq!(got.len(), queries.len() * k);
        for (q, query) in queries.iter().enumerate() {
            let mut all: Vec<(f32, u32)> = points
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    (
                        (0..3).map(|d| (p[d] - query[d]).powi(2)).sum::<f32>(),
                        i as u32,
                    )
                })
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let expected: Vec<u32> = all[..k].iter().map(|&(_, i)| i).collect();
            assert_eq!(&got[q * k..(q + 1) * k], expected.as_slice());
        }
    }
}

fn tensor(points: &[[f32; 3]]) -> Tensor<3> {
    let flat: Vec<f32> = points.iter().flatten().copied().collect();
    Tensor::from_data(TensorData::new(flat, [1, points.len(), 3]), &device())
}

#[test]
fn chamfer_is_symmetric_zero_on_identical_sets_and_positive_otherwise() {
    let (a, b) = (cloud(50, 4), cloud(70, 5));
    for f in [chamfer_l1, chamfer_l2] {
        let ab = f(tensor(&a), tensor(&b)).into_scalar::<f32>();
        let ba = f(tensor(&b), tensor(&a)).into_scalar::<f32>();
        assert!((ab - ba).abs() < 1e-6 && ab > 0.0);
        assert!(f(tensor(&a), tensor(&a)).into_scalar::<f32>().abs() < 1e-5);
    }
    // One point against a known pair: nearest distances 1 and (1, 3) → L1 = (1 + 2) / 2.
    let l1 = chamfer_l1(
        tensor(&[[0.0, 0.0, 0.0]]),
        tensor(&[[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]]),
    )
    .into_scalar::<f32>();
    assert!((l1 - 1.5).abs() < 1e-5, "{l1}");
}

/// A labeled cloud in three well-separated blobs, with its groups.
fn blobs(order: [u32; 3]) -> (Vec<[f32; 3]>, Vec<u32>, GroupedCloud) {
    let mut points = Vec::new();
    let mut labels = Vec::new();
    // Three parts in the unit sphere, as a normalised cloud has them.
    for (k, offset) in [[-0.6f32, 0.0, 0.0], [0.0, 0.6, 0.0], [0.6, 0.0, 0.0]]
        .iter()
        .enumerate()
    {
        for p in cloud(40, 10 + k as u64) {
            points.push([
                p[0] * 0.1 + offset[0],
                p[1] * 0.1 + offset[1],
                p[2] * 0.1 + offset[2],
            ]);
            labels.push(order[k]);
        }
    }
    let config = GroupingConfig::new().with_num_groups(12).with_group_size(8);
    let grouped = GroupedCloud::new(points.clone(), labels.clone(), &config, 4, 0);
    (points, labels, grouped)
}

#[test]
fn pooling_weights_sum_to_one_and_are_nearly_one_hot() {
    let (points, labels, grouped) = blobs([0, 1, 2]);
    let pooling = PoolingConfig::new().init();
    let d = device();
    let cd = pooling.chamfer_matrix(
        cloud_tensor(&points, &d),
        labels_tensor(&labels, &d),
        members_tensor(&grouped, &d),
        grouped.grouping.group_size,
        3,
    );
    // Against brute force: the Chamfer-L2 of each group's points and each part's points.
    let cd_host: Vec<f32> = cd.clone().into_data().try_to_vec_as().unwrap();
    // The host kernel the pipeline uses gives the same matrix.
    let kernel = artigraph::cloud::group_part_chamfer(
        &points,
        &labels,
        &grouped.grouping.members,
        grouped.grouping.group_size,
        3,
    );
    assert_eq!(kernel.len(), cd_host.len());
    for (a, b) in kernel.iter().zip(&cd_host) {
        assert!((a - b).abs() < 1e-5, "host {a} vs tensor {b}");
    }
    let m = grouped.grouping.group_size;
    let sq = |a: [f32; 3], b: [f32; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f32>();
    let nearest =
        |p: [f32; 3], set: &[[f32; 3]]| set.iter().map(|&q| sq(p, q)).fold(f32::MAX, f32::min);
    for (j, group) in grouped.grouping.members.chunks(m).enumerate() {
        let group: Vec<[f32; 3]> = group.iter().map(|&i| points[i as usize]).collect();
        for k in 0..3u32 {
            let part: Vec<[f32; 3]> = (0..points.len())
                .filter(|&i| labels[i] == k)
                .map(|i| points[i])
                .collect();
            let g2p = group.iter().map(|&p| nearest(p, &part)).sum::<f32>() / group.len() as f32;
            let p2g = part.iter().map(|&p| nearest(p, &group)).sum::<f32>() / part.len() as f32;
            let got = cd_host[j * 3 + k as usize];
            assert!(
                (got - (g2p + p2g)).abs() < 1e-5,
                "group {j} part {k}: {got} vs {}",
                g2p + p2g
            );
        }
    }
    let weights = pooling.weights(cd.clone());
    let sums: Vec<f32> = weights
        .clone()
        .sum_dim(0)
        .into_data()
        .try_to_vec_as()
        .unwrap();
    assert!(sums.iter().all(|s| (s - 1.0).abs() < 1e-5), "{sums:?}");
    // 1 / CD is large, so each part's weight sits on its single closest group.
    let max: Vec<f32> = weights
        .clone()
        .max_dim(0)
        .into_data()
        .try_to_vec_as()
        .unwrap();
    assert!(max.iter().all(|&m| m > 0.99), "{max:?}");
    // A gentler temperature spreads the weights.
    let soft = PoolingConfig::new()
        .with_temperature(1e3)
        .init()
        .weights(cd);
    let soft_max: Vec<f32> = soft.max_dim(0).into_data().try_to_vec_as().unwrap();
    assert!(soft_max.iter().all(|&m| m < 0.99), "{soft_max:?}");
}

#[test]
fn pooling_is_equivariant_to_relabelling() {
    let d = device();
    let phi = Tensor::<2>::random([12, 5], burn::tensor::Distribution::Normal(0.0, 1.0), &d);
    let pooled = |order: [u32; 3]| {
        let (points, labels, grouped) = blobs(order);
        let (_, psi) = PoolingConfig::new().init().forward(
            cloud_tensor(&points, &d),
            labels_tensor(&labels, &d),
            members_tensor(&grouped, &d),
            grouped.grouping.group_size,
            3,
            phi.clone(),
        );
        psi.into_data().try_to_vec_as::<f32>().unwrap()
    };
    let pooled_host = |order: [u32; 3]| {
        let (points, labels, grouped) = blobs(order);
        let (_, psi) = PoolingConfig::new().init().forward_host(
            &points,
            &labels,
            &grouped.grouping,
            3,
            phi.clone(),
        );
        psi.into_data().try_to_vec_as::<f32>().unwrap()
    };
    let row = |v: &[f32], r: usize| v[r * 5..(r + 1) * 5].to_vec();
    for pooled in [&pooled as &dyn Fn([u32; 3]) -> Vec<f32>, &pooled_host] {
        let a = pooled([0, 1, 2]);
        let b = pooled([2, 0, 1]); // blob 0 is now label 2, blob 1 label 0, blob 2 label 1
        assert_eq!(row(&a, 0), row(&b, 2));
        assert_eq!(row(&a, 1), row(&b, 0));
        assert_eq!(row(&a, 2), row(&b, 1));
    }
}

fn tiny_batch(config: &DvaeConfig, n: usize) -> Vec<GroupedCloud> {
    (0..n)
        .map(|i| {
            GroupedCloud::new(
                cloud(64, 20 + i as u64),
                vec![0; 64],
                &config.grouping,
                config.neighbours(),
                i as u64,
            )
        })
        .collect()
}

#[test]
fn a_few_optimiser_steps_lower_the_reconstruction_loss() {
    for offsets in [false, true] {
        lower_the_reconstruction_loss(tiny().with_decoder_centre_offsets(Some(offsets)));
    }
}

fn lower_the_reconstruction_loss(config: DvaeConfig) {
    let device = device().autodiff();
    device.seed(7);
    let items = tiny_batch(&config, 4);
    let input = grouped_tensors(&items, &device);
    let mut model: DiscreteVae = config.init(&device);
    let mut optim = AdamConfig::new().init();
    let recon = |model: &DiscreteVae| {
        let out = model.reconstruct(&input);
        model
            .loss(&input, &out, 0.0, None)
            .cd_l1_fine
            .into_scalar::<f32>()
    };
    let before = recon(&model);
    for _ in 0..40 {
        let out = model.forward(&input, 1.0, false);
        let loss = model.loss(&input, &out, 0.0, None).total;
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(3e-3, model, grads);
    }
    let after = recon(&model);
    assert!(
        after < 0.8 * before,
        "Chamfer-L1 {before} -> {after} (centre offsets {})",
        config.centre_offsets()
    );
}

#[test]
fn the_decoder_sees_the_centres_layout_only_with_centre_offsets() {
    let d = device();
    let items = tiny_batch(&tiny(), 2);
    let input = grouped_tensors(&items, &d);
    // The same groups and graph, the centres moved: all shifted by one vector, or spread twice as far apart.
    let moved = |f: &dyn Fn(Tensor<3>) -> Tensor<3>| GroupedClouds {
        centres: f(input.centres.clone()),
        ..input.clone()
    };
    let shifted = moved(&|c| c + 0.3);
    let spread = moved(&|c| c * 2.0);
    let fine = |model: &DiscreteVae, input: &GroupedClouds| model.reconstruct(input).fine;
    let close = |a: Tensor<3>, b: Tensor<3>| (a - b).abs().max().into_scalar::<f32>() < 1e-5;
    // Point-BERT's decoder uses the centres only through the graph: neither move reaches it. A config written
    // before the option reads as that form.
    let json = serde_json::to_string(&tiny()).unwrap();
    let field = ",\"decoder_centre_offsets\":true";
    assert!(json.contains(field), "{json}");
    let plain: DvaeConfig = serde_json::from_str(&json.replace(field, "")).unwrap();
    assert_eq!(plain.decoder_centre_offsets, None);
    assert!(!plain.centre_offsets() && tiny().centre_offsets());
    let model = plain.init(&d);
    assert!(close(fine(&model, &input), fine(&model, &shifted)));
    assert!(close(fine(&model, &input), fine(&model, &spread)));
    // With the offsets it sees the layout but not where the cloud sits.
    let model = tiny().init(&d);
    assert!(close(fine(&model, &input), fine(&model, &shifted)));
    assert!(!close(fine(&model, &input), fine(&model, &spread)));
    // The tokens, and so φ, come from the encoder alone either way.
    let (phi, _) = model.encode(&input);
    assert_eq!(phi.into_data(), model.encode(&spread).0.into_data());
}

#[test]
fn the_entropy_term_is_each_groups_token_entropy_and_adds_only_when_weighted() {
    let config = tiny();
    let d = device();
    let model: DiscreteVae = config.init(&d);
    let input = grouped_tensors(&tiny_batch(&config, 2), &d);
    let mut out = model.reconstruct(&input);
    let [b, g, n] = out.logits.dims();
    let scalar = |t: Tensor<1>| t.into_scalar::<f64>();
    // Flat logits: every group's distribution is uniform, entropy ln N.
    out.logits = Tensor::zeros([b, g, n], &d);
    let flat = model.loss(&input, &out, 0.1, None);
    assert!((scalar(flat.entropy.clone()) - (n as f64).ln()).abs() < 1e-4);
    // Without a weight the total is Point-BERT's; with one, that plus weight times the entropy.
    let weighted = model.loss(&input, &out, 0.1, Some(0.5));
    let expected = scalar(flat.total) + 0.5 * scalar(flat.entropy);
    assert!((scalar(weighted.total) - expected).abs() < 1e-5);
    // One token far ahead in every group: entropy near 0.
    let peaked = Tensor::<3>::zeros([b, g, n], &d)
        .slice_assign([0..b, 0..g, 0..1], Tensor::full([b, g, 1], 50.0, &d));
    out.logits = peaked;
    assert!(scalar(model.loss(&input, &out, 0.1, None).entropy) < 1e-6);
}

#[test]
fn save_then_load_gives_bit_identical_encodings_and_a_wrong_config_is_refused() {
    let config = tiny();
    let d = device();
    let model = config.init(&d);
    let items = tiny_batch(&config, 3);
    let input = grouped_tensors(&items, &d);
    let (phi, tokens) = model.encode(&input);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tokenizer.bpk");
    model.clone().save_file(&path).unwrap();
    let loaded = load_tokenizer(&path, &config, &d).unwrap();
    let (phi2, tokens2) = loaded.encode(&input);
    assert_eq!(phi.into_data(), phi2.into_data());
    assert_eq!(tokens.into_data(), tokens2.into_data());
    let err = load_tokenizer(&path, &config.clone().with_token_dim(12), &d).unwrap_err();
    assert!(err.to_string().contains("tokenizer.bpk"), "{err}");
}

#[test]
fn pretraining_writes_its_run_folder_and_resumes_from_the_last_epoch() {
    use artigraph::train::dvae::{TokenizerTrainingConfig, pretrain_tokenizer};
    use artigraph::train::learner::latest_checkpoint;
    use artigraph::train::tokens::GroupedDataset;
    let model = tiny();
    let train = GroupedDataset {
        items: tiny_batch(&model, 8),
    };
    let valid = GroupedDataset {
        items: tiny_batch(&model, 2),
    };
    let dir = tempfile::tempdir().unwrap();
    let config = TokenizerTrainingConfig::new()
        .with_model(model)
        .with_num_epochs(1)
        .with_batch_size(4);
    let d = device();
    let (_, report) = pretrain_tokenizer(dir.path(), &train, &valid, &config, &d, false).unwrap();
    for file in ["config.json", "tokenizer.bpk", "metrics.json"] {
        assert!(dir.path().join(file).exists(), "{file}");
    }
    assert_eq!(latest_checkpoint(dir.path()), Some(1));
    assert!(report.cd_l1 > 0.0 && report.cd_l1_centroid > 0.0 && report.tokens_used >= 1);
    assert!(report.cd_l1_coarse.is_some_and(|c| c > 0.0));
    // As if killed after epoch 1 of 2: resuming trains epoch 2 only.
    let config = config.with_num_epochs(2);
    pretrain_tokenizer(dir.path(), &train, &valid, &config, &d, true).unwrap();
    assert_eq!(latest_checkpoint(dir.path()), Some(2));
}

#[test]
fn the_embedding_cache_is_reused_and_invalidated_by_the_tokenizer_or_the_data() {
    use artigraph::model::pooling::PoolingConfig;
    use artigraph::train::embeddings::{PartEmbeddings, cache_key, data_fingerprint};
    let dir = tempfile::tempdir().unwrap();
    let data_root = dir.path().join("data");
    artigraph::asset::synthetic::write_dataset(
        &data_root,
        &[artigraph::asset::synthetic::Category::Laptop],
        2,
        0,
    )
    .unwrap();
    let data = artigraph::graph::DatasetConfig::new().with_root(data_root.display().to_string());
    let tokenizer = dir.path().join("tokenizer.bpk");
    std::fs::write(&tokenizer, b"weights v1").unwrap();
    let pooling = PoolingConfig::new().init();
    let key = cache_key(&tokenizer, &data, &pooling).unwrap();

    let cache = PartEmbeddings {
        key: key.clone(),
        dim: 2,
        node_ptr: vec![0, 2, 3],
        data: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
    };
    let path = dir.path().join("train.f32");
    cache.save(&path).unwrap();
    assert_eq!(
        PartEmbeddings::load(&path, &key).unwrap(),
        Some(cache.clone())
    );
    assert_eq!(cache.sample(1), &[5.0, 6.0]);

    // Another tokenizer, another data config, or a changed data file: another key, so the cache is stale.
    std::fs::write(&tokenizer, b"weights v2").unwrap();
    let retrained = cache_key(&tokenizer, &data, &pooling).unwrap();
    assert_ne!(retrained, key);
    assert_eq!(PartEmbeddings::load(&path, &retrained).unwrap(), None);
    let more_poses = cache_key(
        &tokenizer,
        &data.clone().with_poses_per_instance(11),
        &pooling,
    )
    .unwrap();
    assert_ne!(more_poses, retrained);
    let before = data_fingerprint(&data_root).unwrap();
    let semantics = artigraph::asset::object_dirs(&data_root).unwrap()[0].join("semantics.txt");
    let text = std::fs::read_to_string(&semantics).unwrap();
    std::fs::write(&semantics, format!("{text}\n")).unwrap();
    assert_ne!(data_fingerprint(&data_root).unwrap(), before);
}

#[test]
fn encoding_a_cloud_gives_centres_groups_and_codebook_vectors() {
    use artigraph::train::embeddings::encode_cloud;
    let config = tiny();
    let d = device();
    let model = config.init(&d);
    let points = cloud(64, 9);
    let encoded = encode_cloud(&model, &config, &points, 3, &d);
    assert_eq!(encoded.centres.len(), 8);
    assert_eq!(encoded.groups.len(), 8 * 8);
    assert_eq!(encoded.phi.len(), 8 * 8);
    assert!(encoded.tokens.iter().all(|&t| (0..16).contains(&t)));
    assert_eq!(
        encoded,
        encode_cloud(&model, &config, &points, 3, &d),
        "frozen encoding is deterministic"
    );
}

/// A run's tokenizer is reused only with the model it was trained with: a changed size is named with its remedy
/// instead of failing as a shape mismatch, and a missing `decoder_centre_offsets` reads as the false it was.
#[test]
fn a_reused_tokenizer_trained_with_another_model_is_named() {
    use artigraph::train::run::{ensure_data, ensure_tokenizer, save_run_config};
    let dir = tempfile::tempdir().unwrap();
    let mut config = common::tiny_run_config(dir.path());
    config.tokenizer.model.decoder_centre_offsets = Some(false);
    let d = device();
    save_run_config(&config).unwrap();
    ensure_data(&config.tokenizer_data, &config.generate).unwrap();
    ensure_tokenizer(&config, &d, false).unwrap();
    config.tokenizer.model.decoder_centre_offsets = None;
    ensure_tokenizer(&config, &d, false).unwrap();
    config.tokenizer.model.dgcnn_k = 2;
    let err = ensure_tokenizer(&config, &d, false)
        .map(|_| ())
        .expect_err("a tokenizer of k = 16 read as k = 2")
        .to_string();
    assert!(
        err.contains("tokenizer/config.json")
            && err.contains("dgcnn_k 16 (this config: 2)")
            && err.contains("remove"),
        "{err}"
    );
}
