//! Any bytes through the STL loader (binary and ASCII).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = dem_core::walls::mesh::from_bytes(data, "stl", 1.0);
});
