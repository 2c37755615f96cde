//! `.npz` archives and `.npy` arrays: [`hierrel_fuzz::npz`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hierrel_fuzz::npz(data));
