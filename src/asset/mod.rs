//! Articulated objects: the object model, the PartNet-Mobility folder format and the synthetic generator.

mod mesh;
mod object;
mod partnet;
mod parts;
mod semantics;
mod summary;
pub mod synthetic;
mod urdf;

pub use mesh::TriMesh;
pub use object::{ArticulatedObject, Joint, JointKind, Limits, Link, MeshRef};
pub use partnet::{
    META_FILE, SEMANTICS_FILE, UNKNOWN_CATEGORY, URDF_FILE, load_geometry, load_object, object_dirs,
};
pub use parts::{Part, PartEdge, PartGraph};
pub use semantics::{JOINT_WORDS, SemanticEntry, parse_semantics};
pub use summary::{DatasetSummary, FailedObject, JointCounts};
pub use urdf::{parse_urdf, supply_limit_attributes};
