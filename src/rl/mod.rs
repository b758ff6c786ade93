//! The paper's robot experiment (Table 2): a Panda-like arm opening a latched door on rapier3d.

pub mod door_cloud;
pub mod door_env;
pub mod panda;
pub mod plot;
pub mod replay;
pub mod run;
pub mod sac;
