//! Reads a run's held-out split with the GNNs of several runs averaged, as `gnn.model.members` averages the
//! networks it trains side by side (`artigraph::model::mpnn::mean_output`): a measure of what an ensemble of
//! separately trained seeds would read. Every other run must share the first's tokenizer and ψ, differing only
//! in its GNN (for example `gnn.seed`).
//!
//! cargo run --release --example average_gnns -- test|valid RUN [OTHER_RUN ...]

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, bail};
use artigraph::device::DeviceChoice;
use artigraph::eval::turns::average_turned;
use artigraph::train::gnn::{GNN_FILE, count_predictions, load_gnn, predict_gnn};
use artigraph::train::run::{HeldOut, TrainedRun, ensure_part_embeddings_with, features_of};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (split, runs) = match args.split_first() {
        Some((split, runs)) if !runs.is_empty() => (split.as_str(), runs),
        _ => bail!("usage: average_gnns test|valid RUN [OTHER_RUN ...]"),
    };
    let split = match split {
        "test" => HeldOut::Test,
        "valid" => HeldOut::Valid,
        other => bail!("the split is test or valid, not {other:?}"),
    };
    let device = DeviceChoice::Ndarray.device();
    let run = TrainedRun::load(Path::new(&runs[0]), &device)?;
    let mut models = vec![run.gnn.clone()];
    for other in &runs[1..] {
        let path = Path::new(other).join("gnn").join(GNN_FILE);
        models.push(load_gnn(&path, &run.config.gnn, &device).with_context(|| other.clone())?);
    }
    let parts = ensure_part_embeddings_with(
        &run.config,
        &run.tokenizer,
        &device,
        split == HeldOut::Valid,
    )?;
    let views = parts.views(split, features_of(&run.config, &run.config.gnn)?);
    let table = Arc::new(run.names);
    let own = &views[0].1;
    // Each run's answer with the run's turns averaged, then the runs' answers averaged.
    let mut answers = Vec::new();
    for (model, name) in models.iter().zip(runs) {
        let mut readings = vec![Vec::new(); own.items.len()];
        for (angle, view) in &views {
            let predicted = predict_gnn(model, view, table.clone(), &device);
            for (r, p) in readings.iter_mut().zip(predicted) {
                r.push((*angle, p));
            }
        }
        let single: Vec<_> = readings.iter().map(|r| average_turned(r)).collect();
        let metrics = count_predictions(model, own, single.clone(), &table).summary();
        println!("{name}: {metrics:?}");
        answers.push(single);
    }
    let averaged = (0..own.items.len())
        .map(|i| {
            average_turned(
                &answers
                    .iter()
                    .map(|a| (0.0, a[i].clone()))
                    .collect::<Vec<_>>(),
            )
        })
        .collect();
    let metrics = count_predictions(&models[0], own, averaged, &table).summary();
    println!("averaged: {metrics:?}");
    Ok(())
}
