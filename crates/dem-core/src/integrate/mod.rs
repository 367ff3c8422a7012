//! Time integrators. `ss`: the soft-sphere leapfrog (kick-drift-kick).

pub mod ss;
