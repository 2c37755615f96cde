//! 3D-FUTURE `raw_model.obj`: [`hierrel_fuzz::obj`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hierrel_fuzz::obj(data));
