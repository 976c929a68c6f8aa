//! Studies built from many runs: parameter sweeps (Fig. 2), the paper's figures and claims.

pub mod claims;
pub mod compare;
pub mod figures;
pub mod stats;
pub mod sweep;
