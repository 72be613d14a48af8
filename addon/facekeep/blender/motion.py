"""A LOD in motion: the posed original against the posed LOD (the same armature, the same
frames), face and body apart, and the joints where the LOD folds.

A rest-pose error never sees a knee or an elbow that kept too few triangles: it folds only
when the joint bends. The frames are the character's own action (POSES of them, evenly over
its range), or, for a rig without one, each of the POSES bones that carry the most of the
rig bent by BEND degrees in turn. Distances are from every original vertex, posed, to the
posed LOD's surface, over the model height (as the rest-pose measures).
"""
import math

import bpy
import numpy as np

from ..core import report as rep
from ..core.formats import ErrorStats, MotionMeasure
from . import scene_io

POSES = 8
BEND = 45.0


def armature_of(objects):
    """The armature that deforms `objects` (an Armature modifier's, else one they hang from), or None."""
    for o in objects:
        for m in o.modifiers:
            if m.type == 'ARMATURE' and m.object is not None:
                return m.object
        p = o.parent
        while p is not None:
            if p.type == 'ARMATURE':
                return p
            p = p.parent
    return None


def poses(armature, count=POSES):
    """[(label, apply)]: `apply()` puts the rig in that pose. The action's frames, or bent bones."""
    scene = bpy.context.scene
    action = armature.animation_data.action if armature.animation_data else None
    if action is not None:
        start, end = (float(f) for f in action.frame_range)
        frames = sorted({int(round(start + (end - start) * i / max(count - 1, 1))) for i in range(count)})
        return [(f"frame {f}", lambda f=f: scene.frame_set(f)) for f in frames]
    # no action: the bones that carry the most of the rig, each bent in turn
    def weight(b):
        return len(b.children_recursive)
    bones = sorted((b for b in armature.pose.bones if b.parent is not None), key=weight, reverse=True)[:count]

    def bend(name):
        def apply():
            for b in armature.pose.bones:
                b.rotation_mode = 'XYZ'
                b.rotation_euler = (0.0, 0.0, 0.0)
            armature.pose.bones[name].rotation_euler = (math.radians(BEND), 0.0, 0.0)
            bpy.context.view_layer.update()
        return apply
    return [(f"{b.name} bent {BEND:g} degrees", bend(b.name)) for b in bones]


def _distances(points, lod_objects):
    """(each point's distance to the LOD's surface as it is now, the LOD's triangle count)."""
    pos, _, tris = scene_io.world_arrays(lod_objects)
    return scene_io.surface_distances(points, pos, tris), len(tris)


def _dominant_bones(objects):
    """Per original vertex (all objects, in order), the name of the bone whose group weighs most on it ('' for none)."""
    out = []
    for o in objects:
        names = [g.name for g in o.vertex_groups]
        for v in o.data.vertices:
            best = max(v.groups, key=lambda g: g.weight, default=None)
            out.append(names[best.group] if best is not None and best.group < len(names) else "")
    return np.array(out, dtype=object)


def measure(originals, lods, face, height, rest_lods=None):
    """The LOD objects `lods` of `originals` in motion: a MotionMeasure (errors averaged over the
    poses, their largest over the poses, and the joints where it folds: the bones whose
    vertices are, in motion, on average farther from the LOD than the level's mean rest-pose
    body error, and at least twice as far as at rest). face: (V,) bool over the originals'
    vertices. The rig is left in the pose it had."""
    arm = armature_of(originals)
    scene = bpy.context.scene
    frame = scene.frame_current
    kept = {b.name: (b.rotation_mode, tuple(b.rotation_euler), tuple(b.rotation_quaternion))
            for b in arm.pose.bones} if arm is not None else {}
    try:
        rest_points, _, _ = scene_io.world_arrays(originals)
        rest, triangles = _distances(rest_points, lods)
        per_pose, labels = [], []
        for label, apply in (poses(arm) if arm is not None else []):
            apply()
            bpy.context.view_layer.update()
            points, _, _ = scene_io.world_arrays(originals)
            per_pose.append(_distances(points, lods)[0])
            labels.append(label)
    finally:
        scene.frame_set(frame)
        if arm is not None:
            for b in arm.pose.bones:
                mode, euler, quat = kept[b.name]
                b.rotation_mode = mode
                b.rotation_euler = euler
                b.rotation_quaternion = quat
        bpy.context.view_layer.update()
    if not per_pose:
        return None
    d = np.array(per_pose)  # (poses, V)
    face = np.asarray(face, bool)
    stats = [(rep.error_stats(p[face], height), rep.error_stats(p[~face], height)) for p in d]
    face_err = ErrorStats(mean=round(float(np.mean([f.mean for f, _ in stats])), 7),
                              max=round(float(max(f.max for f, _ in stats)), 7))
    body_err = ErrorStats(mean=round(float(np.mean([b.mean for _, b in stats])), 7),
                              max=round(float(max(b.max for _, b in stats)), 7))
    rest_body = float(np.mean(rest[~face])) if (~face).any() else 0.0
    moving = d.mean(axis=0)
    bones = _dominant_bones(originals)
    folds = []
    for name in sorted(set(bones) - {""}):
        mine = bones == name
        here, before = float(moving[mine].mean()), float(rest[mine].mean())
        if here > rest_body and here > 2.0 * before:
            folds.append(name)
    return MotionMeasure(poses=labels, triangles=int(triangles), face_error=face_err,
                         body_error=body_err, folds=folds)
