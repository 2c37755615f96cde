//! Triplet extraction on any valid scene: [`hierrel_fuzz::triplets`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hierrel_fuzz::triplets(data));
