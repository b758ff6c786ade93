//! The robot experiment's shipped runs (checkpoints/rl/, committed): every run Table 2 lists is there, its
//! config fits its policy's weights, it evaluates, and the whole stays small enough to keep in git.

use std::path::{Path, PathBuf};

use artigraph::device::DeviceChoice;
use artigraph::rl::run::{Progress, RlConfig, Table2Row, evaluate};

const SHIPPED: &str = "checkpoints/rl";

/// Bytes under `dir` that the ignore rules let into git: a run's replay buffers and its agent's files other than
/// the policy stay out (a training checkout holds them, a clone does not).
fn shipped_bytes(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|entry| {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let in_agent = path
                .parent()
                .and_then(|p| p.file_name())
                .is_some_and(|p| p.to_string_lossy().starts_with("agent-"));
            if path.is_dir() {
                shipped_bytes(&path)
            } else if name.starts_with("buffer-") || (in_agent && name != "actor.bpk") {
                0
            } else {
                std::fs::metadata(&path).unwrap().len()
            }
        })
        .sum()
}

#[test]
fn every_shipped_run_loads_and_evaluates() {
    let root = Path::new(SHIPPED);
    let rows: Vec<Table2Row> =
        serde_json::from_str(&std::fs::read_to_string(root.join("table2.json")).unwrap()).unwrap();
    assert!(root.join("table2.md").is_file() && root.join("curves.png").is_file());
    let device = DeviceChoice::Flex.device();
    let mut runs: Vec<PathBuf> = Vec::new();
    for row in rows.iter().filter(|r| !r.predicted) {
        let dir = root.join(format!("{}-seed{}", row.setting.name(), row.seed));
        let config = RlConfig::of_run(&dir).unwrap();
        assert_eq!(
            (config.setting, config.seed),
            (row.setting, row.seed),
            "{dir:?}"
        );
        let progress: Progress =
            serde_json::from_str(&std::fs::read_to_string(dir.join("progress.json")).unwrap())
                .unwrap();
        assert_eq!(progress.episodes.len(), row.episodes, "{dir:?}");
        for file in ["curve.csv", "curve.png"] {
            assert!(dir.join(file).is_file(), "{dir:?} lacks {file}");
        }
        // Loading the policy checks its weights against the config's sizes; one door checks the rest.
        let result =
            evaluate(&dir, 1, &device, true).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        assert_eq!(result.trials, 1);
        // A door counted open was unlatched and swung past the success angle.
        let door = &result.doors[0];
        assert_eq!(door.opened_at.is_some(), result.successes == 1, "{dir:?}");
        if door.opened_at.is_some() {
            assert!(
                door.unlatched && door.max_hinge > config.env.success_angle,
                "{dir:?}: {door:?}"
            );
        }
        assert_eq!(
            result.perception.is_some(),
            config.setting.predicted(),
            "{dir:?}"
        );
        runs.push(dir);
    }
    // Every setting over at least three seeds.
    for setting in ["without-arti", "with-arti", "with-predicted-arti"] {
        let seeds = runs
            .iter()
            .filter(|d| {
                let name = d.file_name().unwrap().to_string_lossy().into_owned();
                name.strip_prefix(setting)
                    .is_some_and(|rest| rest.starts_with("-seed"))
            })
            .count();
        assert!(seeds >= 3, "{setting}: {seeds} runs");
    }
    let bytes = shipped_bytes(root);
    assert!(bytes < 30_000_000, "checkpoints/rl holds {bytes} bytes");
}
