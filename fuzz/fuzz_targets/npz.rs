//! `.npz` archives and `.npy` arrays: any bytes give arrays or an error.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let _ = hierrel_data::npz::parse_npy(data, "fuzz");
    let _ = hierrel_data::npz::read_npz_bytes(data, Path::new("fuzz.npz"));
});
