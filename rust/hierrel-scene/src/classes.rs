//! Room types and their fixed object-class lists (the ATISS/DiffuScene lists).

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The three room types of the paper's experiments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RoomType {
    /// Bedrooms (`bedroom`): the 21 classes of [`BEDROOM_CLASSES`], at most 12 objects.
    Bedroom,
    /// Living rooms (`livingroom`): the 24 classes of [`LIVING_DINING_CLASSES`], at
    /// most 21 objects.
    #[serde(rename = "livingroom")]
    LivingRoom,
    /// Dining rooms (`diningroom`): the same 24 classes as living rooms, at most 21
    /// objects.
    #[serde(rename = "diningroom")]
    DiningRoom,
}

/// Bedroom classes (21), alphabetical as in ATISS/DiffuScene.
pub const BEDROOM_CLASSES: [&str; 21] = [
    "armchair",
    "bookshelf",
    "cabinet",
    "ceiling_lamp",
    "chair",
    "children_cabinet",
    "coffee_table",
    "desk",
    "double_bed",
    "dressing_chair",
    "dressing_table",
    "kids_bed",
    "nightstand",
    "pendant_lamp",
    "shelf",
    "single_bed",
    "sofa",
    "stool",
    "table",
    "tv_stand",
    "wardrobe",
];

/// Living- and dining-room classes (24), alphabetical as in ATISS/DiffuScene.
pub const LIVING_DINING_CLASSES: [&str; 24] = [
    "armchair",
    "bookshelf",
    "cabinet",
    "ceiling_lamp",
    "chaise_longue_sofa",
    "chinese_chair",
    "coffee_table",
    "console_table",
    "corner_side_table",
    "desk",
    "dining_chair",
    "dining_table",
    "l_shaped_sofa",
    "lazy_sofa",
    "lounge_chair",
    "loveseat_sofa",
    "multi_seat_sofa",
    "pendant_lamp",
    "round_end_table",
    "shelf",
    "stool",
    "tv_stand",
    "wardrobe",
    "wine_cabinet",
];

impl RoomType {
    /// Every room type, in declaration order: bedroom, living room, dining room.
    pub const ALL: [RoomType; 3] = [RoomType::Bedroom, RoomType::LivingRoom, RoomType::DiningRoom];

    /// The command-line and JSON name: `bedroom`, `livingroom`, `diningroom`.
    pub fn name(self) -> &'static str {
        match self {
            RoomType::Bedroom => "bedroom",
            RoomType::LivingRoom => "livingroom",
            RoomType::DiningRoom => "diningroom",
        }
    }

    /// The room type's object classes, alphabetical; the index is the class id.
    pub fn classes(self) -> &'static [&'static str] {
        match self {
            RoomType::Bedroom => &BEDROOM_CLASSES,
            RoomType::LivingRoom | RoomType::DiningRoom => &LIVING_DINING_CLASSES,
        }
    }

    /// Index of `class` in [`RoomType::classes`], if it belongs to this room type.
    pub fn class_index(self, class: &str) -> Option<usize> {
        self.classes().iter().position(|c| *c == class)
    }

    /// Maximum objects per room (padded slots): 12 for bedrooms, 21 otherwise.
    pub fn max_objects(self) -> usize {
        match self {
            RoomType::Bedroom => 12,
            _ => 21,
        }
    }

    /// ATISS limit on the floor plan's bounding box, metres per side.
    pub fn max_floor_extent(self) -> f64 {
        match self {
            RoomType::Bedroom => 6.0,
            _ => 12.0,
        }
    }

    /// Smallest side of a floor plan's bounding box the models are offered, metres: a
    /// little under the smallest floor of the room type's data (2.9 m bedrooms, 3.0 m
    /// dining, 3.6 m living rooms), so a floor of a size the model never saw (a 0.2 m
    /// mesh picked by mistake) is refused instead of furnished outside its walls.
    pub fn min_floor_side(self) -> f64 {
        match self {
            RoomType::Bedroom => 2.0,
            _ => 2.5,
        }
    }

    /// `Err(what is wrong)` for a floor whose bounding box (`width` × `depth`, metres)
    /// lies outside [`Self::min_floor_side`] ..= [`Self::max_floor_extent`].
    pub fn check_floor_size(self, width: f64, depth: f64) -> Result<(), String> {
        let (lo, hi) = (self.min_floor_side(), self.max_floor_extent());
        let (short, long) = (width.min(depth), width.max(depth));
        if !(short >= lo && long <= hi) {
            return Err(format!(
                "the floor is {width:.2} × {depth:.2} m; a {self} floor must be at least {lo} m and at most {hi} m per side"
            ));
        }
        Ok(())
    }

    /// The name people read ("Living room").
    pub fn label(self) -> &'static str {
        match self {
            RoomType::Bedroom => "Bedroom",
            RoomType::LivingRoom => "Living room",
            RoomType::DiningRoom => "Dining room",
        }
    }

    /// Half-extent of the FID-protocol orthographic render, metres (±3.1 / ±6.2).
    pub fn render_half_extent(self) -> f64 {
        match self {
            RoomType::Bedroom => 3.1,
            _ => 6.2,
        }
    }
}

impl fmt::Display for RoomType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for RoomType {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().replace(['_', '-', ' '], "").as_str() {
            "bedroom" => Ok(RoomType::Bedroom),
            "livingroom" | "living" => Ok(RoomType::LivingRoom),
            "diningroom" | "dining" => Ok(RoomType::DiningRoom),
            _ => Err(format!("unknown room type '{s}': expected bedroom, livingroom or diningroom")),
        }
    }
}

/// All classes of all room types, in a fixed order: bedroom classes first, then the
/// living/dining classes not already listed. The order fixes each class's colour.
pub fn all_classes() -> Vec<&'static str> {
    let mut out: Vec<&'static str> = BEDROOM_CLASSES.to_vec();
    for c in LIVING_DINING_CLASSES {
        if !out.contains(&c) {
            out.push(c);
        }
    }
    out
}

/// The fixed render colour of a class (same in every room type and every render).
/// Unknown classes are drawn mid-grey.
pub fn class_color(class: &str) -> [u8; 3] {
    match all_classes().iter().position(|c| *c == class) {
        Some(i) => PALETTE[i % PALETTE.len()],
        None => [128, 128, 128],
    }
}

/// 36 well-separated colours (one per class of [`all_classes`]); none is white or
/// near-white, so every object stands out on the FID renders' white background.
const PALETTE: [[u8; 3]; 36] = [
    [230, 25, 75],   // armchair
    [60, 180, 75],   // bookshelf
    [255, 180, 0],   // cabinet
    [0, 130, 200],   // ceiling_lamp
    [245, 130, 48],  // chair
    [145, 30, 180],  // children_cabinet
    [70, 210, 210],  // coffee_table
    [240, 50, 230],  // desk
    [150, 190, 20],  // double_bed
    [250, 140, 160], // dressing_chair
    [0, 128, 128],   // dressing_table
    [180, 140, 240], // kids_bed
    [170, 110, 40],  // nightstand
    [210, 200, 90],  // pendant_lamp
    [128, 0, 0],     // shelf
    [110, 220, 150], // single_bed
    [128, 128, 0],   // sofa
    [220, 170, 130], // stool
    [0, 0, 128],     // table
    [90, 90, 90],    // tv_stand
    [40, 80, 40],    // wardrobe
    [200, 60, 20],   // chaise_longue_sofa
    [100, 40, 100],  // chinese_chair
    [20, 160, 110],  // console_table
    [180, 20, 120],  // corner_side_table
    [255, 110, 90],  // dining_chair
    [60, 60, 200],   // dining_table
    [160, 90, 0],    // l_shaped_sofa
    [120, 170, 230], // lazy_sofa
    [190, 100, 200], // lounge_chair
    [0, 90, 160],    // loveseat_sofa
    [215, 80, 80],   // multi_seat_sofa
    [100, 130, 60],  // round_end_table
    [130, 80, 60],   // wine_cabinet
    [50, 50, 50],    // spare
    [200, 200, 0],   // spare
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_lists_are_sorted_and_sized() {
        for rt in RoomType::ALL {
            let c = rt.classes();
            let mut s = c.to_vec();
            s.sort();
            assert_eq!(s, c, "{rt} classes not alphabetical");
        }
        assert_eq!(RoomType::Bedroom.classes().len(), 21);
        assert_eq!(RoomType::LivingRoom.classes().len(), 24);
    }

    #[test]
    fn colours_are_distinct() {
        let all = all_classes();
        assert_eq!(all.len(), 34);
        let mut cols: Vec<[u8; 3]> = all.iter().map(|c| class_color(c)).collect();
        cols.sort();
        cols.dedup();
        assert_eq!(cols.len(), all.len());
    }

    #[test]
    fn room_type_parses() {
        assert_eq!("LivingRoom".parse::<RoomType>(), Ok(RoomType::LivingRoom));
        assert_eq!("dining".parse::<RoomType>(), Ok(RoomType::DiningRoom));
        assert!("kitchen".parse::<RoomType>().unwrap_err().contains("kitchen"));
    }
}
