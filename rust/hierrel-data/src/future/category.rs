//! 3D-FUTURE category strings → hierrel classes (ATISS's tables, per room type).

use hierrel_scene::RoomType;

/// Normalises a 3D-FUTURE category: lower case, single spaces, `" / "` → `"/"`.
pub fn normalize_category(raw: &str) -> String {
    let lower = raw.trim().to_lowercase();
    let single: Vec<&str> = lower.split_whitespace().collect();
    single.join(" ").replace(" / ", "/").replace("/ ", "/").replace(" /", "/")
}

/// Spellings that differ between 3D-FUTURE releases, mapped to the ATISS key.
fn canonical_category(norm: &str) -> &str {
    match norm {
        "sideboard/side cabinet/console" => "sideboard/side cabinet/console table",
        "three-seat/multi-person sofa" => "three-seat/multi-seat sofa",
        "lounge chair/book-chair/computer chair" => "lounge chair/cafe chair/office chair",
        "two-seat sofa" => "loveseat sofa",
        other => other,
    }
}

/// Maps a raw 3D-FUTURE category to the room type's class (ATISS's tables, with the
/// spellings of other 3D-FUTURE releases mapped to ATISS's, e.g. "two-seat sofa" →
/// "loveseat sofa"); `None` for categories the room type does not use (they are
/// dropped, as in ATISS).
pub fn category_to_class(room: RoomType, raw: &str) -> Option<&'static str> {
    let norm = normalize_category(raw);
    let key = canonical_category(&norm);
    let class = match room {
        RoomType::Bedroom => match key {
            "desk" => "desk",
            "nightstand" => "nightstand",
            "king-size bed" => "double_bed",
            "single bed" => "single_bed",
            "kids bed" => "kids_bed",
            "ceiling lamp" => "ceiling_lamp",
            "pendant lamp" => "pendant_lamp",
            "bookcase/jewelry armoire" => "bookshelf",
            "tv stand" => "tv_stand",
            "wardrobe" => "wardrobe",
            "lounge chair/cafe chair/office chair" | "dining chair" | "classic chinese chair" => "chair",
            "armchair" => "armchair",
            "dressing table" => "dressing_table",
            "dressing chair" => "dressing_chair",
            "corner/side table" | "dining table" | "round end table" => "table",
            "drawer chest/corner cabinet" | "sideboard/side cabinet/console table" => "cabinet",
            "children cabinet" => "children_cabinet",
            "shelf" => "shelf",
            "footstool/sofastool/bed end stool/stool" => "stool",
            "coffee table" => "coffee_table",
            "loveseat sofa" | "three-seat/multi-seat sofa" | "l-shaped sofa" | "lazy sofa" | "chaise longue sofa" => {
                "sofa"
            }
            _ => return None,
        },
        RoomType::LivingRoom | RoomType::DiningRoom => match key {
            "bookcase/jewelry armoire" => "bookshelf",
            "desk" => "desk",
            "pendant lamp" => "pendant_lamp",
            "ceiling lamp" => "ceiling_lamp",
            "lounge chair/cafe chair/office chair" => "lounge_chair",
            "dining chair" => "dining_chair",
            "dining table" => "dining_table",
            "corner/side table" => "corner_side_table",
            "classic chinese chair" => "chinese_chair",
            "armchair" => "armchair",
            "shelf" => "shelf",
            "sideboard/side cabinet/console table" => "console_table",
            "footstool/sofastool/bed end stool/stool" | "barstool" => "stool",
            "round end table" => "round_end_table",
            "loveseat sofa" => "loveseat_sofa",
            "drawer chest/corner cabinet" | "children cabinet" => "cabinet",
            "wardrobe" => "wardrobe",
            "three-seat/multi-seat sofa" => "multi_seat_sofa",
            "wine cabinet" => "wine_cabinet",
            "coffee table" => "coffee_table",
            "lazy sofa" => "lazy_sofa",
            "chaise longue sofa" => "chaise_longue_sofa",
            "l-shaped sofa" => "l_shaped_sofa",
            "tv stand" => "tv_stand",
            _ => return None,
        },
    };
    Some(class)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_spellings() {
        assert_eq!(
            normalize_category("Lounge Chair / Cafe Chair / Office Chair"),
            "lounge chair/cafe chair/office chair"
        );
        assert_eq!(normalize_category("  King-size   Bed "), "king-size bed");
        assert_eq!(category_to_class(RoomType::Bedroom, "King-size Bed"), Some("double_bed"));
        assert_eq!(category_to_class(RoomType::Bedroom, "armchair"), Some("armchair"));
        assert_eq!(
            category_to_class(RoomType::LivingRoom, "Sideboard / Side Cabinet / Console"),
            Some("console_table")
        );
        assert_eq!(category_to_class(RoomType::LivingRoom, "Barstool"), Some("stool"));
        assert_eq!(category_to_class(RoomType::Bedroom, "Barstool"), None);
        assert_eq!(category_to_class(RoomType::LivingRoom, "Floor Lamp"), None);
    }
}
