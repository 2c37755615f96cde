//! Object assembly: a checked room's furniture children → hierrel scene objects.
//! Each object is its model's local box (from `raw_model.obj`) × the child's
//! scale, turned by `yaw = 2·atan2(q_y, q_w)` about the vertical axis, moved to the
//! child's `pos` and expressed relative to the floor's bounding-box centre; the
//! floor triangles become the room's floor polygons.

use super::library::FutureLibrary;
use super::rules::Checked;
use super::schema::RoomParts;
use super::{ImportReport, Reject, RejectKind, HEIGHT_RANGE};
use hierrel_scene::{FeatureSource, FloorPlan, RoomType, Scene, SceneObject};

/// Builds the scene of a room that passed [`super::rules::check_room`]: its boxes
/// (a model without a box, a zero-size box, or corners outside [`HEIGHT_RANGE`]
/// reject the room), its floor polygons, its DiffuScene latents (zero where a
/// model has none, counted in the report), then the scene checks.
pub(super) fn build_room(
    id: &str,
    parts: &RoomParts,
    checked: Checked,
    room: RoomType,
    lib: &mut FutureLibrary,
    report: &mut ImportReport,
) -> Result<Scene, Reject> {
    let n = parts.furniture.len();
    let Checked { classes, center, split } = checked;
    let mut objects = Vec::with_capacity(n);
    let (mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut missing_latent = 0;
    for (c, class) in parts.furniture.iter().zip(&classes) {
        let (bmin, bmax) = lib.bounds(c.jid).map_err(|e| {
            // One report per broken model file, however many objects use it.
            let file = lib.root.join(c.jid);
            if !report.bad_files.iter().any(|(f, _)| *f == file) {
                report.bad_files.push((file, e.clone()));
            }
            (RejectKind::MissingModel, format!("furniture '{}' (model '{}') has no box: {e}", c.uid, c.jid))
        })?;
        let (pos, rot, scale) = (c.pos, c.rot, c.scale);
        let half = [0, 1, 2].map(|k| (bmax[k] - bmin[k]) * 0.5 * scale[k]);
        if half.iter().any(|h| *h <= 0.0) {
            return Err((RejectKind::DegenerateBox, format!("furniture '{}' ({}) has a zero-size box", c.uid, c.jid)));
        }
        let local_c = [0, 1, 2].map(|k| (bmax[k] + bmin[k]) * 0.5 * scale[k]);
        let yaw = hierrel_scene::geometry::wrap_angle(2.0 * rot[1].atan2(rot[3]));
        let (s, co) = yaw.sin_cos();
        let world =
            [pos[0] + co * local_c[0] + s * local_c[2], pos[1] + local_c[1], pos[2] - s * local_c[0] + co * local_c[2]];
        y_lo = y_lo.min(world[1] - half[1]);
        y_hi = y_hi.max(world[1] + half[1]);
        let feature = lib.latent(c.jid);
        if feature.is_none() {
            missing_latent += 1;
        }
        objects.push(SceneObject {
            class: class.to_string(),
            size: half.map(|h| h as f32),
            position: [0, 1, 2].map(|k| (world[k] - center[k]) as f32),
            yaw: yaw as f32,
            feature: feature.unwrap_or([0.0; 32]),
            model_id: Some(c.jid.to_string()),
        });
    }
    if y_lo < HEIGHT_RANGE.0 || y_hi > HEIGHT_RANGE.1 {
        return Err((
            RejectKind::Height,
            format!("box corners at heights {y_lo:.3}..{y_hi:.3} m, outside {}..{} m", HEIGHT_RANGE.0, HEIGHT_RANGE.1),
        ));
    }
    let polygons = parts
        .floors
        .iter()
        .flat_map(|f| {
            f.faces
                .iter()
                .map(|t| t.map(|i| [(f.xyz[i][0] - center[0]) as f32, (f.xyz[i][2] - center[2]) as f32]).to_vec())
        })
        .collect();
    let scene = Scene {
        id: id.to_string(),
        room_type: room,
        floor: FloorPlan { polygons },
        doors: vec![],
        ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
        objects,
        feature_source: if missing_latent == 0 { FeatureSource::DiffusceneLatent } else { FeatureSource::Zero },
        split,
    };
    scene.validate().map_err(|e| (RejectKind::Invalid, format!("field '{}': expected {}", e.field, e.expected)))?;
    report.objects_without_latent += missing_latent;
    Ok(scene)
}
