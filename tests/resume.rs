//! A `train` killed with SIGKILL in each stage and resumed each time ends with the very bytes of a run never
//! interrupted: the same tokenizer, ψ cache, GNN and metrics.

mod common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use artigraph::device::DeviceChoice;
use artigraph::train::dvae::load_tokenizer;
use artigraph::train::gnn::load_gnn;
use artigraph::train::run::RunConfig;

/// A tiny whole run with a few epochs in each Learner stage, so that there is a middle to be killed in.
fn config(dir: &Path) -> RunConfig {
    let mut c = common::tiny_run_config(dir);
    c.tokenizer.num_epochs = 4;
    c.gnn.num_epochs = 4;
    c
}

fn train(config_file: &Path, resume: bool) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_train"));
    cmd.arg("--config").arg(config_file);
    if resume {
        cmd.arg("--resume");
    }
    cmd
}

/// Runs `train` until a line of its output satisfies `trigger` (after `after` earlier lines matched `stage`), waits
/// `delay`, and kills it with SIGKILL. Returns whether the kill landed before the run finished, and the lines read.
fn kill_during(
    config_file: &Path,
    log: &Path,
    stage: &str,
    trigger: &str,
    delay: Duration,
) -> (bool, Vec<String>) {
    let mut child = train(config_file, true)
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(log).unwrap())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut in_stage = stage.is_empty();
    let mut lines = Vec::new();
    for line in BufReader::new(stdout).lines() {
        let line = line.unwrap();
        in_stage |= line.contains(stage);
        let fire = in_stage && line.contains(trigger);
        lines.push(line);
        if fire {
            std::thread::sleep(delay);
            break;
        }
    }
    // SIGKILL: no destructor, no flush, no chance to finish a write.
    let _ = child.kill();
    let status = child.wait().unwrap();
    (!status.success(), lines)
}

/// Whether a Learner stage in `lines` started past its first epoch, that is, resumed from a checkpoint.
fn resumed_mid_stage(lines: &[String]) -> bool {
    lines.iter().any(|l| {
        l.split_once(": epochs ")
            .and_then(|(_, range)| range.split_once(".."))
            .and_then(|(first, _)| first.parse::<usize>().ok())
            .is_some_and(|first| first > 1)
    })
}

fn bytes(run: &Path, file: &str) -> Vec<u8> {
    std::fs::read(run.join(file)).unwrap_or_else(|e| panic!("{}: {e}", run.join(file).display()))
}

#[test]
fn a_run_killed_in_every_stage_and_resumed_ends_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let killed = dir.path().join("killed");
    let (a, b) = (config(&whole), config(&killed));
    let (file_a, file_b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    std::fs::write(&file_a, a.to_string()).unwrap();
    std::fs::write(&file_b, b.to_string()).unwrap();

    let out = train(&file_a, false).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let log = dir.path().join("stderr.txt");
    // Kill moments: while data is generated, within the tokenizer's second epoch, and as the GNN's
    // second epoch's training ends, while it validates and writes its checkpoint.
    let kills = [
        ("", "generating", 0),
        ("tokenizer:", "epoch 2/4 train", 0),
        ("part embeddings", "epoch 2/4 valid", 0),
    ];
    let mut seen = Vec::new();
    let mut landed = 0;
    for (stage, trigger, ms) in kills {
        let (hit, lines) = kill_during(&file_b, &log, stage, trigger, Duration::from_millis(ms));
        landed += hit as usize;
        seen.extend(lines);
    }
    let out = train(&file_b, true).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    seen.extend(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(String::from),
    );
    assert!(landed >= 1, "no kill landed mid-run");
    assert!(
        resumed_mid_stage(&seen),
        "no stage resumed from a checkpoint:\n{}",
        seen.join("\n")
    );

    let (run_a, run_b) = (a.run_dir(), b.run_dir());
    let device = DeviceChoice::Ndarray.device();
    let tokenizer = |c: &RunConfig| {
        let path = c.run_dir().join("tokenizer/tokenizer.bpk");
        load_tokenizer(&path, &c.tokenizer.model, &device).unwrap()
    };
    let gnn = |c: &RunConfig| load_gnn(&c.run_dir().join("gnn/gnn.bpk"), &c.gnn, &device).unwrap();
    assert!(common::weight_bits(&tokenizer(&a)) == common::weight_bits(&tokenizer(&b)));
    assert!(common::weight_bits(&gnn(&a)) == common::weight_bits(&gnn(&b)));
    for file in [
        "embeddings/train.f32",
        "embeddings/test.f32",
        "metrics.json",
        "metrics_by_category.json",
    ] {
        assert!(
            bytes(&run_a, file) == bytes(&run_b, file),
            "{file} differs after the kills"
        );
    }
}
