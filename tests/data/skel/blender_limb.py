"""Export an armature-rigged tube with Blender's USD exporter: how tests/data/skel/limb_blender.usda was made.

Run with Blender's Python module (PyPI `bpy==5.0.1`, Python 3.11, a 374 MB wheel, in its own venv):
    python blender_limb.py limb_blender.usda
A cylinder along +X (8 sides, 10 cuts), an armature of three bones (upper, fore, hand) parented with automatic
weights, six keyframes bending the elbow and the wrist; exported with the armature and its animation.
"""
import math
import sys

import bpy

out = sys.argv[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.frame_start, scene.frame_end = 1, 6
# A tube along +X: a cylinder with many rings.
bpy.ops.mesh.primitive_cylinder_add(vertices=8, radius=0.3, depth=3.0, location=(1.5, 0, 0), rotation=(0, math.pi / 2, 0))
tube = bpy.context.active_object
tube.name = "Tube"
bpy.ops.object.mode_set(mode="EDIT")
bpy.ops.mesh.select_all(action="SELECT")
bpy.ops.mesh.subdivide(number_cuts=10)
bpy.ops.object.mode_set(mode="OBJECT")
bpy.ops.object.transform_apply(location=True, rotation=True, scale=True)
# An armature of three bones along +X.
bpy.ops.object.armature_add(location=(0, 0, 0))
arm = bpy.context.active_object
arm.name = "Rig"
bpy.ops.object.mode_set(mode="EDIT")
eb = arm.data.edit_bones
root = eb[0]
root.name = "upper"
root.head, root.tail = (0, 0, 0), (1.5, 0, 0)
fore = eb.new("fore")
fore.head, fore.tail, fore.parent, fore.use_connect = (1.5, 0, 0), (2.5, 0, 0), root, True
hand = eb.new("hand")
hand.head, hand.tail, hand.parent, hand.use_connect = (2.5, 0, 0), (3.0, 0, 0), fore, True
bpy.ops.object.mode_set(mode="OBJECT")
# Parent with automatic weights (smooth blends around the joints).
bpy.ops.object.select_all(action="DESELECT")
tube.select_set(True)
arm.select_set(True)
bpy.context.view_layer.objects.active = arm
bpy.ops.object.parent_set(type="ARMATURE_AUTO")
# Animate: bend the elbow and the wrist over six frames.
bpy.ops.object.mode_set(mode="POSE")
for f in range(1, 7):
    scene.frame_set(f)
    for name, axis, deg in (("upper", 2, 4.0), ("fore", 2, 15.0), ("hand", 0, -10.0)):
        pb = arm.pose.bones[name]
        pb.rotation_mode = "XYZ"
        e = [0.0, 0.0, 0.0]
        e[axis] = math.radians(deg * (f - 1))
        pb.rotation_euler = e
        pb.keyframe_insert("rotation_euler", frame=f)
bpy.ops.object.mode_set(mode="OBJECT")
bpy.ops.wm.usd_export(filepath=out, export_animation=True, export_armatures=True, export_normals=False,
                      export_materials=False, export_uvmaps=False)
print("exported", out, bpy.app.version_string)
