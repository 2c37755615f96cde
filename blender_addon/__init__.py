"""HierRel for Blender: furnish rooms in the viewport with hierrel's layout diffusion
models (sidebar > HierRel). Generation runs in the `hierrel serve` engine, one per
Blender session, never inside Blender; see docs/blender.md."""

import atexit
import json
from pathlib import Path

import bpy

from . import backend, operators

# The room types as `hierrel data palette` writes them (class_colors.json).
_PALETTE = json.loads((Path(__file__).parent / "class_colors.json").read_text())
ROOMS = [
    (name, r["label"], f"{r['label']} models ({len(_PALETTE['rooms'][name])} classes, up to {r['max_objects']} objects by default)")
    for name, r in sorted(_PALETTE["room_info"].items(), key=lambda kv: kv[1]["order"])
]


def _engine_path_changed(self, context):
    operators.ENGINE_STATUS.clear()


class HierrelPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    engine_path: bpy.props.StringProperty(
        name="Engine",
        description="The hierrel executable; empty: $HIERREL_BIN, an installed hierrel Python package's, "
        "the source tree's target/release/hierrel, or hierrel on PATH",
        subtype="FILE_PATH",
        update=_engine_path_changed,
    )
    library_path: bpy.props.StringProperty(
        name="Mesh library",
        description="A furniture library folder (index.json) or empty for the built-in procedural library",
        subtype="DIR_PATH",
    )

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "engine_path")
        box = layout.box()
        status = operators.ENGINE_STATUS
        if not status:
            try:
                status = {"found": True, "path": str(backend.find_binary(self.engine_path))}
            except backend.BackendError as e:
                status = {"found": False, "error": str(e)}
        row = box.row()
        if status.get("found"):
            row.label(text=f"Engine: {status.get('path', '')}", icon="CHECKMARK")
        else:
            row.label(text="Engine not found", icon="ERROR")
        row.operator("hierrel.check_engine", text="Check")
        if status.get("version"):
            box.label(text=f"Version {status['version']} (protocol {status.get('protocol')})")
        elif "error" in status:
            for line in str(status["error"]).splitlines()[:6]:
                box.label(text=line)
        else:
            box.label(text="Version: press Check to start the engine and ask")
        layout.prop(self, "library_path")


class HierrelSettings(bpy.types.PropertyGroup):
    # Sampler, steps, seed and candidates start at the engine's defaults, read from its
    # request schema (request.schema.json), never retyped here.
    room_type: bpy.props.EnumProperty(name="Room", items=ROOMS, default="bedroom")
    model: bpy.props.StringProperty(
        name="Model",
        description="A model folder or shipped model name; empty: <room>-floor with a floor, else <room>-uncond",
    )
    seed: bpy.props.IntProperty(
        name="Seed", default=backend.schema_default("seed"), min=backend.schema_field("seed").get("minimum", 0)
    )
    candidates: bpy.props.IntProperty(
        name="Candidates",
        description="Rooms generated side by side",
        default=backend.schema_default("count"),
        min=1,
        max=16,
    )
    sampler: bpy.props.EnumProperty(
        name="Sampler", items=backend.sampler_items(), default=backend.schema_default("sampler")
    )
    steps: bpy.props.IntProperty(
        name="Steps",
        description=backend.schema_field("steps").get("description", "DDIM steps"),
        default=backend.schema_default("steps"),
        min=backend.schema_field("steps").get("minimum", 1),
        max=backend.schema_field("steps").get("maximum", 100000),
        soft_max=1000,
    )
    physical: bpy.props.BoolProperty(
        name="Keep physical",
        description="Guide sampling away from collisions, walls and door zones, then settle what is left "
        "(off: the network's raw samples)",
        default=True,
    )
    guidance_weight: bpy.props.FloatProperty(
        name="Guidance weight",
        description="Weight of the collision, floor and door penalties (0: no guidance, only the settle step); "
        "sent only once changed (else the model's own weights)",
        default=1.0,
        min=0.0,
        soft_max=10.0,
    )


class HIERREL_PT_panel(bpy.types.Panel):
    bl_label = "HierRel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "HierRel"

    def draw(self, context):
        s = context.scene.hierrel
        col = self.layout.column()
        col.prop(s, "room_type")
        col.prop(s, "model")
        col.prop(s, "seed")
        col.prop(s, "candidates")
        row = col.row(align=True)
        row.prop(s, "sampler", text="")
        sub = row.row(align=True)
        sub.enabled = s.sampler == "ddim"
        sub.prop(s, "steps")
        row = col.row(align=True)
        row.prop(s, "physical")
        sub = row.row(align=True)
        sub.enabled = s.physical
        sub.prop(s, "guidance_weight", text="Weight")
        col.separator()
        col.operator("hierrel.generate", icon="HOME")
        obj = context.active_object
        if obj is not None and obj.type == "MESH" and obj.select_get() and obj.get("hierrel_index") is None:
            col.label(text=f"Floor plan: {obj.name}", icon="MESH_PLANE")
        row = col.row(align=True)
        row.operator("hierrel.rearrange", icon="ORIENTATION_GIMBAL")
        row.operator("hierrel.complete", icon="ADD")
        col.operator("hierrel.next_seed", icon="FILE_REFRESH")


CLASSES = (HierrelPreferences, HierrelSettings, HIERREL_PT_panel, *operators.CLASSES)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.hierrel = bpy.props.PointerProperty(type=HierrelSettings)
    # The engine goes with Blender (and with the add-on, in unregister).
    atexit.register(backend.stop_engine)


def unregister():
    atexit.unregister(backend.stop_engine)
    backend.stop_engine()
    operators.ENGINE_STATUS.clear()
    del bpy.types.Scene.hierrel
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
