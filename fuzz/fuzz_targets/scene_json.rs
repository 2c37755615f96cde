//! Scene and scene-set JSON: [`hierrel_fuzz::scene_json`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hierrel_fuzz::scene_json(data));
