//! Perception for the `with-predicted-arti` setting: the environment's door as an articulated object, captured
//! as a labeled 360° cloud at the simulator's joint state, and the handle and hinge angles the project's own
//! decomposer reads from that cloud in place of the simulator's.
//!
//! The cloud is taken in the door frame's coordinates: the door's placement noise moves it in the robot's frame,
//! and a real pipeline would register the door before decomposing it, as the synthetic training clouds are posed.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{Rng, RngExt, SeedableRng, rngs::StdRng};

use super::door_env::{
    DoorConfig, HANDLE_HEIGHT, HANDLE_STANDOFF, HINGE_WIDTH, LEVER_HALF, LEVER_LENGTH,
    PANEL_HEIGHT, PANEL_THICKNESS, POST_CENTRE, POST_HALF, STEM_HALF, lever_pivot,
};
use crate::asset::synthetic::{Category, Mount, SyntheticObject, boxes, cuboid};
use crate::cloud::{CaptureConfig, RigidCapture, SurfaceModel};
use crate::decomposer::{Decomposer, PartCloud};
use crate::error::{Error, Result};

/// The door's dimensions, metres: the environment's, or a variation of them for the decomposer's training set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoorGeometry {
    pub panel_width: f64,
    pub panel_height: f64,
    pub panel_thickness: f64,
    pub lever_length: f64,
    /// The lever's height above the panel's foot, its distance from the panel's free edge, and its stem.
    pub handle_height: f64,
    pub handle_inset: f64,
    pub handle_standoff: f64,
    pub post_half: f64,
}

impl DoorGeometry {
    /// The door [`DoorEnv`](super::door_env::DoorEnv) simulates.
    pub fn environment() -> Self {
        let f = |v: f32| v as f64;
        let [_, py, _] = lever_pivot();
        Self {
            panel_width: f(HINGE_WIDTH),
            panel_height: f(PANEL_HEIGHT),
            panel_thickness: f(PANEL_THICKNESS),
            lever_length: f(LEVER_LENGTH),
            handle_height: f(HANDLE_HEIGHT),
            handle_inset: f(HINGE_WIDTH - py),
            handle_standoff: f(HANDLE_STANDOFF),
            post_half: f(POST_HALF),
        }
    }

    /// Every dimension of the environment's door scaled by its own factor in [1 − `spread`, 1 + `spread`].
    pub fn varied(spread: f64, rng: &mut impl Rng) -> Self {
        let e = Self::environment();
        let mut s = |v: f64| v * rng.random_range(1.0 - spread..=1.0 + spread);
        Self {
            panel_width: s(e.panel_width),
            panel_height: s(e.panel_height),
            panel_thickness: s(e.panel_thickness),
            lever_length: s(e.lever_length),
            handle_height: s(e.handle_height),
            handle_inset: s(e.handle_inset),
            handle_standoff: s(e.handle_standoff),
            post_half: s(e.post_half),
        }
    }
}

/// The door as the synthetic `door` category writes its objects: the frame post, the panel on the hinge (about
/// +z through the origin) and the lever on its own hinge (about the panel's normal, positive pushing its free end
/// down), in the hinge's frame, with `config`'s limits and the category's part names.
pub fn door_object(id: &str, g: &DoorGeometry, config: &DoorConfig) -> SyntheticObject {
    // The post stands beside the hinge edge, clear of the panel's swing, as the environment's does.
    let gap = POST_CENTRE[0] as f64 - POST_HALF as f64;
    let (cx, cy) = (gap + g.post_half, -(gap + g.post_half));
    let post = cuboid(
        [cx - g.post_half, cy - g.post_half, 0.0],
        [cx + g.post_half, cy + g.post_half, g.panel_height],
    );
    let mut object = SyntheticObject::new(id.into(), Category::Door, "door_frame", post);
    let half = g.panel_thickness / 2.0;
    let panel = cuboid([-half, 0.0, 0.0], [half, g.panel_width, g.panel_height]);
    let door = object.add(
        0,
        "door",
        Mount::revolute([0.0; 3], [0.0, 0.0, 1.0], config.hinge_limit),
        panel,
    );
    let (px, py, pz) = (
        -half - g.handle_standoff,
        g.panel_width - g.handle_inset,
        g.handle_height,
    );
    let (lever, stem) = (LEVER_HALF as f64, STEM_HALF as f64);
    let handle = boxes(&[
        (
            [px - lever, py - g.lever_length, pz - lever],
            [px + lever, py, pz + lever],
        ),
        ([px, py - stem, pz - stem], [-half, py + stem, pz + stem]),
    ]);
    object.add(
        door,
        "handle",
        Mount::revolute([px, py, pz], [1.0, 0.0, 0.0], config.handle_limit),
        handle,
    );
    object
}

/// Writes `instances` varied doors into `root` (the decomposer's training set for this setting), each a
/// PartNet-Mobility folder the dataset loader reads; existing ones are kept. Returns how many were written.
pub fn write_door_dataset(
    root: &Path,
    instances: usize,
    spread: f64,
    seed: u64,
    config: &DoorConfig,
) -> Result<usize> {
    std::fs::create_dir_all(root).map_err(|e| Error::io(root, e))?;
    let mut rng = StdRng::seed_from_u64(seed);
    let bar = crate::progress::bar(instances as u64, "doors");
    let mut written = 0;
    for k in 0..instances {
        // Drawn whether or not the folder exists, so instance k is the same door on every call.
        let geometry = DoorGeometry::varied(spread, &mut rng);
        let id = format!("rl_door_{seed}_{k:04}");
        if !root.join(&id).join(crate::asset::URDF_FILE).exists() {
            door_object(&id, &geometry, config).write(root)?;
            written += 1;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(written)
}

/// One reading of the door's state from its cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArtiEstimate {
    /// Radians, as the simulator reports them.
    pub handle: f64,
    pub hinge: f64,
    /// The decoded tree is frame → panel → lever.
    pub tree_correct: bool,
    pub seconds: f64,
}

/// Running totals of the estimates against the simulator's angles.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PerceptionStats {
    pub readings: usize,
    /// Mean absolute errors, degrees.
    pub handle_error_deg: f64,
    pub hinge_error_deg: f64,
    /// Fraction of readings whose decoded tree was frame → panel → lever.
    pub tree_accuracy: f64,
    /// Mean time per reading (capture and decomposition), milliseconds.
    pub ms_per_reading: f64,
    /// Control steps the policy saw an angle at, and the mean absolute errors of what it saw there, degrees:
    /// between readings it sees the last one, so these grow when readings are sparser.
    #[serde(default)]
    pub steps: usize,
    #[serde(default)]
    pub seen_handle_error_deg: f64,
    #[serde(default)]
    pub seen_hinge_error_deg: f64,
}

impl PerceptionStats {
    /// Folds one reading in, against the true angles.
    pub fn add(&mut self, estimate: &ArtiEstimate, handle: f64, hinge: f64) {
        let n = self.readings as f64;
        let mean = |old: f64, new: f64| (old * n + new) / (n + 1.0);
        self.handle_error_deg = mean(
            self.handle_error_deg,
            (estimate.handle - handle).abs().to_degrees(),
        );
        self.hinge_error_deg = mean(
            self.hinge_error_deg,
            (estimate.hinge - hinge).abs().to_degrees(),
        );
        self.tree_accuracy = mean(
            self.tree_accuracy,
            if estimate.tree_correct { 1.0 } else { 0.0 },
        );
        self.ms_per_reading = mean(self.ms_per_reading, 1e3 * estimate.seconds);
        self.readings += 1;
    }

    /// Folds in one control step at which the policy saw `seen` (handle, hinge) with the door at `truth`.
    pub fn add_seen(&mut self, seen: [f64; 2], truth: [f64; 2]) {
        let n = self.steps as f64;
        let mean = |old: f64, new: f64| (old * n + new) / (n + 1.0);
        self.seen_handle_error_deg = mean(
            self.seen_handle_error_deg,
            (seen[0] - truth[0]).abs().to_degrees(),
        );
        self.seen_hinge_error_deg = mean(
            self.seen_hinge_error_deg,
            (seen[1] - truth[1]).abs().to_degrees(),
        );
        self.steps += 1;
    }

    /// Folds another set of totals in, as if its readings had been added one by one.
    pub fn merge(&mut self, other: &PerceptionStats) {
        let (c, d) = (self.steps as f64, other.steps as f64);
        if c + d > 0.0 {
            let mean = |x: f64, y: f64| (x * c + y * d) / (c + d);
            self.seen_handle_error_deg =
                mean(self.seen_handle_error_deg, other.seen_handle_error_deg);
            self.seen_hinge_error_deg = mean(self.seen_hinge_error_deg, other.seen_hinge_error_deg);
            self.steps += other.steps;
        }
        let (a, b) = (self.readings as f64, other.readings as f64);
        if a + b == 0.0 {
            return;
        }
        let mean = |x: f64, y: f64| (x * a + y * b) / (a + b);
        self.handle_error_deg = mean(self.handle_error_deg, other.handle_error_deg);
        self.hinge_error_deg = mean(self.hinge_error_deg, other.hinge_error_deg);
        self.tree_accuracy = mean(self.tree_accuracy, other.tree_accuracy);
        self.ms_per_reading = mean(self.ms_per_reading, other.ms_per_reading);
        self.readings += other.readings;
    }
}

/// How the door is read in the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PerceptionConfig {
    /// Control steps per reading; the observation holds the last reading in between.
    pub read_every: usize,
    /// Sample the door's surface afresh at every reading, as the dataset's clouds are. Off, one capture's points
    /// are posed at each reading's state instead, which skips the sampling and the farthest-point pass.
    pub resample: bool,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            read_every: 1,
            resample: false,
        }
    }
}

/// The decomposer and the door's surface model: angles in, angles as perceived out.
pub struct ArtiEstimator {
    decomposer: Decomposer,
    model: SurfaceModel,
    capture: CaptureConfig,
    /// The one capture posed at every reading, unless readings resample the surface.
    rigid: Option<RigidCapture>,
    rng: StdRng,
    hinge_joint: usize,
    handle_joint: usize,
    /// Part index of the frame, the panel and the lever.
    parts: [usize; 3],
    limits: [f64; 2],
}

impl ArtiEstimator {
    /// The door of `config` with the trained run in `decomposer_dir` (a run on the synthetic `door` category),
    /// read as `perception` says. The object is written once to a scratch folder and loaded through the same
    /// loader as the dataset's.
    pub fn new(
        config: &DoorConfig,
        decomposer: Decomposer,
        decomposer_dir: &Path,
        seed: u64,
        perception: &PerceptionConfig,
    ) -> Result<Self> {
        let object = door_object("rl_door", &DoorGeometry::environment(), config);
        let scratch = scratch_dir();
        object.write(&scratch)?;
        let loaded = SurfaceModel::load(&scratch.join(&object.id));
        // The model holds its meshes in memory; the scratch copy is not needed past this point.
        let _ = std::fs::remove_dir_all(&scratch);
        let model = loaded?;
        let capture = decomposer.config().tokenizer_data.capture.clone();
        let invalid = |problem: &str| Error::Invalid {
            path: decomposer_dir.to_path_buf(),
            problem: problem.into(),
        };
        let o = &model.object;
        let joint_to = |link: &str| {
            o.link_index(link)
                .and_then(|l| o.parent_joint(l))
                .ok_or_else(|| invalid("the door object lost a joint"))
        };
        let part_of = |link: &str| {
            o.link_index(link)
                .and_then(|l| model.parts.part_of_link[l])
                .ok_or_else(|| invalid("the door object lost a part"))
        };
        let mut rng = StdRng::seed_from_u64(seed);
        let rigid = if perception.resample {
            None
        } else {
            let closed = vec![0.0; model.object.joints().len()];
            Some(RigidCapture::new(&model, &closed, &capture, &mut rng)?)
        };
        Ok(Self {
            hinge_joint: joint_to("link_1")?,
            handle_joint: joint_to("link_2")?,
            parts: [part_of("link_0")?, part_of("link_1")?, part_of("link_2")?],
            limits: [config.hinge_limit, config.handle_limit],
            decomposer,
            model,
            capture,
            rigid,
            rng,
        })
    }

    /// Restarts the generator that resampled readings draw from.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = StdRng::seed_from_u64(seed);
    }

    /// Captures the door with the lever at `handle` and the panel at `hinge` (radians) and decomposes it. A joint
    /// the decoded tree lacks reads as closed (0).
    pub fn estimate(&mut self, handle: f64, hinge: f64) -> Result<ArtiEstimate> {
        let start = Instant::now();
        let mut q = vec![0.0; self.model.object.joints().len()];
        q[self.hinge_joint] = hinge.clamp(0.0, self.limits[0]);
        q[self.handle_joint] = handle.clamp(0.0, self.limits[1]);
        let captured = match &self.rigid {
            Some(rigid) => rigid.pose(&self.model.object, &q)?,
            None => self.model.capture(&q, &self.capture, &mut self.rng)?,
        };
        let label = |part: usize| {
            captured
                .label_part
                .iter()
                .position(|&p| p == part)
                .map_or(u32::MAX, |l| l as u32)
        };
        let [frame, panel, lever] = self.parts.map(label);
        let mut cloud = PartCloud {
            points: captured.points,
            labels: captured.labels,
            ranges: Vec::new(),
        };
        // Ranges for both parents each part could be given, so a misattached part still reads in radians.
        for (child, upper) in [(panel, self.limits[0]), (lever, self.limits[1])] {
            for parent in [frame, panel, lever] {
                if parent != child {
                    cloud.set_range(parent, child, [0.0, upper as f32]);
                }
            }
        }
        let result = self.decomposer.decompose(&cloud)?;
        let read = |child: u32, upper: f64| {
            result
                .joints
                .iter()
                .find(|j| j.child == child)
                .map_or(0.0, |j| {
                    j.value
                        .map_or(j.state as f64 * upper, |v| v as f64)
                        .clamp(0.0, upper)
                })
        };
        let tree_correct = result.joints.len() == 2
            && result
                .joints
                .iter()
                .any(|j| j.parent == frame && j.child == panel)
            && result
                .joints
                .iter()
                .any(|j| j.parent == panel && j.child == lever);
        Ok(ArtiEstimate {
            handle: read(lever, self.limits[1]),
            hinge: read(panel, self.limits[0]),
            tree_correct,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}

/// A fresh folder under the system's temporary directory, unique to this process and moment.
fn scratch_dir() -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    std::env::temp_dir().join(format!("artigraph-door-{}-{nanos}", std::process::id()))
}

/// Reads `states` random door states (drawn from `seed`; with `shut`, the hinge at 0) with the decomposer in
/// `decomposer_dir`: sampling the surface afresh at every reading, then posing one capture, for each of
/// `captures` captures (each estimator's seed draws its own). Returns each way's label and totals, for `rl
/// readings`.
pub fn compare_readings(
    config: &DoorConfig,
    decomposer_dir: &Path,
    device: &burn::prelude::Device,
    states: usize,
    captures: u64,
    shut: bool,
    seed: u64,
) -> Result<Vec<(String, PerceptionStats)>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let states: Vec<(f64, f64)> = (0..states)
        .map(|_| {
            // The hinge is drawn even when shut, so both ways read the same lever angles.
            let handle = rng.random_range(0.0..=config.handle_limit);
            let hinge = rng.random_range(0.0..=config.hinge_limit);
            (handle, if shut { 0.0 } else { hinge })
        })
        .collect();
    let ways = std::iter::once((true, 0)).chain((0..captures).map(|k| (false, k)));
    let mut rows = Vec::new();
    for (resample, capture) in ways {
        let perception = PerceptionConfig {
            read_every: 1,
            resample,
        };
        let decomposer = Decomposer::load(decomposer_dir, device)?;
        let mut estimator =
            ArtiEstimator::new(config, decomposer, decomposer_dir, capture, &perception)?;
        let mut stats = PerceptionStats::default();
        for &(handle, hinge) in &states {
            let estimate = estimator.estimate(handle, hinge)?;
            stats.add(&estimate, handle, hinge);
        }
        let label = if resample {
            "resampled at every reading".to_string()
        } else {
            format!("one posed capture (seed {capture})")
        };
        rows.push((label, stats));
    }
    Ok(rows)
}
