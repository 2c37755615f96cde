//! 3D-FRONT scene JSON: [`hierrel_fuzz::front_scene`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hierrel_fuzz::front_scene(data));
