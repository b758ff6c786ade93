//! The rl runner: a run resumes where it stopped, refuses another config, and writes its curve; the buffer
//! file round-trips; Table 2's Markdown.

use artigraph::device::DeviceChoice;
use artigraph::rl::door_cloud::{PerceptionConfig, PerceptionStats};
use artigraph::rl::door_env::observation_dim;
use artigraph::rl::door_env::{DoorConfig, Setting};
use artigraph::rl::replay::{ReplayBuffer, Transition};
use artigraph::rl::run::{
    ACTION_DIM, EpisodeRecord, Progress, RlConfig, Table2Row, curve_csv, evaluate, plot_runs,
    table2_markdown, train,
};
use artigraph::rl::sac::{Sac, SacConfig};

mod common;

fn tiny(episodes: usize) -> RlConfig {
    RlConfig::new()
        .with_episodes(episodes)
        .with_checkpoint_every(1)
        .with_sac(
            SacConfig::new()
                .with_hidden(16)
                .with_batch_size(8)
                .with_warmup_steps(10)
                .with_buffer_capacity(1000),
        )
        .with_env(DoorConfig {
            horizon: 15,
            ..DoorConfig::default()
        })
}

/// The backend's generator is one per process, and agents are initialised from it: tests that make them take turns.
static SEEDED: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn a_run_resumes_where_it_stopped_and_refuses_another_config() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let device = DeviceChoice::Flex.device();
    let first = train(&run, &tiny(2), &device, true).unwrap();
    assert_eq!(first.episodes.len(), 2);
    assert_eq!(first.env_steps, 30);
    assert_eq!(first.updates, 30 - 10 + 1);
    // Asked for more, the same folder carries on from episode 3: the first two are kept as they were.
    let resumed = train(&run, &tiny(3), &device, true).unwrap();
    assert_eq!(resumed.episodes.len(), 3);
    assert_eq!(&resumed.episodes[..2], &first.episodes[..]);
    assert_eq!(resumed.env_steps, 45);
    // Its config records the budget it was resumed to.
    assert_eq!(RlConfig::of_run(&run).unwrap().episodes, 3);
    // The curve is plotted too: a 900 × 500 PNG.
    let png = std::fs::read(run.join("curve.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 900);
    assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 500);
    assert_eq!(plot_runs(dir.path()).unwrap(), 1);
    assert!(dir.path().join("curves.png").exists());
    let csv = std::fs::read_to_string(run.join("curve.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    // Another seed in the same folder is refused, naming the config.
    let err = train(&run, &tiny(3).with_seed(9), &device, true)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("config.json") && err.contains("another config"),
        "{err}"
    );
    // The trained policy evaluates on fresh doors.
    let result = evaluate(&run, 2, &device, true).unwrap();
    assert_eq!(result.trials, 2);
    assert!(result.successes <= 2);
    // Each door's outcome is kept, and the failures split into doors left latched and doors unlatched.
    assert_eq!(result.doors.len(), 2);
    assert_eq!(
        result
            .doors
            .iter()
            .filter(|d| d.opened_at.is_some())
            .count(),
        result.successes
    );
    let (latched, unlatched) = result.failures();
    assert_eq!(latched + unlatched, 2 - result.successes);
    for d in &result.doors {
        assert!((0.0..=1.0).contains(&d.at_joint_limit), "{d:?}");
        assert_eq!(d.unlatched, d.max_handle > 0.5, "{d:?}");
    }
    // Kept as a shipped run is (the config, the progress and the policy), it is left alone when asked for no
    // more than it has, evaluates, and refuses to train further, saying why.
    let shipped = dir.path().join("shipped");
    std::fs::create_dir_all(shipped.join("agent-3")).unwrap();
    for file in ["config.json", "progress.json", "agent-3/actor.bpk"] {
        std::fs::copy(run.join(file), shipped.join(file)).unwrap();
    }
    assert_eq!(train(&shipped, &tiny(3), &device, true).unwrap(), resumed);
    assert_eq!(evaluate(&shipped, 1, &device, true).unwrap().trials, 1);
    let err = train(&shipped, &tiny(4), &device, true)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("agent-3") && err.contains("only the policy"),
        "{err}"
    );
    // A broken buffer file is an error that names it, not a panic.
    std::fs::write(run.join("buffer-3.bin"), b"short").unwrap();
    let err = train(&run, &tiny(4), &device, true)
        .unwrap_err()
        .to_string();
    assert!(err.contains("buffer-3.bin"), "{err}");
}

/// The rewards and the final actor of a run in `setting`, which must not depend on where it was stopped.
fn outcome(
    run: &std::path::Path,
    progress: &Progress,
    setting: Setting,
    device: &burn::prelude::Device,
) -> (Vec<u64>, Vec<u32>) {
    let config = tiny(0).with_setting(setting);
    let agent = Sac::load_policy(
        config.sac,
        observation_dim(config.setting),
        ACTION_DIM,
        device,
        &progress.agent_dir(run),
    )
    .unwrap();
    let rewards = progress
        .episodes
        .iter()
        .map(|e| e.reward.to_bits())
        .collect();
    (rewards, common::weight_bits(&agent.actor))
}

#[test]
fn a_run_stopped_at_any_episode_resumes_to_the_same_agent() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let device = DeviceChoice::Flex.device();
    let whole = dir.path().join("whole");
    let reference = train(&whole, &tiny(4), &device, true).unwrap();
    let reference = outcome(&whole, &reference, Setting::WithArti, &device);

    let stopped = dir.path().join("stopped");
    train(&stopped, &tiny(2), &device, true).unwrap();
    // A kill while episode 3's checkpoint was written: its agent folder is there, half-written, and progress.json
    // still names episode 2's.
    std::fs::create_dir_all(stopped.join("agent-3")).unwrap();
    std::fs::write(stopped.join("agent-3/actor.bpk"), b"torn").unwrap();
    // And an older checkpoint's files, left by a kill after its successor's progress.json was written.
    std::fs::create_dir_all(stopped.join("agent-1")).unwrap();
    std::fs::write(stopped.join("buffer-1.bin"), b"stale").unwrap();
    let resumed = train(&stopped, &tiny(4), &device, true).unwrap();
    assert!(outcome(&stopped, &resumed, Setting::WithArti, &device) == reference);
    // Only the last checkpoint's files are kept.
    assert!(stopped.join("agent-4").is_dir() && stopped.join("buffer-4.bin").is_file());
    assert!(!stopped.join("agent-3").exists() && !stopped.join("buffer-2.bin").exists());
    assert!(!stopped.join("agent-1").exists() && !stopped.join("buffer-1.bin").exists());
}

/// The decomposer the shipped with-predicted-arti runs read with (configs/rl_door.json's run, committed).
const DECOMPOSER: &str = "checkpoints/rl/decomposer";

/// with-predicted-arti trains on the decomposer's readings, and a run stopped between episodes resumes to the same
/// agent; evaluation reads with the decomposer its config names, and a missing one is an error that says how to
/// make it.
#[test]
fn a_predicted_arti_run_reads_the_door_in_training_and_resumes_exactly() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let device = DeviceChoice::Flex.device();
    let config = |episodes, read_every| {
        let mut c = tiny(episodes).with_setting(Setting::WithPredictedArti);
        c.decomposer = Some(DECOMPOSER.into());
        c.perception = Some(PerceptionConfig {
            read_every,
            resample: false,
        });
        c
    };
    let whole = dir.path().join("whole");
    let reference = train(&whole, &config(3, 2), &device, true).unwrap();
    let stopped = dir.path().join("stopped");
    train(&stopped, &config(1, 2), &device, true).unwrap();
    let resumed = train(&stopped, &config(3, 2), &device, true).unwrap();
    let setting = Setting::WithPredictedArti;
    assert_eq!(
        outcome(&whole, &reference, setting, &device),
        outcome(&stopped, &resumed, setting, &device)
    );
    // Every other step is read: 8 readings in an episode of 15 steps (the first observation's and 7 more).
    for e in &reference.episodes {
        let p = e.diagnostics.and_then(|d| d.perception).unwrap();
        assert_eq!(p.readings, 8, "{p:?}");
        // The policy saw an angle at all 16 observations, the held reading at every other one.
        assert_eq!(p.steps, 16, "{p:?}");
        assert!(p.seen_hinge_error_deg >= 0.0 && p.seen_handle_error_deg.is_finite());
        assert!(p.tree_accuracy > 0.5 && p.hinge_error_deg < 10.0, "{p:?}");
    }
    // Another reading cadence is another config.
    let err = train(&whole, &config(4, 1), &device, true)
        .unwrap_err()
        .to_string();
    assert!(err.contains("another config"), "{err}");

    let result = evaluate(&whole, 1, &device, true).unwrap();
    assert_eq!(result.perception.unwrap().readings, 8);
    // Moved away, the decomposer is named as missing, with the commands that make one.
    let moved = dir.path().join("moved");
    std::fs::create_dir_all(&moved).unwrap();
    let mut c = config(3, 2);
    c.decomposer = Some(dir.path().join("nowhere"));
    std::fs::write(
        moved.join("config.json"),
        serde_json::to_string(&c).unwrap(),
    )
    .unwrap();
    let err = evaluate(&moved, 1, &device, true).unwrap_err().to_string();
    assert!(
        err.contains("nowhere") && err.contains("rl_door.json"),
        "{err}"
    );
}

#[test]
fn the_buffer_file_round_trips() {
    let mut buffer = ReplayBuffer::new(3, 2, 1);
    for r in 0..5 {
        let r = r as f32;
        buffer
            .push(&Transition {
                obs: vec![r, -r],
                action: vec![0.5 * r],
                reward: r,
                next_obs: vec![r + 1.0, 0.0],
                terminal: r == 4.0,
            })
            .unwrap();
    }
    let bytes = buffer.to_bytes();
    assert_eq!(ReplayBuffer::from_bytes(&bytes).unwrap(), buffer);
    assert!(ReplayBuffer::from_bytes(&bytes[..bytes.len() - 1]).is_err());
    assert!(ReplayBuffer::from_bytes(&bytes[..10]).is_err());
}

#[test]
fn the_curve_and_table2_carry_their_figures() {
    let progress = Progress {
        episodes: (0..12)
            .map(|k| EpisodeRecord {
                reward: k as f64,
                success: k == 11,
                seconds: 1.0,
                diagnostics: None,
            })
            .collect(),
        env_steps: 6000,
        updates: 5000,
        snapshot: None,
    };
    let csv = curve_csv(&progress);
    let last = csv.lines().last().unwrap();
    // Episode 12: reward 11, a success, mean of episodes 3..=12 (rewards 2..=11) = 6.5.
    assert_eq!(last, "12,11.0000,1,6.5000");
    let rows = [
        Table2Row {
            setting: Setting::WithoutArti,
            predicted: false,
            seed: 0,
            episodes: 150,
            env_steps: 75000,
            success_rate: 0.0,
            train_seconds: 600.0,
            perception: None,
        },
        Table2Row {
            setting: Setting::WithArti,
            predicted: false,
            seed: 0,
            episodes: 150,
            env_steps: 75000,
            success_rate: 0.62,
            train_seconds: 660.0,
            perception: None,
        },
        Table2Row {
            setting: Setting::WithArti,
            predicted: true,
            seed: 0,
            episodes: 150,
            env_steps: 75000,
            success_rate: 0.5,
            train_seconds: 660.0,
            perception: Some(PerceptionStats {
                readings: 900,
                handle_error_deg: 2.5,
                hinge_error_deg: 1.25,
                tree_accuracy: 0.99,
                ms_per_reading: 9.0,
                ..PerceptionStats::default()
            }),
        },
        Table2Row {
            setting: Setting::WithPredictedArti,
            predicted: false,
            seed: 0,
            episodes: 150,
            env_steps: 75000,
            success_rate: 0.58,
            train_seconds: 900.0,
            perception: None,
        },
    ];
    let md = table2_markdown(&rows, 100);
    assert!(
        md.contains("| with-arti | 0 | 150 | 75000 | 11.0 min | 62.0% |"),
        "{md}"
    );
    assert!(
        md.contains("| without-arti | 0.0% (1 seeds) | 0% |"),
        "{md}"
    );
    assert!(
        md.contains("| with-arti | 62.0% (1 seeds) | 49.4% |"),
        "{md}"
    );
    assert!(
        md.contains("| with-arti, read at evaluation | 0 | 150 | 75000 | 11.0 min | 50.0% |"),
        "{md}"
    );
    assert!(
        md.contains("| with-predicted-arti | 0 | 150 | 75000 | 15.0 min | 58.0% |"),
        "{md}"
    );
    assert!(
        md.contains("| with-predicted-arti | 58.0% (1 seeds) |"),
        "{md}"
    );
    assert!(
        md.contains("| with-arti, read at evaluation | 0 | 900 | 2.5° | 1.2° | 0.990 | 9.0 ms |")
            || md.contains(
                "| with-arti, read at evaluation | 0 | 900 | 2.5° | 1.3° | 0.990 | 9.0 ms |"
            ),
        "{md}"
    );
}

/// A finished run written before a SAC field (its config.json without it, as the shipped without-arti runs lack
/// `reward_max`) is taken as it was trained when the asked config sets that field; training it on, or any other
/// difference, is refused.
#[test]
fn a_finished_run_written_before_a_sac_field_is_taken_as_it_was_trained() {
    let _turn = SEEDED.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("old");
    let device = DeviceChoice::Flex.device();
    let old = train(&run, &tiny(2), &device, true).unwrap();
    let path = run.join("config.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    json["sac"].as_object_mut().unwrap().remove("reward_max");
    std::fs::write(&path, json.to_string()).unwrap();

    let mut bounded = tiny(2);
    bounded.sac.reward_max = Some(1.0);
    assert_eq!(train(&run, &bounded, &device, true).unwrap(), old);
    assert_eq!(RlConfig::of_run(&run).unwrap().sac.reward_max, None);
    let err = train(&run, &bounded.clone().with_episodes(3), &device, true)
        .unwrap_err()
        .to_string();
    assert!(err.contains("another config"), "{err}");
    let mut other = bounded.clone();
    other.sac.gamma = 0.9;
    let err = train(&run, &other, &device, true).unwrap_err().to_string();
    assert!(err.contains("another config"), "{err}");
    // A value it was trained with is not one written before: 0.5 against 1.0 is another config.
    let mut half = tiny(2);
    half.sac.reward_max = Some(0.5);
    let trained = dir.path().join("bounded");
    train(&trained, &half, &device, true).unwrap();
    let err = train(&trained, &bounded, &device, true)
        .unwrap_err()
        .to_string();
    assert!(err.contains("another config"), "{err}");
}
