//! The shepherding swarm model of Section II: constants, force laws, the RHS kernel and the
//! initial placements.

pub mod conditions;
pub mod forces;
mod jacobian;
mod kernel;
mod layout;
pub mod noise;
mod params;
mod placement;
mod swarm;
pub mod team;

pub use forces::Vec2;
pub use kernel::{
    check_kernel_request, chunks, kernel_name, kernels, min_pair_distance,
    min_pair_distance_portable, pair_forces, pair_forces_chunked, pair_forces_portable, PairKernel,
    CHUNKED_FROM, KERNEL_VARIABLE,
};
pub use layout::Layout;
pub use noise::Noise;
pub use params::{section_v, ModelParams, ModelSpec, TRANSIENT_RATES};
pub use placement::{place_random, place_random_fixing, read_positions};
pub use swarm::Swarm;
