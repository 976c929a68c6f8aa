//! The shepherding swarm model of Section II: constants, force laws, the RHS kernel and the
//! initial placements.

pub mod forces;
mod jacobian;
mod params;
mod placement;
mod swarm;
pub mod team;

pub use forces::Vec2;
pub use params::{section_v, ModelParams, ModelSpec};
pub use placement::{place_random, read_positions};
pub use swarm::{
    chunks, kernel_name, kernels, min_pair_distance, min_pair_distance_portable, pair_forces,
    pair_forces_chunked, pair_forces_portable, Layout, PairKernel, Swarm, CHUNKED_FROM,
};
