//! Any file contents through the trajectory reader (HDF5 itself, then the H5MD layout).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("dem-fuzz-{}.h5", std::process::id()));
    if std::fs::write(&path, data).is_ok() {
        let _ = dem_core::output::read_frame(&path, 0);
    }
});
