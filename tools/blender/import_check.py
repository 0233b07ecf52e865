# Imports a morph .glb into Blender (headless) and checks that it arrives as a shape-key morph:
# one mesh, a "Basis" key plus one key per morph target with the glTF's target names, the basis at
# the source's bounding box and the last key at the target's (glTF's +Y up is Blender's +Z up).
#
#   blender -b --factory-startup --python-exit-code 1 --python tools/blender/import_check.py -- \
#       MORPH.glb SOURCE_BBOX TARGET_BBOX NAMES
#
# BBOX: "xmin,ymin,zmin,xmax,ymax,zmax" of the input mesh (its own axes); NAMES: comma-separated.
# Prints one JSON line; raises (exit code 1) when a check fails.
import json
import sys

import numpy

if not hasattr(numpy, "bool"):  # Blender 3.4's glTF importer still uses numpy.bool (removed in numpy 1.24)
    numpy.bool = bool

import bpy  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:]
glb, source_bbox, target_bbox, names = args[0], args[1], args[2], args[3].split(",")


def blender_box(text):
    x0, y0, z0, x1, y1, z1 = map(float, text.split(","))
    # glTF (x, y, z) -> Blender (x, -z, y)
    return [(x0, -z1, y0), (x1, -z0, y1)]


def box(block):
    co = numpy.empty(3 * len(block.data), dtype=numpy.float64)
    block.data.foreach_get("co", co)
    co = co.reshape(-1, 3)
    return [tuple(float(x) for x in co.min(axis=0)), tuple(float(x) for x in co.max(axis=0))]


def close(a, b, tol):
    return all(abs(a[i][k] - b[i][k]) <= tol for i in range(2) for k in range(3))


bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb)
meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
if len(meshes) != 1:
    raise RuntimeError(f"expected one mesh object, got {len(meshes)}")
obj = meshes[0]
keys = obj.data.shape_keys
if keys is None:
    raise RuntimeError("the mesh has no shape keys")
blocks = keys.key_blocks
got = [b.name for b in blocks]
if got != ["Basis"] + names:
    raise RuntimeError(f"shape keys {got}, expected {['Basis'] + names}")
basis = box(blocks[0])
last = box(blocks[-1])
diag = max(abs(x) for corner in basis for x in corner) + 1
result = {"vertices": len(obj.data.vertices), "shape_keys": got, "basis_box": basis, "last_box": last,
          "animation": bool(keys.animation_data and keys.animation_data.action)}
print("blender-check: " + json.dumps(result))
if not close(basis, blender_box(source_bbox), 1e-4 * diag):
    raise RuntimeError(f"the basis is not the source: {basis} vs {blender_box(source_bbox)}")
if not close(last, blender_box(target_bbox), 1e-4 * diag):
    raise RuntimeError(f"the last shape key is not the target: {last} vs {blender_box(target_bbox)}")
if not result["animation"]:
    raise RuntimeError("the shape keys have no animation")
