"""The evaluation command: plain Decimate against FaceKeep-driven Decimate on the samples.

For each sample with a ground-truth face box and each ratio, decimate twice with
Blender's Decimate modifier and measure triangles, face and body error, face image
error and the detection's precision and recall (definitions in core/report.py).
Writes DIR/report.json and a self-contained DIR/report.html with pictures.
"""
import dataclasses
import json
import os
import platform
import sys
import time
import traceback

import bpy
import numpy as np

from ..core import batch as core_batch
from ..core import files
from ..core import lod as core_lod
from ..core import report as rep
from ..core.errors import FaceKeepError
from ..core.formats import (EvalDetection, EvalRow, EvalSample, Evaluation, InMotion, Measure, Tradeoff, TradeoffRow,
                            VsPlain)
from ..core.images import heat_colors, ssim
from . import lod, motion, scene_io, write
from .job import DetectJob
from .render import BlenderRenderer

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
FRONT = np.array([0.0, -1.0, 0.0])
STRENGTHS = (0.1, 0.3, 1.0, 3.0, 10.0)


def _crop(view, box, shape):
    lo, hi = np.array(box["min"]), np.array(box["max"])
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    h, w = shape[:2]
    clip = np.c_[corners, np.ones(8)] @ (view.projection.astype(float) @ view.view.astype(float)).T
    ndc = clip[:, :2] / clip[:, 3:4]
    px = (ndc[:, 0] + 1) / 2 * w
    py = (1 - ndc[:, 1]) / 2 * h
    x0, x1 = int(max(0, px.min())), int(min(w, np.ceil(px.max())))
    y0, y1 = int(max(0, py.min())), int(min(h, np.ceil(py.max())))
    return slice(y0, y1), slice(x0, x1)


def _face_frame(box, scale=1.3):
    lo, hi = np.array(box["min"]), np.array(box["max"])
    c, half = (lo + hi) / 2, (hi - lo) / 2 * scale
    return np.array([c + half * np.array([sx, sy, sz]) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def _decimate(objects, mode, ratio, settings, height, strength=None):
    """Add the plain or FaceKeep modifier to every object; returns a function that removes them."""
    mods = []
    for o in objects:
        if mode == "plain":
            m = o.modifiers.new("plain Decimate", 'DECIMATE')
            m.decimate_type = 'COLLAPSE'
            m.ratio = ratio
            m.use_collapse_triangulate = False
        else:
            m = write.add_decimate(o, settings.group_name, ratio, height,
                                   strength=write.DECIMATE_STRENGTH if strength is None else strength)
        mods.append((o, m))

    def remove():
        for o, m in mods:
            o.modifiers.remove(m)
    return remove


def _simplified(objects, group_name, triangles):
    """Swap FaceKeep's simplifier LOD (about `triangles` over all objects) into the objects'
    meshes; returns a function that puts the originals back and removes the LOD meshes."""
    total = sum(len(lod.wedges(o.data).triangles) for o in objects)
    ((ratio, per_object, stats),), _ = lod.plan_lods(objects, group_name, [min(1.0, triangles / max(total, 1))])
    swapped = []
    for o in objects:
        w, tri, local, source, resample = per_object[o.name]
        if len(tri):
            me, kept = lod.build_lod_mesh(o, w, tri, local, o.data.name + "_eval_lod", source, resample)
            original, names = o.data, [g.name for g in o.vertex_groups]
            swapped.append((o, original, me))
            o.data = me
            lod.copy_group_weights(names, original, o, kept)  # (an armature deforms it as the original)

    def restore():
        for o, original, me in swapped:
            o.data = original
            bpy.data.meshes.remove(me)
    restore.seconds = stats.seconds
    return restore


def _plain_rigged_lods(objects, ratio):
    """Plain Decimate as a rigged LOD: each object decimated at its rest pose into a mesh of
    its own (the vertex groups interpolated by Decimate), a copy of the object with it and the
    original's armature. Returns (the copies, a function that removes them)."""
    arm = motion.armature_of(objects)
    was = arm.data.pose_position
    arm.data.pose_position = 'REST'
    made = []
    try:
        for o in objects:
            m = o.modifiers.new("plain Decimate", 'DECIMATE')
            m.decimate_type, m.ratio, m.use_collapse_triangulate = 'COLLAPSE', ratio, False
            bpy.context.view_layer.update()
            dg = bpy.context.evaluated_depsgraph_get()
            me = bpy.data.meshes.new_from_object(o.evaluated_get(dg), preserve_all_data_layers=True, depsgraph=dg)
            o.modifiers.remove(m)
            copy = o.copy()
            copy.data = me
            for c in o.users_collection:
                c.objects.link(copy)
            made.append(copy)
    finally:
        arm.data.pose_position = was
        bpy.context.view_layer.update()

    def remove():
        for c in made:
            me = c.data
            bpy.data.objects.remove(c, do_unlink=True)
            bpy.data.meshes.remove(me)
    return made, remove


def in_motion(objects, group_name, ratio, inside, height):
    """One ratio of a rigged sample in motion: plain Decimate (on the rest mesh, then the
    armature) and FaceKeep's simplifier at plain's triangle count, each posed through the
    character's action (core.formats.InMotion)."""
    plain_objects, remove_plain = _plain_rigged_lods(objects, ratio)
    try:
        plain = motion.measure(objects, plain_objects, inside, height)
    finally:
        remove_plain()
    total = sum(len(lod.wedges(o.data).triangles) for o in objects)
    report = lod.make_lods(bpy.context, objects, [min(1.0, plain.triangles / max(total, 1))], group_name)
    made = [bpy.data.objects[n] for r in report.ratios for n in r.objects]
    try:
        simp = motion.measure(objects, made, inside, height)
    finally:
        collections = {c for o in made for c in o.users_collection}
        for o in objects:
            for old in lod.existing_lods(o.name):
                lod._remove_object(old)
        for c in collections:
            if not c.objects and c.users <= 1 and c.name.endswith(" LODs"):
                bpy.data.collections.remove(c)
    return InMotion(plain=plain, simplifier=simp, face_vs_plain=_over(simp.face_error.mean, plain.face_error.mean),
                    body_vs_plain=_over(simp.body_error.mean, plain.body_error.mean))


def _measure(objects, pos, inside, height, renderer=None, closeup=None, original=None, crop=None, features=None,
             textured=None):
    lod_pos, _, lod_tris = scene_io.world_arrays(objects)
    d = scene_io.surface_distances(pos, lod_pos, lod_tris)
    out = Measure(triangles=int(len(lod_tris)), face_error=rep.error_stats(d[inside], height),
                  body_error=rep.error_stats(d[~inside], height))
    if features is not None and features.any():
        out.features_error = rep.error_stats(d[features], height)
    image = tex = None
    if renderer is not None:
        image = renderer.render(FRONT, "shading", closeup).image
        out.face_image_error = round(1.0 - ssim(original[crop], image[crop]), 4)
        if textured is not None:
            tex = renderer.render(FRONT, "realistic", closeup).image
            out.face_image_error_textured = round(1.0 - ssim(textured[crop], tex[crop]), 4)
    return out, image, tex


def _over(value, plain, digits=4):
    """value / plain rounded, or None where plain is 0."""
    return round(value / plain, digits) if plain > 0 else None


def vs_plain(k, p):
    """A LOD's errors over plain Decimate's."""
    out = VsPlain(face_error=_over(k.face_error.mean, p.face_error.mean),
                  body_error=_over(k.body_error.mean, p.body_error.mean),
                  face_max=_over(k.face_error.max, p.face_error.max))
    if p.features_error is not None and k.features_error is not None:
        out.features_error = _over(k.features_error.mean, p.features_error.mean)
    if p.face_image_error and k.face_image_error is not None:
        out.image = _over(k.face_image_error, p.face_image_error)
    return out


def _heat_image(objects, weights_per_object, renderer, pos, box):
    layers = []
    for o, w in weights_per_object:
        a = o.data.color_attributes.new("FaceKeep heat", 'FLOAT_COLOR', 'POINT')
        cols = np.c_[heat_colors(w), np.ones(len(w), np.float32)]
        a.data.foreach_set("color", cols.ravel())
        o.data.color_attributes.active_color = a
        layers.append((o, a))
    try:
        full = renderer.render(FRONT, "weights").image
        face = renderer.render(FRONT, "weights", _face_frame(box, 1.8) if box else None).image
    finally:
        for o, a in layers:
            o.data.color_attributes.remove(a)
    return np.hstack([full, face])


def evaluate_sample(name, entry, path, settings, ratios):
    t0 = time.perf_counter()
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    objects = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
    pos, nor, _ = scene_io.world_arrays(objects)
    h = pos @ np.asarray(settings.up, np.float64)
    height = float(h.max() - h.min())
    box = entry.get("face_box")
    job = DetectJob(bpy.context, settings, objects=objects)
    result = job.run(report=lambda m: None)
    weights = np.concatenate([write.group_weights(o, settings.group_name) for o in objects])
    det = EvalDetection(status=result.status, confidence=result.metrics.confidence, boxes=result.metrics.boxes,
                        views=result.metrics.views, seconds=round(time.perf_counter() - t0, 2),
                        biased_max_score=result.metrics.biased_max_score, timings=result.timings)
    sample = EvalSample(name=name, title=entry.get("title", name), detection=det, height=height)
    pictures = {"closeups": {}, "closeups_textured": {}}
    shown = scene_io.rendered_objects(bpy.context)
    # the pictures at 384 px: enough for SSIM of the face, a third of the time of 512 (user's other settings kept)
    with BlenderRenderer(shown, pos, dataclasses.replace(settings, resolution=384), bake=False) as renderer:
        per_object = [(o, write.group_weights(o, settings.group_name)) for o in objects]
        pictures["heat"] = _heat_image(objects, per_object, renderer, pos, box)
        if box is None:  # a negative: detection only
            return sample, pictures
        det.quality = rep.detection_quality(pos, nor, weights, box)
        inside = rep.inside_box(pos, box)
        features = core_lod.feature_region(pos, result.metrics.landmarks)
        det.feature_vertices = int(features.sum())
        closeup = _face_frame(box)
        original = renderer.render(FRONT, "shading", closeup)
        textured = renderer.render(FRONT, "realistic", closeup).image
        crop = _crop(original, box, original.image.shape)
        for ratio in ratios:
            row = EvalRow(ratio=ratio)
            imgs, imgs_tex = [original.image], [textured]
            for mode in ("plain", "facekeep", "simplifier"):
                t = time.perf_counter()
                if mode == "simplifier":  # at the triangle count plain Decimate reached
                    remove = _simplified(objects, settings.group_name, row.plain.triangles)
                else:
                    remove = _decimate(objects, mode, ratio, settings, height)
                try:
                    measure, img, tex = _measure(objects, pos, inside, height, renderer, closeup, original.image,
                                                 crop, features, textured)
                finally:
                    remove()
                measure.seconds = round(time.perf_counter() - t, 3)
                setattr(row, mode, measure)
                imgs.append(img)
                imgs_tex.append(tex)
            row.facekeep_vs_plain = vs_plain(row.facekeep, row.plain)
            row.simplifier_vs_plain = vs_plain(row.simplifier, row.plain)
            sample.ratios.append(row)
            pictures["closeups"][ratio] = imgs
            pictures["closeups_textured"][ratio] = imgs_tex
        sample.verdict = verdict(sample.ratios)
        if motion.armature_of(objects) is not None:  # every level, posed, next to its rest-pose numbers
            for row in sample.ratios:
                row.in_motion = in_motion(objects, settings.group_name, row.ratio, inside, height)
        # the mapping's trade-off: face against body error for several strengths at one ratio
        ratio = 0.1 if 0.1 in ratios else ratios[len(ratios) // 2]
        plain = next(r.plain for r in sample.ratios if r.ratio == ratio)
        sample.tradeoff = Tradeoff(ratio=ratio, default_strength=write.DECIMATE_STRENGTH)
        for strength in STRENGTHS:
            remove = _decimate(objects, "facekeep", ratio, settings, height, strength)
            try:
                m, _, _ = _measure(objects, pos, inside, height)
            finally:
                remove()
            sample.tradeoff.rows.append(TradeoffRow(
                strength=strength, face_error=m.face_error.mean, body_error=m.body_error.mean,
                face_ratio=round(m.face_error.mean / max(plain.face_error.mean, 1e-12), 4),
                body_ratio=round(m.body_error.mean / max(plain.body_error.mean, 1e-12), 4), triangles=m.triangles))
    sample.seconds = round(time.perf_counter() - t0, 2)
    return sample, pictures


LABELS = {"plain": "plain Decimate", "facekeep": "FaceKeep-driven Decimate", "simplifier": "FaceKeep's simplifier"}


def _pick(row, key):
    """The LOD whose face close-up (row[mode][key], 1 - SSIM) is nearest the original among those
    whose body error stays within 1.5x plain's (all, if none does): (pick, why, the others'
    numbers as text)."""
    measures = {m: getattr(row, m) for m in LABELS}
    plain_body = row.plain.body_error.mean
    ranked = sorted(LABELS, key=lambda m: getattr(measures[m], key))
    fair = [m for m in ranked if plain_body <= 0 or measures[m].body_error.mean <= 1.5 * plain_body]
    pick = (fair or ranked)[0]
    why = ("its face close-up is nearest the original" if pick == ranked[0] else
           "the nearest face close-up among the LODs whose body error stays within 1.5x plain's")
    others = ", ".join(f"{LABELS[m]} {getattr(measures[m], key):.3f}" for m in ranked if m != pick)
    return pick, why, others


def verdict(rows):
    """One sentence: which LOD a person would pick at the lowest ratio, by a stated rule: the
    face close-up closest to the original (1 - SSIM, untextured), unless it costs the body more
    than 1.5x plain's error, then the next; and the same rule on the textured close-ups (what a
    player sees of a textured character), where they differ."""
    if not rows:
        return ""
    row = min(rows, key=lambda r: r.ratio)
    plain_body = row.plain.body_error.mean
    pick, why, others = _pick(row, "face_image_error")
    picked = getattr(row, pick)
    body = picked.body_error.mean / plain_body if plain_body > 0 else 1.0
    out = (f"At ratio {row.ratio:g} a person would pick {LABELS[pick]}: {why} "
           f"(1 - SSIM {picked.face_image_error:.3f}; {others}), for {body:.2f}x plain's body error")
    if all(getattr(row, m).face_image_error_textured is not None for m in LABELS):
        tex, _, others = _pick(row, "face_image_error_textured")
        out += (f"; on the textured close-ups, {LABELS[tex]}" + (" too" if tex == pick else "") +
                f" (1 - SSIM {getattr(row, tex).face_image_error_textured:.3f}; {others})")
    return out + "."


def run_evaluate(args):
    settings = core_batch.settings_from(args)
    samples_dir = args.samples_dir or os.path.join(ROOT, "blend_samples", "cache")
    with open(os.path.join(ROOT, "blend_samples", "manifest.json")) as f:
        manifest = {s["name"]: s for s in json.load(f)["samples"]}
    os.makedirs(args.output_dir, exist_ok=True)
    samples, pictures, failed = [], {}, 0
    for name in args.samples:
        t = time.perf_counter()
        entry = manifest.get(name)
        path = os.path.join(samples_dir, name + ".blend")
        try:
            if entry is None:
                raise FaceKeepError(f"{name} is not in blend_samples/manifest.json")
            if not os.path.exists(path):
                raise FaceKeepError(f"{path} is missing: run blend_samples/build_samples.py")
            sample, pics = evaluate_sample(name, entry, path, settings, sorted(args.ratios, reverse=True))
            samples.append(sample)
            pictures[name] = pics
            status = sample.detection.status
        except Exception as exc:  # one broken sample must not stop the report
            failed += 1
            samples.append(EvalSample(name=name, title=name, error=f"{type(exc).__name__}: {exc}",
                                      traceback=traceback.format_exc()))
            status = "error"
        print(f"[facekeep] evaluate {name}: {status} ({time.perf_counter() - t:.1f} s)", file=sys.stderr, flush=True)
    report = Evaluation(ratios=list(args.ratios), settings=settings.to_dict(),
                        decimate={"cap": write.DECIMATE_CAP, "strength": write.DECIMATE_STRENGTH},
                        machine=f"{platform.node()} · {os.cpu_count()} cores · Blender {bpy.app.version_string}",
                        samples=samples)
    files.write_json(os.path.join(args.output_dir, "report.json"), report.to_dict())
    html_path = files.write_text(os.path.join(args.output_dir, "report.html"), rep.render_html(report, pictures))
    print(f"[facekeep] report: {html_path}", file=sys.stderr, flush=True)
    return 1 if failed else 0
