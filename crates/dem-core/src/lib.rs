//! dem-core: the soft-sphere discrete element engine of PKDGRAV's method (Schwartz, Richardson &
//! Michel 2012), and its hard-sphere integrator (Richardson et al. 2011, [`hard`]), as fixed in
//! `docs/physics.md`.
//!
//! A soft-sphere step, in five lines:
//! 1. half kick and drift (leapfrog, [`integrate::ss`]);
//! 2. rebuild the neighbour list only if a particle moved more than skin/2 ([`neighbor`]);
//! 3. pair and wall contact forces through one kernel monomorphised for the scene's laws ([`contact`]);
//! 4. per-particle sums in a fixed order (bit-identical for any thread count);
//! 5. second half kick, and a finiteness check that names the particle.
#![warn(missing_docs)]

pub mod checkpoint;
pub mod contact;
pub mod diag;
pub mod domain;
pub mod forces;
pub mod hard;
pub mod insert;
pub mod integrate;
pub mod material;
pub mod neighbor;
pub mod output;
pub mod rng;
pub mod scene;
mod sim;
pub mod simd;
pub mod state;
pub mod team;
pub mod walls;

pub use diag::{EnergyGuard, Observables};
pub use scene::{Scene, SceneError, SceneErrors};
pub use sim::{Simulation, StepError, OVERLAP_LIMIT};
pub use state::{Particles, V3};
