//! Signed-distance samples of posed objects, the data of the A-SDF baseline (issue 7): points near the surface and
//! through the bounding volume, each with its signed distance to the posed mesh, negative inside.
//!
//! The sign comes from the generalised winding number (Jacobson et al., 2013), which is exactly 1 inside and 0
//! outside a closed mesh. Synthetic meshes are closed. On a mesh with holes, as many real PartNet-Mobility meshes
//! are, it is fractional: a point counts as inside where more than half of the surface surrounds it (w > 0.5),
//! which follows the shape a hole leaves open rather than flipping whole regions, but near a hole the sign is a
//! guess. Parts that overlap add their winding numbers, so a point inside two is still inside; the distance is to
//! the nearest triangle of any part, internal faces included.

mod distance;
mod samples;
mod winding;

pub use distance::point_triangle_sq_distance;
pub use samples::{PosedMesh, SdfSamples, SdfSamplesConfig};
pub use winding::{triangle_solid_angle, winding_number};
