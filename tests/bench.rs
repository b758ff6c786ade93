//! The benchmark harness runs every case in quick mode and reports finite, positive figures. Nothing is timed.

use artigraph::bench::{Repeats, logits_product, markdown, run_all};
use artigraph::device::DeviceChoice;

#[test]
fn the_harness_runs_every_case() {
    let results = run_all(&[DeviceChoice::Ndarray], true, &[]);
    let cases: Vec<&str> = results.iter().map(|r| r.case.as_str()).collect();
    assert_eq!(
        cases,
        [
            "mpnn_train T=1",
            "mpnn_train T=3",
            "mpnn_train T=5",
            "mpnn_train T=3 (16 parts)",
            "mpnn_train T=3 (64 parts)",
            "mpnn_infer T=3",
            "dvae_train",
            "decompose (default)",
            "decompose (4 parts)",
            "decompose (16 parts)",
            "decompose (64 parts)",
            "decompose (128 parts)",
            "data"
        ]
    );
    assert!(results.iter().all(|r| r.value.is_finite() && r.value > 0.0));
    assert!(markdown(&results).lines().count() == results.len() + 2);
    // The scaling rows measure their own peak memory, which grows with the candidate graph.
    let peaks: Vec<f64> = results
        .iter()
        .filter(|r| r.case.ends_with("parts)"))
        .filter_map(|r| r.peak_mib)
        .collect();
    assert_eq!(peaks.len(), 4);
    assert!(peaks.iter().all(|&m| m > 0.0));
}

#[test]
fn the_logits_product_row_reports_its_shape_and_rate() {
    let once = Repeats {
        warmup: 0,
        timed: 1,
    };
    let r = logits_product(DeviceChoice::Ndarray, once);
    assert_eq!(r.case, "logits product (paper)");
    assert!(r.value.is_finite() && r.value > 0.0, "{r:?}");
    assert!(
        r.shape.starts_with("[8192, 2304] · [2304, 64], 2.42 GFLOP"),
        "{}",
        r.shape
    );
}
