//! GINEConv, the edge update network and the four-term loss on tiny hand-made tensors.

use artigraph::device::DeviceChoice;
use artigraph::model::edge_update::EdgeUpdateConfig;
use artigraph::model::gine::GineConvConfig;
use artigraph::model::loss::{
    AxisTargets, LossTargets, LossWeights, NameTargets, decomposition_loss,
};
use burn::prelude::*;

/// The backend's RNG is one per process, so tests that draw weights or tensors from it take turns.
static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn device() -> Device {
    DeviceChoice::Ndarray.device()
}

fn t1(v: &[f32]) -> Tensor<1> {
    Tensor::from_data(TensorData::new(v.to_vec(), [v.len()]), &device())
}

fn t2(v: &[f32], cols: usize) -> Tensor<2> {
    Tensor::from_data(
        TensorData::new(v.to_vec(), [v.len() / cols, cols]),
        &device(),
    )
}

fn ints(v: &[i64]) -> Tensor<1, Int> {
    Tensor::from_data(TensorData::new(v.to_vec(), [v.len()]), &device())
}

fn scalar(t: Tensor<1>) -> f32 {
    t.into_scalar::<f32>()
}

/// Two nodes, two candidate pairs: pair 0 is a revolute joint with a finite range, pair 1 is unconnected.
fn targets() -> LossTargets {
    LossTargets {
        lang: t2(&[0.0, 0.0, 0.0, 0.0], 2),
        conf: t1(&[1.0, 0.0]),
        joint_type: ints(&[1, 0]),
        type_mask: t1(&[1.0, 0.0]),
        state: t1(&[0.5, 0.0]),
        state_mask: t1(&[1.0, 0.0]),
        joint_axis: None,
        names: None,
    }
}

fn chi(masked_row: [f32; 5]) -> Tensor<2> {
    let mut v = vec![0.0, 0.0, 0.0, 0.2, 0.7];
    v.extend(masked_row);
    t2(&v, 5)
}

#[test]
fn each_loss_term_matches_a_hand_computed_value() {
    let lang = t2(&[0.0, 0.0, 3.0, 4.0], 2);
    let loss = decomposition_loss(
        lang,
        chi([3f32.ln(), 0.0, 0.0, 0.0, 0.0]),
        None,
        &targets(),
        &LossWeights::new(),
    );
    // L_lang: distances 0 and 5, mean 2.5.
    assert!((scalar(loss.lang.clone()) - 2.5).abs() < 1e-5);
    // L_conf: −log σ(0) = ln 2 and −log(1 − σ(ln 3)) = ln 4, mean ln 2 · 1.5.
    let conf = (2f32.ln() + 4f32.ln()) / 2.0;
    assert!((scalar(loss.conf.clone()) - conf).abs() < 1e-5);
    // L_type: pair 0 only, uniform logits against class 1: ln 2.
    assert!((scalar(loss.joint_type.clone()) - 2f32.ln()).abs() < 1e-5);
    // L_state: pair 0 only, the revolute state 0.7 against 0.5: 0.04.
    assert!((scalar(loss.state.clone()) - 0.04).abs() < 1e-5);
    let total = 2.5 + conf + 2f32.ln() + 0.04;
    assert!((scalar(loss.total) - total).abs() < 1e-4);
}

#[test]
fn masked_pairs_contribute_nothing_and_empty_masks_give_zero() {
    let lang = t2(&[0.0, 0.0, 3.0, 4.0], 2);
    let a = decomposition_loss(
        lang.clone(),
        chi([0.0, 0.0, 0.0, 0.0, 0.0]),
        None,
        &targets(),
        &LossWeights::new(),
    );
    let b = decomposition_loss(
        lang.clone(),
        chi([0.0, 9.0, -9.0, 0.9, 0.1]),
        None,
        &targets(),
        &LossWeights::new(),
    );
    assert_eq!(scalar(a.joint_type), scalar(b.joint_type));
    assert_eq!(scalar(a.state), scalar(b.state));

    let mut none = targets();
    none.type_mask = t1(&[0.0, 0.0]);
    none.state_mask = t1(&[0.0, 0.0]);
    let c = decomposition_loss(lang, chi([0.0; 5]), None, &none, &LossWeights::new());
    assert_eq!(scalar(c.joint_type), 0.0);
    assert_eq!(scalar(c.state), 0.0);
    assert!(scalar(c.total).is_finite());
}

#[test]
fn the_weights_scale_their_terms() {
    let lang = t2(&[0.0, 0.0, 3.0, 4.0], 2);
    let weights = LossWeights::new()
        .with_lang(0.0)
        .with_conf(0.0)
        .with_joint_type(0.0)
        .with_state(2.0);
    let loss = decomposition_loss(lang, chi([0.0; 5]), None, &targets(), &weights);
    assert!((scalar(loss.total) - 0.08).abs() < 1e-5);
}

/// Pair 0's axis head row: the axis flipped and doubled, the pivot 1 off the z axis line and slid along it,
/// the span 2 against 1.5. Pair 1's row is masked out.
fn axis_case() -> (Tensor<2>, LossTargets) {
    let mut targets = targets();
    targets.joint_axis = Some(AxisTargets {
        axis: t2(&[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], 3),
        pivot: t2(&[0.0; 6], 3),
        pivot_mask: t1(&[1.0, 0.0]),
        span: t1(&[1.5, 0.0]),
    });
    let output = t2(
        &[
            0.0, 0.0, -2.0, 1.0, 0.0, 5.0, 2.0, 1.0, 1.0, 1.0, 9.0, 9.0, 9.0, 9.0,
        ],
        7,
    );
    (output, targets)
}

#[test]
fn the_axis_terms_are_sign_agnostic_and_measure_distance_to_the_line() {
    let lang = t2(&[0.0, 0.0, 3.0, 4.0], 2);
    let (output, targets) = axis_case();
    let loss = decomposition_loss(
        lang.clone(),
        chi([0.0; 5]),
        Some(output.clone()),
        &targets,
        &LossWeights::new(),
    );
    assert!(scalar(loss.axis.clone()).abs() < 1e-6);
    assert!((scalar(loss.pivot.clone()) - 1.0).abs() < 1e-5);
    assert!((scalar(loss.span.clone()) - 0.25).abs() < 1e-5);
    // Weighted 0, the terms are left out and the total is the paper's loss to the bit.
    let paper = decomposition_loss(
        lang.clone(),
        chi([0.0; 5]),
        None,
        &targets,
        &LossWeights::new(),
    );
    let silent = LossWeights::new()
        .with_axis(Some(0.0))
        .with_pivot(Some(0.0))
        .with_span(Some(0.0));
    let without = decomposition_loss(lang, chi([0.0; 5]), Some(output), &targets, &silent);
    assert_eq!(
        scalar(without.total).to_bits(),
        scalar(paper.total.clone()).to_bits()
    );
    assert!((scalar(loss.total) - scalar(paper.total) - 1.25).abs() < 1e-4);
}

#[test]
fn gine_aggregates_messages_by_target() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let conv = GineConvConfig::new(2, 3).init(&device());
    // Edges 0→2, 1→2, 2→0: node 2 receives two messages, node 0 one, node 1 none.
    let messages = t2(&[1.0, 2.0, 10.0, 20.0, 5.0, 5.0], 2);
    let summed = conv.aggregate(messages, ints(&[2, 2, 0]), 3);
    let v: Vec<f32> = summed.into_data().try_to_vec_as().unwrap();
    assert_eq!(v, vec![5.0, 5.0, 0.0, 0.0, 11.0, 22.0]);
    // The mean divides by the in-degree; a node with no messages keeps zeros.
    let conv = GineConvConfig::new(2, 3)
        .with_aggregation(artigraph::model::gine::Aggregation::Mean)
        .init(&device());
    let messages = t2(&[1.0, 2.0, 10.0, 20.0, 5.0, 5.0], 2);
    let mean = conv.aggregate(messages, ints(&[2, 2, 0]), 3);
    let v: Vec<f32> = mean.into_data().try_to_vec_as().unwrap();
    assert_eq!(v, vec![5.0, 5.0, 0.0, 0.0, 5.5, 11.0]);
}

#[test]
fn message_passing_and_edge_update_are_equivariant_to_node_order() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let d = device();
    let conv = GineConvConfig::new(4, 6).init(&d);
    let edges = EdgeUpdateConfig::new(6).with_hidden(8).init(&d);
    let x: Vec<f32> = (0..12).map(|v| (v as f32 * 0.37).sin()).collect();
    // All ordered pairs of 3 nodes.
    let pairs: Vec<[i64; 2]> = vec![[0, 1], [0, 2], [1, 0], [1, 2], [2, 0], [2, 1]];
    let run = |perm: [usize; 3]| {
        // Node n of the original graph is node perm[n] of the relabelled one.
        let mut xp = vec![0.0; 12];
        for n in 0..3 {
            xp[perm[n] * 4..perm[n] * 4 + 4].copy_from_slice(&x[n * 4..n * 4 + 4]);
        }
        let src: Vec<i64> = pairs.iter().map(|p| perm[p[0] as usize] as i64).collect();
        let dst: Vec<i64> = pairs.iter().map(|p| perm[p[1] as usize] as i64).collect();
        let edge_index = Tensor::<1, Int>::cat(vec![ints(&src), ints(&dst)], 0).reshape([2, 6]);
        let attr = Tensor::<2>::zeros([6, 5], &d);
        let h = conv.forward(t2(&xp, 4), edge_index.clone(), attr.clone());
        let chi = edges.forward(h.clone(), edge_index, attr, None);
        let h: Vec<f32> = h.into_data().try_to_vec_as().unwrap();
        let chi: Vec<f32> = chi.into_data().try_to_vec_as().unwrap();
        // Read back in the original node order; edges keep their order in `pairs`.
        let h_orig: Vec<f32> = (0..3)
            .flat_map(|n| h[perm[n] * 6..perm[n] * 6 + 6].to_vec())
            .collect();
        (h_orig, chi)
    };
    let (h0, chi0) = run([0, 1, 2]);
    let (h1, chi1) = run([2, 0, 1]);
    for (a, b) in h0.iter().zip(&h1).chain(chi0.iter().zip(&chi1)) {
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
    // States come out in [0, 1].
    assert!(
        chi0.chunks(5)
            .all(|c| (0.0..=1.0).contains(&c[3]) && (0.0..=1.0).contains(&c[4]))
    );
}

#[test]
fn a_tiny_decomposer_overfits_two_graphs() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    use artigraph::model::mpnn::MpnnConfig;
    use burn::optim::{AdamConfig, GradientsParams};
    let d = device().autodiff();
    d.seed(3);
    // Two graphs of 3 and 2 nodes, every ordered pair a candidate: 6 + 2 edges.
    let psi = Tensor::<2>::random([5, 8], burn::tensor::Distribution::Normal(0.0, 1.0), &d);
    let src: Vec<i64> = vec![0, 0, 1, 1, 2, 2, 3, 4];
    let dst: Vec<i64> = vec![1, 2, 0, 2, 0, 1, 4, 3];
    let edge_index = Tensor::<1, Int>::cat(
        vec![
            Tensor::from_data(TensorData::new(src, [8]), &d),
            Tensor::from_data(TensorData::new(dst, [8]), &d),
        ],
        0,
    )
    .reshape([2, 8]);
    let f1 = |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v, [8]), &d);
    let targets = LossTargets {
        lang: Tensor::random([5, 4], burn::tensor::Distribution::Normal(0.0, 0.5), &d),
        // 0 → 1 prismatic at 0.3, 0 → 2 revolute at 0.8, 3 → 4 revolute at 0.1.
        conf: f1(vec![1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
        joint_type: Tensor::from_data(TensorData::new(vec![0i64, 1, 0, 0, 0, 0, 1, 0], [8]), &d),
        type_mask: f1(vec![1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
        state: f1(vec![0.3, 0.8, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0]),
        state_mask: f1(vec![1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
        joint_axis: Some(AxisTargets {
            axis: Tensor::from_data(
                TensorData::new(
                    [
                        [1.0f32, 0.0, 0.0],
                        [0.0, 0.0, 1.0],
                        [0.0; 3],
                        [0.0; 3],
                        [0.0; 3],
                        [0.0; 3],
                        [0.0, 1.0, 0.0],
                        [0.0; 3],
                    ]
                    .concat(),
                    [8, 3],
                ),
                &d,
            ),
            pivot: Tensor::from_data(
                TensorData::new(
                    [
                        [0.0f32; 3],
                        [0.5, 0.2, 0.0],
                        [0.0; 3],
                        [0.0; 3],
                        [0.0; 3],
                        [0.0; 3],
                        [-0.3, 0.0, 0.4],
                        [0.0; 3],
                    ]
                    .concat(),
                    [8, 3],
                ),
                &d,
            ),
            pivot_mask: f1(vec![0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
            span: f1(vec![0.4, 1.5, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0]),
        }),
        names: None,
    };
    let mut model = MpnnConfig::new()
        .with_input_dim(8)
        .with_geometry_dim(0)
        .with_pair_geometry_dim(0)
        .with_hidden(16)
        .with_lang_dim(4)
        .with_edge_hidden(16)
        .init(&d);
    let mut optim = AdamConfig::new().init();
    let weights = LossWeights::new();
    let loss_of = |m: &artigraph::model::mpnn::Mpnn| {
        let out = m.forward(psi.clone(), edge_index.clone());
        decomposition_loss(out.lang, out.chi, out.joint_axis, &targets, &weights)
    };
    let first = loss_of(&model).total.into_scalar::<f32>();
    for _ in 0..150 {
        let loss = loss_of(&model).total;
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(1e-2, model, grads);
    }
    let last = loss_of(&model).total.into_scalar::<f32>();
    assert!(last < 0.25 * first && last < 0.5, "loss {first} -> {last}");
}

#[test]
fn the_name_term_is_the_cross_entropy_over_the_objects_distinct_names() {
    // Graph 0: parts named 0, 1, 1 (targets x and y); graph 1: one part named 0.
    let r = std::f32::consts::FRAC_1_SQRT_2;
    let names = NameTargets {
        graph: ints(&[0, 0, 0, 1]),
        name: ints(&[0, 1, 1, 0]),
    };
    let targets = LossTargets {
        lang: t2(&[1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0], 2),
        names: Some(names),
        ..targets()
    };
    // Part 1 sits halfway between its object's two names; graph 1's part points away from its only name.
    let lang = t2(&[1.0, 0.0, r, r, 0.0, 1.0, 0.0, 1.0], 2);
    let weights = LossWeights::new()
        .with_names(Some(1.0))
        .with_name_temperature(Some(1.0));
    let chi = || chi([0.0; 5]);
    let with = decomposition_loss(lang.clone(), chi(), None, &targets, &weights);
    // Parts 0 and 2: e / (e + 1), the second name counted once though two parts carry it; part 1: 1 / 2;
    // part 3: 1, the only name of its object.
    let e = std::f64::consts::E;
    let expected = (2.0 * (1.0 + 1.0 / e).ln() + 2f64.ln()) / 4.0;
    let names = scalar(with.names.clone()) as f64;
    assert!((names - expected).abs() < 1e-5, "{names} vs {expected}");
    let without = decomposition_loss(lang, chi(), None, &targets, &LossWeights::new());
    assert_eq!(scalar(without.names), 0.0);
    let gap = scalar(with.total) - scalar(without.total);
    assert!((gap as f64 - expected).abs() < 1e-5, "{gap}");
}

#[test]
fn an_ensembles_first_member_is_the_single_network_and_its_answer_the_members_mean() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    use artigraph::model::mpnn::MpnnConfig;
    let d = device();
    let config = MpnnConfig::new()
        .with_input_dim(8)
        .with_geometry_dim(0)
        .with_pair_geometry_dim(0)
        .with_hidden(16)
        .with_lang_dim(4)
        .with_edge_hidden(16);
    d.seed(5);
    let psi = Tensor::<2>::random([3, 8], burn::tensor::Distribution::Normal(0.0, 1.0), &d);
    let edge_index = Tensor::<1, Int>::from_data(
        TensorData::new(vec![0i64, 0, 1, 1, 2, 2, 1, 2, 0, 2, 0, 1], [12]),
        &d,
    )
    .reshape([2, 6]);
    d.seed(7);
    let single = config.init(&d).forward(psi.clone(), edge_index.clone());
    d.seed(7);
    let ensemble = config.clone().with_members(Some(3)).init(&d);
    let members = ensemble.forward_members(psi.clone(), edge_index.clone(), None);
    assert_eq!(members.len(), 3);
    let rows = |t: &Tensor<2>| t.to_data().try_to_vec::<f32>().unwrap();
    assert_eq!(rows(&members[0].lang), rows(&single.lang));
    assert_eq!(rows(&members[0].chi), rows(&single.chi));
    assert_ne!(rows(&members[1].chi), rows(&members[0].chi));
    // Names and logits are the members' plain mean.
    let mean = ensemble.forward(psi, edge_index);
    let by_hand: Vec<f32> = (0..rows(&mean.chi).len())
        .map(|k| members.iter().map(|m| rows(&m.chi)[k]).sum::<f32>() / 3.0)
        .collect();
    for (a, b) in rows(&mean.chi).iter().zip(&by_hand) {
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
}

#[test]
fn the_ensembles_axis_is_the_mean_of_its_members_axes_up_to_sign() {
    use artigraph::model::mpnn::{MpnnOutput, mean_output};
    // One pair: the members' axes point opposite ways with different lengths, and a little apart.
    let output = |axis: [f32; 3], pivot: [f32; 3], span: f32| MpnnOutput {
        lang: t2(&[1.0, 2.0], 2),
        chi: t2(&[0.5, 1.0, -1.0, 0.2, 0.4], 5),
        joint_axis: Some(t2(
            &[
                axis[0], axis[1], axis[2], pivot[0], pivot[1], pivot[2], span,
            ],
            7,
        )),
    };
    let mean = mean_output(vec![
        output([1.0, 0.1, 0.0], [0.0, 0.0, 0.0], 1.0),
        output([-3.0, 0.3, 0.0], [0.2, 0.4, 0.0], 2.0),
    ]);
    let head = mean
        .joint_axis
        .unwrap()
        .to_data()
        .try_to_vec::<f32>()
        .unwrap();
    let n = (head[0].powi(2) + head[1].powi(2) + head[2].powi(2)).sqrt();
    // Turned to the first member's side, the two directions (1, ±0.1, 0)/|·| meet on x.
    assert!(
        (head[0] / n - 1.0).abs() < 1e-6 && (head[1] / n).abs() < 1e-6,
        "{head:?}"
    );
    assert_eq!(&head[3..], &[0.1, 0.2, 0.0, 1.5]);
}
