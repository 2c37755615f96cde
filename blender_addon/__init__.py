"""HierRel for Blender: furnish rooms in the viewport with hierrel's layout diffusion
models (sidebar > HierRel). Generation runs in the `hierrel` worker process, never
inside Blender; see docs/blender.md."""

import bpy

from . import operators

ROOMS = [
    ("bedroom", "Bedroom", "Bedroom models (21 classes, up to 12 objects)"),
    ("livingroom", "Living room", "Living-room models (24 classes, up to 21 objects)"),
    ("diningroom", "Dining room", "Dining-room models (24 classes, up to 21 objects)"),
]


class HierrelPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    worker_path: bpy.props.StringProperty(
        name="Worker",
        description="The hierrel executable (empty: $HIERREL_BIN, the source tree's target/release/hierrel, or PATH)",
        subtype="FILE_PATH",
    )
    library_path: bpy.props.StringProperty(
        name="Mesh library",
        description="A furniture library folder (index.json) or empty for the built-in procedural library",
        subtype="DIR_PATH",
    )

    def draw(self, context):
        self.layout.prop(self, "worker_path")
        self.layout.prop(self, "library_path")


class HierrelSettings(bpy.types.PropertyGroup):
    room_type: bpy.props.EnumProperty(name="Room", items=ROOMS, default="bedroom")
    model: bpy.props.StringProperty(
        name="Model",
        description="A model folder or shipped model name; empty: <room>-floor with a floor, else <room>-uncond",
    )
    seed: bpy.props.IntProperty(name="Seed", default=0, min=0)
    candidates: bpy.props.IntProperty(name="Candidates", description="Rooms generated side by side", default=1, min=1, max=16)
    sampler: bpy.props.EnumProperty(
        name="Sampler",
        items=[("ddim", "DDIM", "Respaced sampling (fast)"), ("ddpm", "DDPM", "All 1000 steps (the paper's)")],
        default="ddim",
    )
    steps: bpy.props.IntProperty(name="Steps", description="DDIM steps", default=50, min=1, max=1000)
    physical: bpy.props.BoolProperty(
        name="Keep physical",
        description="Guide sampling away from collisions, walls and door zones, then settle what is left "
        "(off: the network's raw samples)",
        default=True,
    )
    guidance_weight: bpy.props.FloatProperty(
        name="Guidance weight",
        description="Weight of the collision, floor and door penalties (0: no guidance, only the settle step)",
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


CLASSES = (HierrelPreferences, HierrelSettings, HIERREL_PT_panel, *operators.CLASSES)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.hierrel = bpy.props.PointerProperty(type=HierrelSettings)


def unregister():
    del bpy.types.Scene.hierrel
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
