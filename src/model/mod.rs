//! The shepherding swarm model of Section II: constants, force laws and the RHS kernel.

pub mod forces;
mod jacobian;
mod params;
mod swarm;

pub use forces::Vec2;
pub use params::{section_v, ModelParams, ModelSpec};
pub use swarm::{
    kernel_name, min_pair_distance, min_pair_distance_portable, pair_forces_portable, Layout, Swarm,
};
