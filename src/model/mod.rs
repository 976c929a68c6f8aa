//! The shepherding swarm model of Section II: constants, force laws and the RHS kernel.

pub mod forces;
mod params;
mod swarm;

pub use forces::Vec2;
pub use params::{section_v, ModelParams, ModelSpec};
pub use swarm::{min_pair_distance, Layout, Swarm};
