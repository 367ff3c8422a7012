//! Helpers shared by the physics tests: scenes from TOML text, and small measurements.

use dem_core::{Scene, Simulation, V3};

/// Parses scene text (panicking with the rendered errors: a test's own scene must be valid).
pub fn scene(text: &str) -> Scene {
    Scene::parse(text, "test.toml", &[]).unwrap_or_else(|e| panic!("test scene invalid:\n{e}"))
}

/// A simulation of scene text.
pub fn sim(text: &str) -> Simulation {
    Simulation::new(&scene(text))
}

/// Formats a vector for TOML.
pub fn v(x: V3) -> String {
    format!("[{:e}, {:e}, {:e}]", x[0], x[1], x[2])
}

/// One material block.
pub fn material(name: &str, extra: &str) -> String {
    format!("[[material]]\nname = \"{name}\"\ndensity = 2500.0\n{extra}\n")
}
