//! Any bytes through the OBJ loader.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = dem_core::walls::mesh::from_bytes(data, "obj", 1.0);
});
