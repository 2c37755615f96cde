//! Training configurations (TOML): [`hierrel_fuzz::train_config`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hierrel_fuzz::train_config(data));
