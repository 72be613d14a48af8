"""The batch worker: import one file after another, detect, save and export, report.

The coordinator (core/batch.py) gives a worker a job file: the run id, the
settings, the inputs and their output names. Every output is written under a
temporary name and renamed when complete (core.files.OutputDir); an input that
fails gets an error report and none of its outputs are left behind. The inputs
are only ever read: a target that is an input is refused.
"""
import contextlib
import ctypes
import dataclasses
import gc
import json
import os
import signal
import sys
import tempfile
import time
import traceback
import zipfile

import bpy

from ..core import batch as core_batch
from ..core import files
from ..core.errors import FaceKeepError
from ..core.formats import Character, Job, LodLink, ObjectCount, Report
from ..core.settings import UP_AXES, Settings
from . import compat, export, lod, scene_io, write
from .compat import fix_numpy_bool
from .job import DetectJob


def _check(result, what):
    if 'FINISHED' not in result:
        raise FaceKeepError(f"the {what} importer did not finish ({', '.join(result)})")


def import_input(path, tmp):
    """Load `path` into a fresh session; returns nothing, raises FaceKeepError when it fails."""
    if not os.path.isfile(path):
        raise FaceKeepError(f"{path}: no such file")
    ext = os.path.splitext(path)[1].lower()
    try:
        if ext == ".blend":
            bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
            return
        bpy.ops.wm.read_factory_settings(use_empty=True)
        if ext in (".glb", ".gltf"):
            fix_numpy_bool()
            _check(bpy.ops.import_scene.gltf(filepath=path), "glTF")
        elif ext == ".fbx":
            _check(bpy.ops.import_scene.fbx(filepath=path), "FBX")
        elif ext == ".obj":
            _check(bpy.ops.wm.obj_import(filepath=path), "OBJ")
        elif ext in (".dae", ".zae"):
            op = compat.importer("COLLADA")
            if op is None:
                raise FaceKeepError(f"{os.path.basename(path)}: this Blender ({bpy.app.version_string}) has no "
                                    "COLLADA importer (removed in 5.0, absent from some builds); convert the "
                                    "file to glTF or FBX first")
            if ext == ".zae":
                with zipfile.ZipFile(path) as z:
                    z.extractall(tmp)
                dae = [os.path.join(r, f) for r, _, fs in os.walk(tmp) for f in fs if f.lower().endswith(".dae")]
                if not dae:
                    raise FaceKeepError(f"{path}: the .zae archive holds no .dae file")
                path = dae[0]
            _check(op(filepath=path), "COLLADA")
        elif ext in (".stl", ".ply"):
            kind = ext[1:].upper()
            op = compat.importer(kind)
            if op is None:
                raise FaceKeepError(f"{os.path.basename(path)}: this Blender has no {kind} importer")
            _check(op(filepath=path), kind)
        else:
            raise FaceKeepError(f"{path}: unsupported file type {ext}")
    except RuntimeError as exc:  # Blender's own error report, e.g. a corrupt file
        raise FaceKeepError(f"{os.path.basename(path)} could not be read: {str(exc).strip()}") from None
    except (zipfile.BadZipFile, UnicodeDecodeError, ValueError, KeyError) as exc:
        raise FaceKeepError(f"{os.path.basename(path)} could not be read: {exc}") from None


def character(names):
    """The groups of objects to try as the character, in order, and {name: why not} for the
    meshes left out. Named objects are the character as they are; otherwise the file's meshes
    without the LODs of an earlier run (a file FaceKeep wrote, run again) go through
    scene_io.character_groups."""
    scene_objs = bpy.context.view_layer.objects
    if names:
        missing = [n for n in names if n not in scene_objs]
        if missing:
            raise FaceKeepError(f"no object named {', '.join(missing)} in the file")
        objs = [o for o in (scene_objs[n] for n in names) if o.type == 'MESH']
        if not objs:
            raise FaceKeepError("the file holds no mesh object")
        return [objs], {}
    objs = [o for o in scene_objs if o.type == 'MESH' and LodLink.PROPERTY not in o]
    if not objs:
        raise FaceKeepError("the file holds no mesh object")
    groups, left_out = scene_io.character_groups(objs)
    if not groups:
        raise FaceKeepError("the file holds no mesh with faces")
    return groups, left_out


def _names(names, most=5):
    return ", ".join(names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def detect_character(groups, settings):
    """(objects, result, groups screened) of the group taken as the character. One group: the
    full detection. Several (a character and props apart from it): each is screened first
    with the first geosphere level and no close-ups, in the order given (lightest first), and
    the full detection runs on the first one the screen finds a face on, else on the largest;
    the screens leave no trace on the objects."""
    if len(groups) == 1:
        return groups[0], DetectJob(bpy.context, settings, objects=groups[0]).run(report=lambda m: None), 1
    quick = dataclasses.replace(settings, max_level=0, refine=False)
    chosen = max(groups, key=lambda g: sum(len(o.data.polygons) for o in g))
    for g in groups:
        det = DetectJob(bpy.context, quick, objects=g)
        det.start()
        try:
            while det.step() is not None:
                pass
        finally:
            det.abort()  # (nothing written: the screen only looks)
        screened = det.detection.result
        if screened is not None and screened.status == "ok":
            chosen = g
            break
    return chosen, DetectJob(bpy.context, settings, objects=chosen).run(report=lambda m: None), groups.index(g) + 1


def _save_blend(path, atomic):
    with atomic(path) as tmp:
        res = bpy.ops.wm.save_as_mainfile(filepath=tmp, copy=True, compress=True)
        if 'FINISHED' not in res:
            raise FaceKeepError(f"Blender could not save {path}")


def process(path, name, job, settings, out):
    """One input; returns its report (status ok or no_face). Raises on failure."""
    t0 = time.perf_counter()
    outputs = []
    if not os.path.isfile(path):
        raise FaceKeepError(f"{path}: no such file")
    source = files.content_identity(path)  # what --resume compares the input by
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            import_input(path, tmp)
            bpy.context.preferences.filepaths.save_version = 0
            load_seconds = time.perf_counter() - t
            groups, left_out = character(job.objects)
            objs, result, tried = detect_character(groups, settings)
            for g in groups:
                if g is not objs:
                    for o in g:
                        left_out[o.name] = ("apart from the character (screened: no face)"
                                            if groups.index(g) < tried else "apart from the character")
            timings = dict(result.timings, load=round(load_seconds, 4))
            startup = core_batch.take_startup()
            if startup is not None:  # this process's Blender start-up, before the script ran
                timings["blender_startup"] = startup
            if job.decimate is not None:
                t = time.perf_counter()
                height = write.model_height(objs, UP_AXES[result.metrics.up_axis])
                for o in objs:
                    if len(o.data.polygons):  # as the operator: a part without faces has nothing to decimate
                        write.add_decimate(o, settings.group_name, job.decimate, height)
                timings["decimate"] = round(time.perf_counter() - t, 4)
            lods, lod_objects = None, []
            if job.lods:
                t = time.perf_counter()
                lods = lod.make_lods(bpy.context, objs, job.lods, settings.group_name)
                lod_objects = [bpy.data.objects[n] for r in lods.ratios for n in r.objects]
                timings["lods"] = round(time.perf_counter() - t, 4)
            t = time.perf_counter()
            blend = out.target(name + ".blend")
            _save_blend(blend, out.atomic)
            outputs.append(blend)
            timings["save"] = round(time.perf_counter() - t, 4)
            t = time.perf_counter()
            for fmt in job.export:
                if fmt == "weights":
                    target = out.target(name + ".weights")
                    write.write_weights_file(target, [(o.name, write.group_weights(o, settings.group_name))
                                                      for o in objs], settings.importance, atomic=out.atomic)
                elif job.lod_files and fmt in core_batch.LEVEL_FILE_EXPORTS and lods:
                    for k, level in enumerate([objs] + export.levels(objs, lod_objects)):
                        outputs.append(export.export_lod(bpy.context, level, out.target(f"{name}_LOD{k}.{fmt}"),
                                                         fmt.upper(), atomic=out.atomic))
                    continue
                else:
                    target = export.export_lod(bpy.context, objs, out.target(name + "." + fmt), fmt.upper(),
                                               atomic=out.atomic, lods=lod_objects)
                outputs.append(target)
            if job.export:
                timings["export"] = round(time.perf_counter() - t, 4)
    except BaseException:
        for f in outputs:
            if os.path.exists(f):
                os.remove(f)
        raise
    per_object = []
    for o in objs:
        w = write.group_weights(o, settings.group_name)
        per_object.append(ObjectCount(name=o.name, vertices=len(w), face_vertices=int((w >= 0.5).sum())))
    m = result.metrics
    timings["total"] = round(time.perf_counter() - t0, 4)
    message = "; ".join([result.message] + (lods.notes if lods else []) +
                        ([f"taken as the character: {_names([o.name for o in objs])} (left out: "
                          f"{_names(sorted(left_out))}; the report says why)"] if left_out else []))
    return Report(input=os.path.abspath(path), name=name, status=result.status, message=message,
                  objects=per_object, views=m.views, renders=m.renders, boxes=m.boxes, confidence=m.confidence,
                  review=m.review if result.status == "ok" else "",
                  biased_max_score=m.biased_max_score, metrics=m.to_dict(), seconds=timings,
                  settings=settings.to_dict(), outputs=outputs, lods=lods, input_identity=source,
                  options=job.output_options(),
                  character=Character(objects=[o.name for o in objs], left_out=left_out, groups_screened=tried))


def _die_with(parent_pid):
    """End this worker when the coordinator ends, also when it is killed (Linux)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent_pid:  # the coordinator was gone before prctl took effect
        os._exit(1)


def run_worker(job_path):
    """A worker process: the coordinator's job file, then the items one after another."""
    with open(job_path) as f:
        job = Job.from_dict(json.load(f))
    _die_with(job.coordinator_pid)
    return run_items(job)


@contextlib.contextmanager
def _no_cyclic_gc():
    """One input without Python's cyclic garbage collector (it resumes after the input, and
    any cycle left is collected then): a detection run's objects are arrays, dicts and
    Blender's wrappers, freed by reference counting, and the collector's 42 passes over the
    ~57,000 objects Blender and FaceKeep hold took 0.015 s of MakeHuman's run."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def run_items(job):
    """Process the Job's items, writing a report for each (also in the coordinator's own process)."""
    settings = Settings.from_dict(job.settings).validate()
    out = files.OutputDir(job.output_dir, job.run_id, protect=job.protect, force=job.force, joined=job.joined)
    crash_on = os.environ.get("FACEKEEP_TEST_CRASH_ON")  # tests: make this worker die like a segfault
    for item in job.items:
        path, name = item.input, item.name
        t = time.perf_counter()
        if crash_on and os.path.basename(path) == crash_on:
            os.kill(os.getpid(), signal.SIGKILL)
        try:
            with _no_cyclic_gc():
                report = process(path, name, job, settings, out)
        except FaceKeepError as exc:
            report = Report(input=path, name=name, status="error", message=str(exc))
        except Exception as exc:  # anything else: report it with its cause, go on with the next file
            report = Report(input=path, name=name, status="error", message=f"{type(exc).__name__}: {exc}",
                            traceback=traceback.format_exc())
        report.run_id = job.run_id
        try:
            out.write_json(core_batch.report_path(out.path, name), report.to_dict())
        except (FaceKeepError, OSError) as exc:  # this input has no report; the others go on
            print(f"[facekeep] error   {os.path.basename(path)}: its report could not be written: {exc}",
                  file=sys.stderr, flush=True)
            continue
        extra = (f" confidence {report.confidence:.2f}" if report.confidence is not None else "") + \
            (" REVIEW" if report.review else "")
        print(f"[facekeep] {report.status:7s} {os.path.basename(path)} ({time.perf_counter() - t:.1f} s)"
              f"{extra}: {report.message} [of {job.total}]", file=sys.stderr, flush=True)
    return 0
