//! The wall time and peak memory of each stage a run did, kept in `<run>/timings.json`, so that a run's cost per
//! object can be read off one run and scaled to a larger collection.

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::atomic::write_atomic;
use crate::progress::{peak_memory_bytes, reset_peak_memory};

pub const TIMINGS_FILE: &str = "timings.json";

/// One stage as this process ran it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageTiming {
    pub stage: String,
    pub seconds: f64,
    /// The process's peak resident memory while the stage ran (what earlier stages still hold included), where
    /// the platform reports it.
    pub peak_mib: Option<f64>,
    /// The objects and clouds the stage worked on.
    pub objects: usize,
    pub clouds: usize,
    /// Whether it went on from a checkpoint: `seconds` is then only the part after the resume.
    #[serde(default)]
    pub resumed: bool,
}

impl StageTiming {
    pub fn seconds_per_object(&self) -> Option<f64> {
        (self.objects > 0).then(|| self.seconds / self.objects as f64)
    }
}

/// Times one stage from its creation; [`StageClock::finish`] records it.
pub struct StageClock {
    stage: String,
    start: Instant,
}

impl StageClock {
    pub fn start(stage: impl Into<String>) -> Self {
        reset_peak_memory();
        Self {
            stage: stage.into(),
            start: Instant::now(),
        }
    }

    /// Stops the clock: the stage's record, to [`record`] once it is known to count.
    pub fn stop(self, objects: usize, clouds: usize, resumed: bool) -> StageTiming {
        StageTiming {
            stage: self.stage,
            seconds: self.start.elapsed().as_secs_f64(),
            peak_mib: peak_memory_bytes().map(|b| b as f64 / (1u64 << 20) as f64),
            objects,
            clouds,
            resumed,
        }
    }

    /// [`stop`](Self::stop), then [`record`].
    pub fn finish(
        self,
        run_dir: &Path,
        objects: usize,
        clouds: usize,
        resumed: bool,
    ) -> crate::Result<()> {
        record(run_dir, &self.stop(objects, clouds, resumed))
    }
}

/// Records a stage in `<run_dir>/timings.json`, in place of an earlier record of the same stage. Only work that
/// was done is recorded: a stage that reused its output keeps the record of the run that made it.
pub fn record(run_dir: &Path, timing: &StageTiming) -> crate::Result<()> {
    let path = run_dir.join(TIMINGS_FILE);
    // A missing or unreadable file (an older run) starts a new list: the timings are a report, never an input.
    let mut all: Vec<StageTiming> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok())
        .unwrap_or_default();
    match all.iter_mut().find(|t| t.stage == timing.stage) {
        Some(old) => *old = timing.clone(),
        None => all.push(timing.clone()),
    }
    let json = serde_json::to_string_pretty(&all).unwrap_or_default();
    write_atomic(&path, json.as_bytes())
}

/// The stages recorded in `<run_dir>/timings.json`, in the order they first ran.
pub fn read_timings(run_dir: &Path) -> crate::Result<Vec<StageTiming>> {
    let path = run_dir.join(TIMINGS_FILE);
    let text = crate::error::read_to_string(&path)?;
    serde_json::from_str(&text).map_err(|e| crate::error::Error::Json {
        path,
        message: e.to_string(),
    })
}
