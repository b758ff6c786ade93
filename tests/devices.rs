//! Training on several devices at once (Burn's multi-device strategy), tested with two CPU devices.

mod common;

use artigraph::device::DeviceChoice;
use artigraph::train::run::{ensure_data, ensure_tokenizer, save_run_config};

/// The tests seed the backends' shared random streams, so they take turns.
static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A tiny run's GNN trained on one device, on ndarray twice and on ndarray beside flex.
/// - The two pairs split every epoch alike and sum the same gradients, so their weights agree to rounding.
/// - Two devices take one optimiser step per pair of batches, so their weights are not the one device's; given
///   twice the epochs, as many steps, their joints' test metrics are close to its, and their state errors no
///   more than a quarter above its (on a run this small the averaged gradients may read the states better).
#[test]
fn the_gnn_trains_on_two_devices_as_on_one() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let mut config = common::tiny_run_config(dir.path());
    config.generate.instances = 10;
    for data in [&mut config.tokenizer_data, &mut config.parts_data] {
        data.poses_per_instance = 4;
    }
    config.gnn.num_epochs = 20;
    let parts = common::part_data_of(&config);
    // Two devices take one step per pair of batches: twice the epochs give them the one device's steps.
    let mut doubled = config.clone();
    doubled.gnn.num_epochs *= 2;
    use DeviceChoice::{Flex, Ndarray};
    let (one, w_one) = common::gnn_trained_on(&config, &parts, None, "one");
    let train = |devices, name| common::gnn_trained_on(&doubled, &parts, devices, name);
    let (two, w_two) = train(Some(vec![Ndarray, Ndarray]), "ndarray x2");
    let (mixed, w_mixed) = train(Some(vec![Ndarray, Flex]), "ndarray+flex");

    assert_eq!(w_two.len(), w_mixed.len());
    for (a, b) in w_two.iter().zip(&w_mixed) {
        assert!((a - b).abs() <= 1e-2 * (1.0 + a.abs()), "{a} against {b}");
    }
    let json =
        |m: &artigraph::eval::metrics::DecompositionMetrics| serde_json::to_value(m).unwrap();
    for (key, a) in json(&two).as_object().unwrap() {
        if let (Some(a), Some(b)) = (a.as_f64(), json(&mixed)[key].as_f64()) {
            assert!(
                (a - b).abs() <= 1e-3 * (1.0 + a.abs()),
                "{key}: {a} against {b}"
            );
        }
    }
    assert_ne!(
        w_one, w_two,
        "two devices average each pair of batches' gradients"
    );
    for (a, b, what) in [
        (two.conf_acc, one.conf_acc, "conf acc"),
        (two.type_acc, one.type_acc, "type acc"),
        (two.edge_f1, one.edge_f1, "edge F1"),
        (two.tree_acc, one.tree_acc, "tree acc"),
    ] {
        assert!((a - b).abs() <= 0.15, "{what} {a} against one device's {b}");
    }
    for (a, b, what) in [
        (two.rev_err_deg, one.rev_err_deg, "rev err"),
        (two.pris_err_cm, one.pris_err_cm, "pris err"),
    ] {
        assert!(a <= 1.25 * b, "{what} {a} against one device's {b}");
    }
}

/// The tokenizer's Learner stage on ndarray beside flex reconstructs as well as on one device, within a
/// tenth.
#[test]
fn the_tokenizer_trains_on_two_devices_as_on_one() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let cd = |devices: Option<Vec<DeviceChoice>>| {
        let dir = tempfile::tempdir().unwrap();
        let mut config = common::tiny_run_config(dir.path());
        config.tokenizer.num_epochs = 10;
        config.tokenizer.devices = devices;
        let cpu = DeviceChoice::Ndarray.device();
        save_run_config(&config).unwrap();
        ensure_data(&config.tokenizer_data, &config.generate).unwrap();
        let (_, report) = ensure_tokenizer(&config, &cpu, false).unwrap();
        report.cd_l1
    };
    let one = cd(None);
    let two = cd(Some(vec![DeviceChoice::Ndarray, DeviceChoice::Flex]));
    assert!(
        two.is_finite() && (two - one).abs() <= 0.1 * one,
        "{two} against {one}"
    );
}
