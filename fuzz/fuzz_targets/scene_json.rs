//! Scene and scene-set JSON: any text gives a scene or an error, never a panic;
//! a parsed scene renders and round-trips.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let p = Path::new("fuzz.json");
    if let Ok(scene) = hierrel_scene::io::scene_from_json(p, text) {
        let again = hierrel_scene::io::scene_to_json(&scene);
        let back = hierrel_scene::io::scene_from_json(p, &again).expect("round trip");
        assert_eq!(back.objects.len(), scene.objects.len());
        let _ = hierrel_scene::render::render_fid(&scene, 64);
        let _ = scene.collisions(1e-6);
    }
    let _ = hierrel_scene::io::scene_set_from_json(p, text);
});
