//! Where a stage's rooms come from: a data folder or scene file on disk, or the
//! built-in generator with its seed and the shape variants its objects are built
//! from. `data synth` writes what [`DataSource::load`] gives, training takes
//! [`DataSource::training_rooms`], and evaluation reads its reference set through it.

use crate::synth::{self, ShapeVariants, SynthConfig};
use crate::DataError;
use hierrel_scene::{RoomType, Scene, SceneSet, Split};
use std::path::PathBuf;

/// A source of rooms.
#[derive(Debug, Clone)]
pub enum DataSource {
    /// A scene file, a scene-set file, or a data-set folder (`scenes.json`, or one
    /// JSON file per room).
    Folder(PathBuf),
    /// The procedural generator. With `variants`, every object is one of its class's
    /// variants (model id and shape feature); without, features are zero.
    Generator {
        /// The generator's settings: room type, count, seed, test share.
        config: SynthConfig,
        /// The shape variants objects are built from (`None`: zero features, no
        /// model ids).
        variants: Option<ShapeVariants>,
    },
}

impl DataSource {
    /// The generator with the procedural mesh library's variants
    /// ([`synth::procedural_variants`]) when `library_features`, zero features otherwise.
    pub fn generator(config: SynthConfig, library_features: bool) -> Self {
        let variants = library_features.then(|| synth::procedural_variants().clone());
        DataSource::Generator { config, variants }
    }

    /// Every room of the source (train and test), as a set.
    pub fn load(&self) -> Result<SceneSet, DataError> {
        match self {
            DataSource::Folder(path) => {
                let set_file = path.join(hierrel_scene::io::SCENE_SET_FILE);
                if set_file.is_file() {
                    return Ok(hierrel_scene::io::load_scene_set(&set_file)?);
                }
                if path.is_file() {
                    if let Ok(set) = hierrel_scene::io::load_scene_set(path) {
                        return Ok(set);
                    }
                }
                // One room per file, or a single scene file (its errors are reported there).
                let scenes = hierrel_scene::io::load_scenes(path)?;
                let Some(room_type) = scenes.first().map(|s| s.room_type) else {
                    return Err(DataError::Invalid(format!("{}: no rooms", path.display())));
                };
                Ok(SceneSet {
                    room_type,
                    feature_source: Default::default(),
                    provenance: path.display().to_string(),
                    scenes,
                })
            }
            DataSource::Generator { config, variants } => {
                let table = crate::future::shipped_extent_table()?;
                synth::synthesize_with(config, &table, variants.as_ref()).map_err(DataError::Invalid)
            }
        }
    }

    /// The rooms a model of `room` trains on: the source's non-test rooms of that
    /// type, each with its objects in the canonical slot order
    /// ([`crate::dataset::canonical_order`]) whatever order the source lists them in.
    pub fn training_rooms(&self, room: RoomType) -> Result<Vec<Scene>, DataError> {
        let (train, _) = self.split_rooms(room)?;
        if train.is_empty() {
            return Err(DataError::Invalid(format!("{}: no {room} training rooms (non-test) found", self.describe())));
        }
        Ok(train)
    }

    /// The source's held-out rooms of type `room` (split `test`), in the canonical slot
    /// order as [`DataSource::training_rooms`] gives them; empty when none is held out.
    pub fn test_rooms(&self, room: RoomType) -> Result<Vec<Scene>, DataError> {
        Ok(self.split_rooms(room)?.1)
    }

    /// The rooms of type `room`, canonicalised, from one load of the source: those not
    /// held out (training) and the held-out (test) ones, either possibly empty.
    pub fn split_rooms(&self, room: RoomType) -> Result<(Vec<Scene>, Vec<Scene>), DataError> {
        let (mut test, mut train): (Vec<Scene>, Vec<Scene>) =
            self.load()?.scenes.into_iter().filter(|s| s.room_type == room).partition(|s| s.split == Some(Split::Test));
        train.iter_mut().chain(test.iter_mut()).for_each(crate::dataset::canonicalize);
        Ok((train, test))
    }

    /// A short description for messages: the path, or the generator's settings.
    pub fn describe(&self) -> String {
        match self {
            DataSource::Folder(p) => p.display().to_string(),
            DataSource::Generator { config, variants } => format!(
                "the generator ({} rooms, {} rooms, seed {}, {} features)",
                config.count,
                config.room,
                config.seed,
                if variants.is_some() { "mesh-library" } else { "zero" }
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn generator(count: usize, library: bool) -> DataSource {
        DataSource::generator(SynthConfig { room: RoomType::Bedroom, count, seed: 4, test_fraction: 0.25 }, library)
    }

    #[test]
    fn the_generator_and_its_saved_folder_give_the_same_training_rooms() {
        let src = generator(12, true);
        let set = src.load().expect("synth");
        assert_eq!(set.scenes.len(), 12);
        assert!(set.scenes.iter().flat_map(|s| &s.objects).all(|o| o.model_id.is_some()));
        let dir = std::env::temp_dir().join(format!("hierrel-source-{}", std::process::id()));
        let path = dir.join(hierrel_scene::io::SCENE_SET_FILE);
        hierrel_scene::io::save_scene_set(&path, &set).expect("save");
        let from_disk = DataSource::Folder(dir.clone()).training_rooms(RoomType::Bedroom).expect("folder");
        let generated = src.training_rooms(RoomType::Bedroom).expect("generator");
        assert_eq!(from_disk, generated);
        assert_eq!(generated.len(), 9, "the test quarter is held out");
        let held_out = src.test_rooms(RoomType::Bedroom).expect("test rooms");
        assert_eq!(held_out.len(), 3);
        assert!(held_out.iter().all(|s| s.split == Some(Split::Test) && !generated.iter().any(|g| g.id == s.id)));
        assert!(src.test_rooms(RoomType::LivingRoom).expect("none").is_empty());
        for s in &generated {
            assert_eq!(crate::dataset::canonical_order(&s.objects), (0..s.objects.len()).collect::<Vec<_>>());
        }
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn zero_features_and_errors_name_the_source() {
        let set = generator(3, false).load().expect("synth");
        assert!(set.scenes.iter().flat_map(|s| &s.objects).all(|o| o.feature == [0.0; 32] && o.model_id.is_none()));
        let e = generator(4, false).training_rooms(RoomType::LivingRoom).expect_err("no living rooms");
        assert!(e.to_string().contains("no livingroom training rooms") && e.to_string().contains("seed 4"), "{e}");
        let missing = DataSource::Folder(PathBuf::from("/nonexistent/rooms")).load().expect_err("missing");
        assert!(missing.to_string().contains("/nonexistent/rooms"), "{missing}");
        let e = DataSource::Generator {
            config: SynthConfig { room: RoomType::Bedroom, count: 0, seed: 0, test_fraction: 0.2 },
            variants: None,
        }
        .load()
        .expect_err("no rooms");
        assert!(e.to_string().contains("count"), "{e}");
    }
}
