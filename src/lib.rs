//! artigraph: the configuration of an articulated object (part names, connectivity, joint types and states) from
//! a labeled 360° point cloud, after "Decomposing the Configuration of an Articulated Object via Graph Neural
//! Network".
//!
//! Data flows one way: [`asset`] (objects on disk) → [`cloud`] (labeled point clouds) → [`graph`] (samples and
//! batches for the model).

pub mod asset;
pub mod atomic;
pub mod bench;
pub mod cloud;
pub mod decomposer;
pub mod device;
pub mod error;
pub mod eval;
pub mod export;
pub mod fonts;
pub mod graph;
pub mod model;
pub mod ops;
pub mod parallel;
pub mod progress;
pub mod rl;
pub mod scan;
pub mod sdf;
pub mod train;

pub use decomposer::{Decomposer, Decomposition, Joint, Part, PartCloud};
pub use error::{Error, Result};
