//! Labeled 360° point clouds of an object in a given joint state.

use std::path::Path;

use burn::config::Config;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::RngExt;
use rand::seq::SliceRandom;

use super::fps::part_seeded_fps;
use super::kinematics::forward_kinematics;
use super::surface::SurfaceSampler;
use crate::asset::{ArticulatedObject, PartGraph, TriMesh, load_geometry, load_object};
use crate::error::Error;

#[derive(Config, Debug)]
pub struct CaptureConfig {
    /// Points per cloud after farthest-point sampling (N).
    #[config(default = 1024)]
    pub num_points: usize,
    /// Surface samples drawn per kept point before farthest-point sampling.
    #[config(default = 4)]
    pub oversample: usize,
    /// Points every part keeps at least (fewer when the cloud cannot hold that many of every part). With area
    /// weighting alone a handle often got one point, and every remaining connectivity error was such a handle.
    #[config(default = 8)]
    pub min_part_points: usize,
    /// Turn every cloud by a random heading about z, the up axis, so that a model does not learn the
    /// objects' canonical heading: a robot's scan comes at any heading. `null` (configs written before it) is
    /// off.
    #[config(default = "None")]
    pub random_yaw: Option<bool>,
    /// Then turn every cloud to its own principal heading ([`principal_heading`]), as `Decomposer` turns a
    /// scan: a box-like object's horizontal joint axes then lie near x or y, where at a random heading the
    /// network must read the heading off the parts' correlations first. `null` is off.
    #[config(default = "None")]
    pub principal_heading: Option<bool>,
}

impl CaptureConfig {
    /// Whether a model trained on these clouds reads a scan at its principal heading: a random heading leaves
    /// it no heading of its own, and a principal one is the frame it learned in.
    pub fn reads_at_principal_heading(&self) -> bool {
        self.random_yaw == Some(true) || self.principal_heading == Some(true)
    }
}

/// One cloud: points centred and scaled into the unit sphere, with a class-agnostic part label per point.
#[derive(Debug, Clone, PartialEq)]
pub struct LabeledCloud {
    /// [num_points, 3], in the unit sphere.
    pub points: Vec<[f32; 3]>,
    /// [num_points]: labels 0..num_parts, a fresh random order of the parts in every cloud.
    pub labels: Vec<u32>,
    /// [num_parts]: the part index (in [`PartGraph::parts`]) behind each label.
    pub label_part: Vec<usize>,
    /// Object-frame centre subtracted before scaling.
    pub centre: [f64; 3],
    /// Object units (metres for synthetic objects) per unit of `points`: errors in metres multiply by it.
    pub scale: f64,
    /// The heading the object was turned by about z before `centre` was taken (identity unless
    /// [`CaptureConfig::random_yaw`]): `points` are `(yaw · x − centre) / scale` of object-frame `x`.
    pub yaw: UnitQuaternion<f64>,
}

/// An object with its meshes and part graph, ready to be captured in many poses.
#[derive(Debug, Clone)]
pub struct SurfaceModel {
    pub object: ArticulatedObject,
    pub parts: PartGraph,
    /// Per link, its merged mesh in the link frame.
    pub meshes: Vec<TriMesh>,
    samplers: Vec<SurfaceSampler>,
}

impl SurfaceModel {
    /// Fails when a part's geometry has zero area, since such a part could get no points.
    pub fn new(object: ArticulatedObject, meshes: Vec<TriMesh>) -> crate::Result<Self> {
        let parts = PartGraph::new(&object);
        let samplers: Vec<SurfaceSampler> = meshes.iter().map(SurfaceSampler::new).collect();
        for part in &parts.parts {
            if samplers[part.link].area() <= 0.0 {
                return Err(Error::Link {
                    path: object.source().to_path_buf(),
                    link: object.links()[part.link].name.clone(),
                    problem: "its meshes have zero surface area, so it can get no points".into(),
                });
            }
        }
        if parts.parts.is_empty() {
            return Err(Error::Invalid {
                path: object.source().to_path_buf(),
                problem: "no link has geometry, so the object has no parts".into(),
            });
        }
        Ok(Self {
            object,
            parts,
            meshes,
            samplers,
        })
    }

    /// Loads the object folder and its meshes.
    pub fn load(dir: &Path) -> crate::Result<Self> {
        let object = load_object(dir)?;
        let meshes = load_geometry(&object)?;
        Self::new(object, meshes)
    }

    /// Samples the surface in joint state `q`, keeps `num_points` by farthest-point sampling with every part
    /// keeping at least `min_part_points`, normalises into the unit sphere and labels the parts in a random order.
    pub fn capture(
        &self,
        q: &[f64],
        config: &CaptureConfig,
        rng: &mut impl rand::Rng,
    ) -> crate::Result<LabeledCloud> {
        let num_parts = self.parts.parts.len();
        if num_parts > config.num_points {
            return Err(Error::Invalid {
                path: self.object.source().to_path_buf(),
                problem: format!(
                    "{num_parts} parts cannot each keep a point in a cloud of {} points",
                    config.num_points
                ),
            });
        }
        let poses = forward_kinematics(&self.object, q);
        let raw_total = config.num_points * config.oversample.max(1);
        let total_area: f64 = self
            .parts
            .parts
            .iter()
            .map(|p| self.samplers[p.link].area())
            .sum();
        let mut raw: Vec<Point3<f64>> = Vec::with_capacity(raw_total + num_parts);
        let mut raw_part = Vec::with_capacity(raw_total + num_parts);
        // Enough raw samples on every part for its floor of points to be spread by FPS too.
        let floor = config.min_part_points.max(1) * config.oversample.max(1);
        for (k, part) in self.parts.parts.iter().enumerate() {
            let sampler = &self.samplers[part.link];
            let n = ((raw_total as f64 * sampler.area() / total_area).round() as usize).max(floor);
            sampler.sample_into(&self.meshes[part.link], &poses[part.link], n, rng, &mut raw);
            raw_part.resize(raw.len(), k as u32);
        }
        let raw32: Vec<[f32; 3]> = raw
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        let keep = part_seeded_fps(
            &raw32,
            &raw_part,
            num_parts,
            config.num_points,
            config.min_part_points,
        );

        let mut label_part: Vec<usize> = (0..num_parts).collect();
        label_part.shuffle(rng);
        // Drawn after every other draw, so that clouds without it are the ones made before it existed.
        let mut yaw = if config.random_yaw == Some(true) {
            let angle = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
        } else {
            UnitQuaternion::identity()
        };
        let mut kept: Vec<[f64; 3]> = keep.iter().map(|&i| (yaw * raw[i].coords).into()).collect();
        if config.principal_heading == Some(true) {
            let turned: Vec<[f32; 3]> = kept.iter().map(|p| p.map(|v| v as f32)).collect();
            let heading = principal_heading(&turned);
            yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -heading) * yaw;
            kept = keep.iter().map(|&i| (yaw * raw[i].coords).into()).collect();
        }
        let (points, centre, scale) = normalize_cloud(&kept).ok_or_else(|| Error::Invalid {
            path: self.object.source().to_path_buf(),
            problem: "the sampled cloud has no extent".into(),
        })?;
        let mut label_of_part = vec![0u32; num_parts];
        for (label, &part) in label_part.iter().enumerate() {
            label_of_part[part] = label as u32;
        }
        let labels = keep
            .iter()
            .map(|&i| label_of_part[raw_part[i] as usize])
            .collect();
        Ok(LabeledCloud {
            points,
            labels,
            label_part,
            centre,
            scale,
            yaw,
        })
    }
}

/// One capture's points held in their own links' frames, so the object can be posed again without sampling
/// again: a rigid part's points move with it. Posing costs the forward kinematics, a transform per point and the
/// normalisation, where a capture samples the surface afresh and runs farthest-point sampling over it (in the
/// robot experiment's loop, where the door is read at every control step).
#[derive(Debug, Clone)]
pub struct RigidCapture {
    /// Per point, its link and its position in that link's frame.
    points: Vec<(usize, Point3<f64>)>,
    labels: Vec<u32>,
    label_part: Vec<usize>,
    yaw: UnitQuaternion<f64>,
}

impl RigidCapture {
    /// Captures `model` once in state `q`, as [`SurfaceModel::capture`] does, and keeps the points per link.
    pub fn new(
        model: &SurfaceModel,
        q: &[f64],
        config: &CaptureConfig,
        rng: &mut impl rand::Rng,
    ) -> crate::Result<Self> {
        let cloud = model.capture(q, config, rng)?;
        let poses = forward_kinematics(&model.object, q);
        let centre = Vector3::from(cloud.centre);
        let points = cloud
            .points
            .iter()
            .zip(&cloud.labels)
            .map(|(p, &label)| {
                let link = model.parts.parts[cloud.label_part[label as usize]].link;
                let scaled = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64) * cloud.scale;
                let world = cloud.yaw.inverse() * (scaled + centre);
                (
                    link,
                    poses[link].inverse_transform_point(&Point3::from(world)),
                )
            })
            .collect();
        Ok(Self {
            points,
            labels: cloud.labels,
            label_part: cloud.label_part,
            yaw: cloud.yaw,
        })
    }

    /// The same points with `object` in state `q`, normalised as a capture is, with the same labels.
    pub fn pose(&self, object: &ArticulatedObject, q: &[f64]) -> crate::Result<LabeledCloud> {
        let poses = forward_kinematics(object, q);
        let world: Vec<[f64; 3]> = self
            .points
            .iter()
            .map(|(link, p)| (self.yaw * (poses[*link] * p).coords).into())
            .collect();
        let (points, centre, scale) = normalize_cloud(&world).ok_or_else(|| Error::Invalid {
            path: object.source().to_path_buf(),
            problem: "the posed cloud has no extent".into(),
        })?;
        Ok(LabeledCloud {
            points,
            labels: self.labels.clone(),
            label_part: self.label_part.clone(),
            centre,
            scale,
            yaw: self.yaw,
        })
    }
}

/// Centres `points` on their centroid and scales them into the unit sphere, as every capture is; returns the
/// points, the centre and the scale (object units per cloud unit), or `None` when the points have no extent.
pub fn normalize_cloud(points: &[[f64; 3]]) -> Option<(Vec<[f32; 3]>, [f64; 3], f64)> {
    let coords: Vec<Vector3<f64>> = points.iter().map(|&p| Vector3::from(p)).collect();
    let centre =
        coords.iter().fold(Vector3::zeros(), |acc, p| acc + p) / coords.len().max(1) as f64;
    let scale = coords
        .iter()
        .map(|p| (p - centre).norm())
        .fold(0.0, f64::max);
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let normalized = coords
        .iter()
        .map(|p| {
            let q = (p - centre) / scale;
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .collect();
    Some((normalized, centre.into(), scale))
}

/// The angle from x of the major axis of a 2-D spread with second moments `cxx`, `cyy` and `cxy`, in (−π/2, π/2].
pub(super) fn principal_angle(cxx: f64, cyy: f64, cxy: f64) -> f64 {
    0.5 * (2.0 * cxy).atan2(cxx - cyy)
}

/// The heading about z of `points`' horizontal principal axis, its sign set by the skew along that axis, in
/// radians: turning a cloud by −heading gives every heading of it the same points, up to rounding. Used where a
/// model trained at random headings reads a scan, so that the answer does not depend on the scan's heading. A
/// cloud whose footprint has no principal axis (a disc) gets a heading all the same, but not a stable one.
pub fn principal_heading(points: &[[f32; 3]]) -> f64 {
    let n = points.len().max(1) as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |(x, y), p| {
        (x + f64::from(p[0]) / n, y + f64::from(p[1]) / n)
    });
    let (mut cxx, mut cyy, mut cxy) = (0.0, 0.0, 0.0);
    for p in points {
        let (x, y) = (f64::from(p[0]) - mx, f64::from(p[1]) - my);
        cxx += x * x;
        cyy += y * y;
        cxy += x * y;
    }
    let angle = principal_angle(cxx, cyy, cxy);
    let (c, s) = (angle.cos(), angle.sin());
    let skew: f64 = points
        .iter()
        .map(|p| ((f64::from(p[0]) - mx) * c + (f64::from(p[1]) - my) * s).powi(3))
        .sum();
    if skew < 0.0 {
        angle + std::f64::consts::PI
    } else {
        angle
    }
}

/// `points` turned by `angle` radians about z.
pub fn turn_about_z(points: &[[f32; 3]], angle: f64) -> Vec<[f32; 3]> {
    let (c, s) = (angle.cos(), angle.sin());
    points.iter().map(|&p| turned_by(p, c, s)).collect()
}

/// One point or direction turned by `angle` radians about z.
pub fn turn_vector(v: [f32; 3], angle: f64) -> [f32; 3] {
    turned_by(v, angle.cos(), angle.sin())
}

/// `p` turned about z by the angle whose cosine and sine are `c` and `s`.
fn turned_by(p: [f32; 3], c: f64, s: f64) -> [f32; 3] {
    let (x, y) = (f64::from(p[0]), f64::from(p[1]));
    [(c * x - s * y) as f32, (s * x + c * y) as f32, p[2]]
}
