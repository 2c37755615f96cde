//! Safetensors headers: [`hierrel_fuzz::safetensors`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hierrel_fuzz::safetensors(data));
