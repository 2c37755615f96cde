//! 3D-FUTURE `model_info.json`: [`hierrel_fuzz::model_info`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hierrel_fuzz::model_info(data));
