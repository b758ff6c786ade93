//! Point clouds: kinematics, surface sampling, farthest-point sampling and labeled captures.

mod capture;
mod chamfer_floor;
mod fps;
mod group;
mod kinematics;
mod part_axes;
mod part_chamfer;
mod part_geometry;
mod surface;

pub use capture::{
    CaptureConfig, LabeledCloud, RigidCapture, SurfaceModel, normalize_cloud, principal_heading,
    turn_about_z, turn_vector,
};
pub use chamfer_floor::{ChamferFloor, chamfer_floor};
pub use fps::{farthest_point_sampling, part_seeded_fps};
pub use group::{Grouping, GroupingConfig, knn};
pub use kinematics::{
    forward_kinematics, joint_motion, rest_state, sample_state, sample_state_closed,
};
pub use part_axes::{
    HINGE_MAX_ASPECT, HINGE_PARENT_WEIGHT, PART_DIRECTION_DIM, PART_DIRECTIONS, hinge_pivot,
    joint_axis_candidates, nearest_direction, part_direction_features, part_directions,
    points_by_part,
};
pub use part_chamfer::group_part_chamfer;
pub use part_geometry::{
    PAIR_GEOMETRY_DIM, PART_GEOMETRY_DIM, pair_geometry, pair_geometry_with, part_geometry,
};
pub use surface::SurfaceSampler;
