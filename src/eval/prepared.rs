//! What the evaluations share: a run prepared up to its cached part embeddings, and the GNN of each number of
//! message-passing rounds with the folder it lives in.

use std::path::PathBuf;

use burn::prelude::*;

use crate::train::gnn::{GNN_FILE, GnnTrainingConfig};
use crate::train::run::{
    PartData, RunConfig, ensure_data, ensure_part_embeddings, ensure_tokenizer, save_run_config,
};

/// Everything of a run up to its cached ψ: data, tokenizer, embeddings.
pub(crate) fn prepare(config: &RunConfig, device: &Device) -> crate::Result<PartData> {
    save_run_config(config)?;
    ensure_data(&config.tokenizer_data, &config.generate)?;
    let (tokenizer, _) = ensure_tokenizer(config, device, false)?;
    ensure_data(&config.parts_data, &config.generate)?;
    ensure_part_embeddings(config, &tokenizer, device)
}

/// The GNN of T = `t` and its folder: the run's own when it was trained with exactly that config, else
/// `<run>/ablation/iterations/T<t>/`.
pub fn gnn_for_iterations(config: &RunConfig, t: usize) -> (GnnTrainingConfig, PathBuf) {
    let gnn = config
        .gnn
        .clone()
        .with_model(config.gnn.model.clone().with_iterations(t));
    let own = config.run_dir().join("gnn");
    let same = std::fs::read_to_string(own.join("config.json"))
        .is_ok_and(|saved| saved == gnn.to_string());
    let dir = if same && own.join(GNN_FILE).exists() {
        own
    } else {
        config
            .run_dir()
            .join("ablation")
            .join("iterations")
            .join(format!("T{t}"))
    };
    (gnn, dir)
}
