//! ATISS/DiffuScene split CSVs (`<room id>,<train|val|test>` rows, no header), read
//! by `data import-front --splits` and `data import-atiss`, written beside an ATISS
//! export: one reader for both.

use crate::DataError;
use hierrel_scene::Split;
use std::collections::HashMap;
use std::path::Path;

/// The rooms of a split CSV and the split of each.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SplitTable {
    rooms: HashMap<String, Split>,
    /// Rows whose second field is not train, val or test (a header, ATISS's
    /// "overfit"): passed over, as ATISS's `CSVSplitsBuilder` passes them over.
    pub ignored_lines: usize,
}

impl SplitTable {
    /// The split of the room with this key.
    pub fn split_of(&self, key: &str) -> Option<Split> {
        self.rooms.get(key).copied()
    }

    /// The split of a 3D-FRONT room, by its `instanceid` or by its full id
    /// `<house file stem>_<instanceid>`.
    pub fn get(&self, instanceid: &str, room_id: &str) -> Option<Split> {
        self.split_of(instanceid).or_else(|| self.split_of(room_id))
    }

    /// Number of rooms listed with a train, val or test split.
    pub fn len(&self) -> usize {
        self.rooms.len()
    }

    /// Whether no room is listed (a parsed table never is: see [`parse_splits`]).
    pub fn is_empty(&self) -> bool {
        self.rooms.is_empty()
    }
}

/// The name a split has in the CSV.
pub fn split_name(s: Split) -> &'static str {
    match s {
        Split::Train => "train",
        Split::Val => "val",
        Split::Test => "test",
    }
}

/// Parses a split CSV (see [`SplitTable`]). A row of one field, a room listed in two
/// different splits, and a file with no split row are errors naming the line.
pub fn parse_splits(text: &str, path: &Path) -> Result<SplitTable, DataError> {
    let mut t = SplitTable::default();
    let mut line_of: HashMap<String, usize> = HashMap::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f = crate::future::split_csv_line(line.trim_end_matches('\r'));
        let Some(split) = f.get(1) else {
            return Err(DataError::field(
                path,
                &format!("line {}", k + 1),
                &format!("two fields, room id,split; found {}", f.len()),
            ));
        };
        let split = match split.trim() {
            "train" => Split::Train,
            "val" => Split::Val,
            "test" => Split::Test,
            _ => {
                t.ignored_lines += 1;
                continue;
            }
        };
        let id = f[0].trim().to_string();
        if let Some(old) = t.rooms.insert(id.clone(), split) {
            if old != split {
                return Err(DataError::field(
                    path,
                    &format!("line {}", k + 1),
                    &format!(
                        "one split per room: '{id}' is {} on line {} and {} here",
                        split_name(old),
                        line_of[&id],
                        split_name(split)
                    ),
                ));
            }
        }
        line_of.entry(id).or_insert(k + 1);
    }
    if t.rooms.is_empty() {
        return Err(DataError::field(path, "(lines)", "lines '<room id>,<train|val|test>'"));
    }
    Ok(t)
}

/// Reads a split CSV (see [`parse_splits`]).
pub fn read_splits(path: &Path) -> Result<SplitTable, DataError> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    parse_splits(&text, path)
}
