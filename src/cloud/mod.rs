//! Point clouds: kinematics, surface sampling, farthest-point sampling and labeled captures.

mod capture;
mod fps;
mod group;
mod kinematics;
mod surface;

pub use capture::{CaptureConfig, LabeledCloud, SurfaceModel};
pub use fps::farthest_point_sampling;
pub use group::{Grouping, GroupingConfig, knn};
pub use kinematics::{forward_kinematics, joint_motion, rest_state, sample_state};
pub use surface::SurfaceSampler;
