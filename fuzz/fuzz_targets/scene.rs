//! Any text through the scene parser and validation: an error or a scene, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = dem_core::Scene::parse(text, "fuzz.toml", &[]);
    }
});
