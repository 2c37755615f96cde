//! ATISS's room rules: the room-type match, the object-count, scale and height
//! limits, and the filter chain a parsed room goes through before its boxes are
//! built (the order of the checks is the order of [`RejectKind`]).

use super::library::FutureLibrary;
use super::schema::RoomParts;
use super::{ImportOptions, Reject, RejectKind};
use crate::future::category_to_class;
use hierrel_scene::{RoomType, Split};

/// Does a 3D-FRONT room type string belong to `room`? ATISS's rule: the lower-cased
/// type contains "bed", "living" or "dining" (so `KidsRoom`, `ElderlyRoom` and
/// `NannyRoom` are no bedrooms, and `LivingDiningRoom` is both a living and a dining
/// room).
pub fn room_type_matches(room: RoomType, front_type: &str) -> bool {
    let t = front_type.to_lowercase();
    t.contains(match room {
        RoomType::Bedroom => "bed",
        RoomType::LivingRoom => "living",
        RoomType::DiningRoom => "dining",
    })
}

/// Fewest objects of a kept room (ATISS `at_least_boxes(3)`).
pub const MIN_OBJECTS: usize = 3;

/// Most objects of a kept room (ATISS `at_most_boxes`): 13 in bedrooms, 21 in living
/// and dining rooms. (The bedroom slot layout, [`RoomType::max_objects`], holds 12.)
pub fn max_objects(room: RoomType) -> usize {
    match room {
        RoomType::Bedroom => 13,
        _ => 21,
    }
}

/// Scales a valid furniture child may have, per axis (outside: the room is dropped).
pub const SCALE_RANGE: (f64, f64) = (1e-5, 5.0);

/// Heights every box corner of a kept room lies within, metres (ATISS
/// `room_larger_than_along_axis(-0.005)` and `room_smaller_than_along_axis(4.0)`).
pub const HEIGHT_RANGE: (f64, f64) = (-0.005, 4.0);

/// What the filter chain found out about a room that passed it.
pub(super) struct Checked {
    /// The hierrel class of each valid furniture child, in child order.
    pub(super) classes: Vec<&'static str>,
    /// Centre of the bounding box of the room's floor vertices (x, y, z), metres in
    /// 3D-FRONT's frame: the room's objects and floor are expressed relative to it.
    pub(super) center: [f64; 3],
    /// The room's split from `--splits` (`None`: no split file given).
    pub(super) split: Option<Split>,
}

/// ATISS's filter chain on a room made by the parse stage, up to the split: object
/// count, categories, `--invalid-rooms`, `--blacklist`, a bed in bedrooms, the floor
/// and its size, `--splits`. The first failed check rejects the room.
pub(super) fn check_room(
    id: &str,
    inst: &str,
    parts: &RoomParts,
    room: RoomType,
    lib: &FutureLibrary,
    opts: &ImportOptions,
) -> Result<Checked, Reject> {
    let n = parts.furniture.len();
    if !(MIN_OBJECTS..=max_objects(room)).contains(&n) {
        return Err((RejectKind::ObjectCount, format!("{n} objects, outside {MIN_OBJECTS}..={}", max_objects(room))));
    }
    let mut classes = Vec::with_capacity(n);
    for f in &parts.furniture {
        let class = match lib.category(f.jid) {
            None => Err(format!("furniture '{}' is model '{}', which model_info.json does not list", f.uid, f.jid)),
            Some(None) => Err(format!("furniture '{}' (model '{}') has a null category", f.uid, f.jid)),
            Some(Some(cat)) => category_to_class(room, cat)
                .ok_or_else(|| format!("furniture '{}' (model '{}') is a '{cat}', no {room} class", f.uid, f.jid)),
        };
        classes.push(class.map_err(|e| (RejectKind::UnmappedCategory, e))?);
    }
    if opts.invalid_rooms.as_ref().is_some_and(|l| l.contains(inst) || l.contains(id)) {
        return Err((RejectKind::InvalidRoom, format!("'{inst}' is listed as an invalid room")));
    }
    if let Some(f) = opts.blacklist.as_ref().and_then(|l| parts.furniture.iter().find(|f| l.contains(f.jid))) {
        return Err((
            RejectKind::Blacklisted,
            format!("furniture '{}' is model '{}', which is blacklisted", f.uid, f.jid),
        ));
    }
    if room == RoomType::Bedroom && !classes.iter().any(|c| matches!(*c, "double_bed" | "single_bed" | "kids_bed")) {
        return Err((RejectKind::NoBed, "no bed".into()));
    }
    // The floor: every vertex of the room's Floor meshes (ATISS's floor_plan_bbox).
    if parts.floors.iter().all(|f| f.faces.is_empty()) {
        return Err((RejectKind::NoFloor, "no Floor mesh".into()));
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in parts.floors.iter().flat_map(|f| &f.xyz) {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let lim = room.max_floor_extent();
    let (ex, ez) = (hi[0] - lo[0], hi[2] - lo[2]);
    if ex > lim || ez > lim {
        return Err((RejectKind::FloorSize, format!("floor {ex:.2} x {ez:.2} m exceeds the {lim} x {lim} m limit")));
    }
    let center = [0, 1, 2].map(|k| (lo[k] + hi[k]) * 0.5);
    let split = match &opts.splits {
        Some(t) => Some(t.get(inst, id).ok_or((RejectKind::NotInSplit, format!("'{inst}' is not in the split file")))?),
        None => None,
    };
    Ok(Checked { classes, center, split })
}
