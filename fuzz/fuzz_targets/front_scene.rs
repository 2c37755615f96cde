//! 3D-FRONT scene JSON: any text gives rooms or an error, never a panic.
#![no_main]
use hierrel_data::front::{import_scene_text, FutureLibrary, ImportReport};
use hierrel_scene::RoomType;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let mut lib = FutureLibrary::empty(Path::new("/nonexistent-3d-future"));
    for room in RoomType::ALL {
        let mut report = ImportReport::default();
        let _ = import_scene_text(Path::new("fuzz.json"), text, room, &mut lib, &mut report);
    }
});
