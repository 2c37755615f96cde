//! Model cards (`model.json`): [`hierrel_fuzz::model_card`].
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hierrel_fuzz::model_card(data));
