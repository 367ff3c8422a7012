//! Contact laws (normal, tangential, rolling, twisting) and the kernel that combines them.
//!
//! Each axis is a trait with a zero-sized `Off` implementation, so a scene that does not use
//! friction pays neither for its history nor for its arithmetic: the kernel is monomorphised once
//! per combination and chosen once per scene (`kernel::build`).

mod batch;
pub(crate) mod kernel;
mod laws;

pub use kernel::{build_kernel, ContactRecord, Finish, FinishCtx, FinishOut, FinishState, ForceCtx, HistoryRecord, StepKernel};
pub use laws::{
    hertz_damping_alpha, hertz_restitution, Flat, Geom, Hertz, Hooke, Normal, NormalOut, Off, Rolling, RollingSpring, Tangential, TangentialSpring,
    Twisting, TwistingSpring,
};
