"""One detection run in Blender: read the scene, step the pipeline, write or roll back."""
import time

import bpy

from ..core.errors import FaceKeepError
from ..core.formats import StoredResult
from ..core.pipeline import Detection
from . import scene_io, write
from .render import BlenderRenderer


class DetectJob:
    """Nothing in the user's data changes until finish(): a cancelled or failed job only
    has to close its renderer, which removes everything it created."""

    def __init__(self, context, settings, objects=None, scope="ACTIVE_CHILDREN", temp_dir=None):
        self.t0 = time.perf_counter()
        self.settings = settings.validate()
        self.objects = objects or scene_io.character_objects(context, scope)
        self.parts, positions, triangles = scene_io.read_character(context, self.objects)
        self.positions = positions
        shown = scene_io.rendered_objects(context)
        for o in self.objects:  # the character is rendered even when hidden in the viewport
            if o not in shown:
                shown.append(o)
        occ_pos, occ_tris = scene_io.read_occluders(context, shown)
        self.detection = Detection(settings, positions, triangles, occ_pos, occ_tris)
        self.renderer = BlenderRenderer(shown, self.detection.frame_points, settings, temp_dir)
        self.read_seconds = time.perf_counter() - self.t0
        self.steps = None
        self.result = None

    def start(self):
        t = time.perf_counter()
        self.renderer.open()
        self.detection.warnings += self.renderer.warnings
        self.setup_seconds = time.perf_counter() - t
        self.steps = self.detection.run(self.renderer)

    def step(self):
        """Advance one render; returns a Progress, or None when the run is over."""
        try:
            return next(self.steps)
        except StopIteration:
            return None

    def abort(self):
        self.renderer.close()

    def finish(self):
        """Close the renderer and write the groups and metrics; returns the Result."""
        self.renderer.close()
        result = self.detection.result
        if result is None:
            raise FaceKeepError("the detection did not finish")
        t = time.perf_counter()
        written = []
        anchors = scene_io.landmark_anchors(self.parts, self.positions, (result.metrics.landmarks or {}))
        for obj, w in scene_io.split_weights(self.parts, result.weights):
            if len(obj.data.vertices) == 0:  # an empty part (a game model's unused surface): left as it is
                continue
            write.set_group(obj, self.settings.group_name, w)
            write.store_metrics(obj, result, self.settings, self.settings.group_name, anchors)
            written.append(obj)
        result.timings["read_scene"] = round(self.read_seconds, 4)
        result.timings["render_setup"] = round(getattr(self, "setup_seconds", 0.0), 4)
        result.timings["write"] = round(time.perf_counter() - t, 4)
        result.timings["total"] = round(time.perf_counter() - self.t0, 4)
        for obj in written:
            info = write.stored(obj)
            info.seconds = result.timings["total"]
            obj[StoredResult.PROPERTY] = info.to_property()
        self.result = result
        return result

    def run(self, report=print):
        """Synchronous run (scripts, --background) with progress on the terminal."""
        self.start()
        try:
            last = -1
            while True:
                p = self.step()
                if p is None:
                    break
                pct = int(100 * p.done / max(p.total, 1))
                if pct != last:
                    report(f"FaceKeep: {p.done}/{p.total} renders ({pct}%): {p.message}")
                    last = pct
        except BaseException:
            self.abort()
            raise
        return self.finish()


def mode_guard(context):
    """Leave Edit Mode (its mesh copy would overwrite the new vertex group), return a restore
    function that puts the mode back."""
    mode = context.mode
    if mode == 'OBJECT' or context.active_object is None:
        return lambda: None
    if mode.startswith('EDIT') or mode in ('PAINT_WEIGHT', 'PAINT_VERTEX', 'SCULPT'):
        obj_mode = context.active_object.mode
        bpy.ops.object.mode_set(mode='OBJECT')

        def restore():
            try:
                bpy.ops.object.mode_set(mode=obj_mode)
            except RuntimeError:
                pass
        return restore
    return lambda: None
