"""The JSON files FaceKeep writes, as classes (no bpy): one dataclass per kind of file, with
to_dict / from_dict, and a schema_version in every file (as glTF's asset.version).

    NAME.report.json   Report      one input of a batch run
    summary.json       Summary     the whole run, an Entry per input
    worker job file    Job         what the coordinator hands a worker (items: JobItem)
    cluster task       TaskSpec    what a cluster client hands a Dask worker for one input
    report "lods"      LodReport   what Make LODs made, a LodLevel per ratio
    obj["facekeep"]    StoredResult  what Detect Face left on each character object
    obj["facekeep_lod"] LodLink    which object and ratio a LOD object was made of
    report.json        Evaluation  `facekeep evaluate` on the samples, an EvalSample each

Readers go through these classes; other tools may read the files by the field list, which
docs/formats.md holds, generated from the classes (`python3 -m facekeep.core.formats`; a test
fails when it drifts). A file of a newer schema_version than this FaceKeep knows is refused by
from_dict (ValueError), fields it does not know are dropped, missing ones take their default.
"""
import dataclasses
import json
import typing

SCHEMA_VERSION = 1


def _doc(default, text, **kw):
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda d=default: type(d)(d), metadata={"doc": text}, **kw)
    return dataclasses.field(default=default, metadata={"doc": text}, **kw)


class Record:
    """to_dict / from_dict for the dataclasses below (nested records and lists of them)."""

    def to_dict(self, versioned=True):
        """Plain JSON data; versioned: with schema_version (a file's top level; nested records
        go without it)."""
        out = {"schema_version": SCHEMA_VERSION} if versioned else {}
        for f in dataclasses.fields(self):
            out[f.name] = _plain(getattr(self, f.name))
        return out

    @classmethod
    def from_dict(cls, d):
        if not isinstance(d, dict):
            raise ValueError(f"a {cls.__name__} is a JSON object, got {type(d).__name__}")
        version = d.get("schema_version", SCHEMA_VERSION)
        if not isinstance(version, int) or version > SCHEMA_VERSION:
            raise ValueError(f"{cls.__name__} of schema_version {version!r}: written by a newer FaceKeep "
                             f"(this one reads {SCHEMA_VERSION})")
        hints = typing.get_type_hints(cls)
        kw = {}
        for f in dataclasses.fields(cls):
            if f.name in d:
                kw[f.name] = _typed(hints[f.name], d[f.name])
        return cls(**kw)


def _plain(value):
    if isinstance(value, Record):
        return value.to_dict(versioned=False)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _typed(hint, value):
    """value (plain JSON) as `hint` says: a Record from its dict, a list of them, else as is."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin is typing.Union:  # Optional[X]
        if value is None:
            return None
        hint = next(a for a in args if a is not type(None))
        origin, args = typing.get_origin(hint), typing.get_args(hint)
    if isinstance(hint, type) and issubclass(hint, Record):
        return hint.from_dict(value) if isinstance(value, dict) else None
    if origin is list and args and isinstance(args[0], type) and issubclass(args[0], Record):
        return [args[0].from_dict(v) for v in value if isinstance(v, dict)] if isinstance(value, list) else []
    return value


# -- LODs -------------------------------------------------------------------------------

@dataclasses.dataclass
class LodLevel(Record):
    """One ratio of Make LODs."""
    ratio: float = _doc(0.0, "the share of the character's triangles asked for")
    level: int = _doc(0, "k of `<object>_LOD<k>` (1.. in the order the ratios were given)")
    objects: typing.List[str] = _doc([], "the LOD objects made at this ratio")
    dropped: typing.List[str] = _doc([], "objects the shared budget left no triangle at this ratio (no LOD)")
    triangles: int = _doc(0, "triangles of the LODs (base meshes, before modifiers)")
    target_triangles: int = _doc(0, "triangles asked for (the ratio of the distinct input triangles)")
    input_triangles: int = _doc(0, "triangles of the character's base meshes")
    duplicate_triangles: int = _doc(0, "input triangles left out for repeating another over the same corners")
    error: float = _doc(0.0, "the simplifier's largest collapse error, world units")
    seconds: float = _doc(0.0, "the simplifier's time at this ratio")
    evaluated_triangles: int = _doc(0, "triangles of the LODs as shown (after their modifiers)")
    evaluated_input_triangles: int = _doc(0, "triangles of the character as shown")
    kept: float = _doc(0.0, "evaluated_triangles / evaluated_input_triangles: what the level really keeps")
    face_error: float = _doc(0.0, "the face's largest distance to this level's surface (world units; the face: "
                                  "the group's vertices with weight >= 0.5)")
    body_error_mean: float = _doc(0.0, "the rest's mean distance to this level's surface (world units)")
    body_error_max: float = _doc(0.0, "the rest's largest distance (world units)")
    unmeasured_vertices: int = _doc(0, "vertices whose part left this level (no distance)")
    screen_coverage: float = _doc(1.0, "this level may replace the one before when the character fills less than "
                                       "this share of the screen height: below it, neither the face error nor the "
                                       "mean body error reaches a pixel at screen_height (never above the level "
                                       "before's)")


@dataclasses.dataclass
class LodReport(Record):
    """What Make LODs made (the report's `lods`)."""
    ratios: typing.List[LodLevel] = _doc([], "one per ratio, in the order given")
    objects: typing.List[str] = _doc([], "the character's objects the LODs were made of")
    unbound_modifiers: typing.Dict[str, typing.List[str]] = _doc(
        {}, "object -> its modifiers with bind data that were left off its LODs")
    notes: typing.List[str] = _doc([], "what an artist should hear (ratios not reached, objects dropped, ...)")
    screen_height: int = _doc(0, "the screen height (pixels) the levels' screen_coverage is stated for")
    size: float = _doc(0.0, "the character's size the coverages use: its bounding box's largest side, world units")


# -- one input ----------------------------------------------------------------------------

@dataclasses.dataclass
class Identity(Record):
    """A file's content as --resume compares it (core.files.content_identity)."""
    size: int = _doc(0, "bytes")
    sha256: str = _doc("", "SHA-256 of the content, hex")
    stat: typing.List[int] = _doc([], "mtime (ns), inode, device, ctime (ns): when all are unchanged the content "
                                      "is not hashed again")


@dataclasses.dataclass
class WrittenFile(Record):
    """One line of DIR/.facekeep/written (JSON lines): a file FaceKeep wrote into the folder."""
    name: str = _doc("", "its name in the folder")
    run: typing.Optional[str] = _doc(None, "the run that wrote it")
    id: typing.Optional[typing.List[int]] = _doc(None, "its identity when written: size, mtime (ns), inode, "
                                                       "device (a file that no longer has it was changed since)")

@dataclasses.dataclass
class ObjectCount(Record):
    name: str = _doc("", "the object")
    vertices: int = _doc(0, "its vertices")
    face_vertices: int = _doc(0, "its vertices with weight >= 0.5")


@dataclasses.dataclass
class Character(Record):
    """Which of the file's meshes were taken as the character (without --objects)."""
    objects: typing.List[str] = _doc([], "the objects taken as the character")
    left_out: typing.Dict[str, str] = _doc({}, "object -> why it is not the character")
    groups_screened: int = _doc(0, "groups of touching meshes screened for a face before one was taken")


STATUSES = ("ok", "no_face", "error", "interrupted")


@dataclasses.dataclass
class Report(Record):
    """DIR/NAME.report.json: one input of a batch run."""
    input: str = _doc("", "the input file (absolute path)")
    name: str = _doc("", "the stem of its outputs in the output folder")
    status: str = _doc("error", "ok (a face), no_face (processed, no face), error, interrupted")
    message: str = _doc("", "one line for a person: what was found, warnings, LOD notes, the error")
    run_id: typing.Optional[str] = _doc(None, "the run that wrote it (only this run's reports count)")
    objects: typing.List[ObjectCount] = _doc([], "per character object: vertices and face vertices")
    views: int = _doc(0, "rendered directions")
    renders: int = _doc(0, "rendered images")
    boxes: int = _doc(0, "detector boxes over all images")
    confidence: typing.Optional[float] = _doc(None, "agreement of views and boxes on the face, 0..1")
    review: str = _doc("", "ok only: why the face should be checked by eye (a borderline confidence), else empty")
    biased_max_score: typing.Optional[float] = _doc(None, "thesis §3.6.3")
    metrics: dict = _doc({}, "everything the detection measured (core.pipeline.Metrics)")
    seconds: dict = _doc({}, "seconds per stage, Blender's start-up included when this process had one")
    settings: dict = _doc({}, "the detection settings (core.settings.Settings)")
    outputs: typing.List[str] = _doc([], "the files written for this input (absolute paths), the report not included")
    lods: typing.Optional[LodReport] = _doc(None, "what --lods made")
    input_identity: typing.Optional[Identity] = _doc(None, "the input's content: what --resume compares")
    options: typing.Optional[dict] = _doc(None, "every option that changes the outputs: settings, objects, decimate, "
                                               "export, lods")
    character: typing.Optional[Character] = _doc(None, "which meshes were taken as the character")
    traceback: typing.Optional[str] = _doc(None, "an unexpected error's traceback (a defect: please report it)")
    worker: typing.Optional[str] = _doc(None, "cluster runs: the worker that ran it")
    waited_seconds: typing.Optional[float] = _doc(None, "cluster runs: seconds from submission to start")
    task_seconds: typing.Optional[float] = _doc(None, "cluster runs: seconds the task ran")
    skipped: bool = _doc(False, "cluster runs: done by an earlier run (--resume)")


# -- the run ------------------------------------------------------------------------------

@dataclasses.dataclass
class Entry(Record):
    """One input in summary.json."""
    input: str = _doc("", "the input file")
    name: str = _doc("", "the stem of its outputs")
    status: str = _doc("error", "as the report's")
    message: str = _doc("", "as the report's")
    confidence: typing.Optional[float] = _doc(None, "as the report's")
    review: str = _doc("", "as the report's")
    report: typing.Optional[str] = _doc(None, "its report file, when there is one")
    outputs: typing.List[str] = _doc([], "the files written for it")
    worker: typing.Optional[str] = _doc(None, "cluster runs: the worker that ran it")
    waited_seconds: typing.Optional[float] = _doc(None, "cluster runs: seconds from submission to start")
    task_seconds: typing.Optional[float] = _doc(None, "cluster runs: seconds the task ran")
    skipped: bool = _doc(False, "cluster runs: done by an earlier run (--resume)")

    @classmethod
    def of(cls, input, name, report, report_path=None):
        """The summary's entry for an input and its Report (report_path: where it is, if on disk)."""
        return cls(input=input, name=name, status=report.status, message=report.message,
                   confidence=report.confidence, review=report.review, report=report_path, outputs=list(report.outputs),
                   worker=report.worker, waited_seconds=report.waited_seconds, task_seconds=report.task_seconds,
                   skipped=report.skipped)


@dataclasses.dataclass
class Summary(Record):
    """DIR/summary.json: the whole run."""
    command: str = _doc("detect", "the command")
    run_id: str = _doc("", "the run")
    inputs: int = _doc(0, "inputs of the run (after --shard)")
    counts: typing.Dict[str, int] = _doc({}, "inputs per status: ok, no_face, error, interrupted")
    seconds: float = _doc(0.0, "the run's wall time")
    jobs: int = _doc(0, "worker processes (local) or workers (cluster) the run had")
    in_process: bool = _doc(False, "a single input ran in the coordinator's own Blender")
    interrupted: bool = _doc(False, "the run was stopped (SIGTERM, Ctrl-C)")
    signal: typing.Optional[str] = _doc(None, "the signal that stopped it")
    shard: typing.Optional[typing.List[int]] = _doc(None, "K, N of --shard")
    settings: dict = _doc({}, "the detection settings")
    results: typing.List[Entry] = _doc([], "one per input, in the order given")
    scheduler: typing.Optional[str] = _doc(None, "cluster runs: the scheduler's address, or local")
    scheduler_lost: typing.Optional[str] = _doc(None, "cluster runs: why the scheduler was lost, if it was")
    skipped: int = _doc(0, "cluster runs: inputs --resume skipped")

    @staticmethod
    def count(entries):
        return {s: sum(1 for e in entries if e.status == s) for s in STATUSES}

    @property
    def exit_status(self):
        """0 when every input was processed, else 1 (some failed, or the run was stopped or lost)."""
        c = self.counts
        return 1 if c.get("error") or self.interrupted or self.scheduler_lost else 0


@dataclasses.dataclass
class JobItem(Record):
    input: str = _doc("", "an input file")
    name: str = _doc("", "the stem of its outputs")


@dataclasses.dataclass
class Job(Record):
    """What the coordinator hands a worker Blender (a file in the run's temporary folder)."""
    run_id: str = _doc("", "the run")
    output_dir: str = _doc("", "the output folder")
    protect: typing.List[str] = _doc([], "the run's inputs, never written")
    settings: dict = _doc({}, "the detection settings")
    objects: typing.Optional[typing.List[str]] = _doc(None, "--objects")
    decimate: typing.Optional[float] = _doc(None, "--decimate")
    export: typing.List[str] = _doc([], "--export")
    lods: typing.List[float] = _doc([], "--lods")
    lod_files: bool = _doc(False, "--lod-files: glb/fbx one file per level")
    total: int = _doc(0, "inputs of the whole run (for the progress lines)")
    force: bool = _doc(False, "--force")
    joined: bool = _doc(False, "a task of a cluster run (writes only while its client keeps the run open)")
    coordinator_pid: int = _doc(0, "the coordinator's process (a worker ends with it)")
    items: typing.List[JobItem] = _doc([], "this worker's inputs")

    OUTPUT_OPTIONS = ("settings", "objects", "decimate", "export", "lods", "lod_files")

    def output_options(self):
        """Every option that changes what is written for an input (a report records them)."""
        return {k: getattr(self, k) for k in self.OUTPUT_OPTIONS}


@dataclasses.dataclass
class TaskSpec(Record):
    """What a cluster client hands a Dask worker for one input (core.cluster.task_spec; the
    worker's side is addon/cluster.py run_task)."""
    argv: typing.List[str] = _doc([], "the Blender command line that processes the input")
    input: str = _doc("", "the input file")
    report: str = _doc("", "where the input's report will be")
    run_id: str = _doc("", "the run")
    timeout: float = _doc(0.0, "seconds the Blender may run before it is stopped")
    stop_event: str = _doc("", "the Dask Event the client sets to stop the run's tasks")
    submitted: float = _doc(0.0, "when the client submitted it (Unix time)")
    key: str = _doc("", "the task's name on the started queue")
    started_queue: str = _doc("", "the Dask Queue a task puts its key on when it starts")


# -- on the object ------------------------------------------------------------------------

@dataclasses.dataclass
class StoredResult(Record):
    """The object's custom property `facekeep` after Detect Face (an ID property group: the
    nested parts are kept as JSON strings, `<field>_json`, which ID properties hold as they are)."""
    status: str = _doc("no_face", "ok or no_face")
    confidence: float = _doc(0.0, "as the report's")
    review: str = _doc("", "as the report's")
    boxes: int = _doc(0, "as the report's")
    views: int = _doc(0, "as the report's")
    renders: int = _doc(0, "as the report's")
    face_vertices: int = _doc(0, "vertices of the kept face region")
    seconds: float = _doc(0.0, "the whole detection's time")
    group: str = _doc("FaceKeep", "the vertex group the weights went to")
    metrics: dict = _doc({}, "everything the detection measured (core.pipeline.Metrics)")
    timings: dict = _doc({}, "seconds per stage")
    settings: dict = _doc({}, "the detection settings")
    landmark_anchors: dict = _doc({}, "landmark -> {object, vertex, offset}: the landmarks tied to the mesh, "
                                      "which Make LODs reads on the rest pose")

    PROPERTY = "facekeep"  # the custom property's name
    NESTED = ("metrics", "timings", "settings", "landmark_anchors")

    def to_property(self):
        """What goes into obj["facekeep"]."""
        d = self.to_dict()
        for k in self.NESTED:
            d[k + "_json"] = json.dumps(d.pop(k))
        return d

    @classmethod
    def from_property(cls, prop):
        """The StoredResult of obj.get("facekeep") (an ID property group or a dict), or None."""
        if prop is None or not hasattr(prop, "keys"):
            return None
        d = {k: prop[k] for k in prop.keys()}
        for k in cls.NESTED:
            raw = d.pop(k + "_json", None)
            if isinstance(raw, str):
                try:
                    d[k] = json.loads(raw)
                except ValueError:
                    pass
        try:
            return cls.from_dict(d)
        except (ValueError, TypeError):
            return None


@dataclasses.dataclass
class LodLink(Record):
    """The LOD object's custom property `facekeep_lod`: what it was made of. LODs are found by
    this link, not by their names (Blender may cut or number those)."""
    source: str = _doc("", "the object it is a LOD of")
    ratio: float = _doc(0.0, "the share of the triangles asked for")
    level: int = _doc(0, "k of `<object>_LOD<k>`")
    triangles: int = _doc(0, "its triangles when made")
    screen_coverage: float = _doc(1.0, "below this share of the screen height it may replace the level before "
                                       "(LodLevel.screen_coverage)")

    PROPERTY = "facekeep_lod"  # the custom property's name

    def to_property(self):
        return self.to_dict()

    @classmethod
    def from_property(cls, prop):
        """The LodLink of obj.get("facekeep_lod") (an ID property group or a dict), or None."""
        if prop is None or not hasattr(prop, "keys"):
            return None
        try:
            return cls.from_dict({k: prop[k] for k in prop.keys()})
        except (ValueError, TypeError):
            return None


# -- facekeep evaluate --------------------------------------------------------------------

@dataclasses.dataclass
class ErrorStats(Record):
    """Distances from the original's vertices to the LOD surface."""
    mean: float = _doc(0.0, "mean distance to the LOD surface over the model height")
    max: float = _doc(0.0, "largest distance over the model height")


@dataclasses.dataclass
class DetectionQuality(Record):
    """How well the weights cover the sample's ground-truth face box (core.report)."""
    precision: float = _doc(0.0, "share of all importance on vertices inside the face box")
    recall: float = _doc(0.0, "share of the box's front-facing vertices with importance >= 0.25")
    face_box_vertices: int = _doc(0, "vertices inside the face box")
    front_facing_face_vertices: int = _doc(0, "of them, facing the front")


@dataclasses.dataclass
class Measure(Record):
    """One LOD against the original."""
    triangles: int = _doc(0, "the LOD's triangles")
    face_error: ErrorStats = _doc(None, "over the face box's vertices")
    body_error: ErrorStats = _doc(None, "over every other vertex")
    features_error: typing.Optional[ErrorStats] = _doc(None, "over the eyes, nose and mouth (within a quarter eye "
                                                             "distance of the landmarks)")
    face_image_error: typing.Optional[float] = _doc(None, "1 - SSIM of the untextured face close-ups")
    face_image_error_textured: typing.Optional[float] = _doc(None, "1 - SSIM of the textured face close-ups")
    seconds: typing.Optional[float] = _doc(None, "time to make and measure it")


@dataclasses.dataclass
class VsPlain(Record):
    """A LOD's errors over plain Decimate's (below 1: better); null where plain's is 0."""
    face_error: typing.Optional[float] = _doc(None, "face mean error ratio")
    body_error: typing.Optional[float] = _doc(None, "body mean error ratio")
    features_error: typing.Optional[float] = _doc(None, "eyes-nose-mouth mean error ratio")
    face_max: typing.Optional[float] = _doc(None, "face max error ratio")
    image: typing.Optional[float] = _doc(None, "face image error ratio (untextured)")


@dataclasses.dataclass
class MotionMeasure(Record):
    """One LOD of a rigged sample in motion (blender/motion.py)."""
    poses: typing.List[str] = _doc([], "the poses measured (frames of the character's action, or bent bones)")
    triangles: int = _doc(0, "the LOD's triangles")
    face_error: ErrorStats = _doc(None, "over the face box's vertices: the mean over the poses, the largest in any")
    body_error: ErrorStats = _doc(None, "over every other vertex, the same way")
    folds: typing.List[str] = _doc([], "bones whose vertices are, in motion, on average farther from the LOD than "
                                      "the level's mean body error as posed in the file, and twice as far as there")


@dataclasses.dataclass
class InMotion(Record):
    """One ratio of a rigged sample in motion: FaceKeep's simplifier against plain Decimate
    (applied to the rest mesh, then deformed by the same armature) at the same triangle count."""
    plain: MotionMeasure = _doc(None, "plain Decimate")
    simplifier: MotionMeasure = _doc(None, "FaceKeep's simplifier")
    face_vs_plain: typing.Optional[float] = _doc(None, "the simplifier's mean face error over plain's")
    body_vs_plain: typing.Optional[float] = _doc(None, "the simplifier's mean body error over plain's")


@dataclasses.dataclass
class EvalRow(Record):
    """One ratio of one sample."""
    ratio: float = _doc(0.0, "the share of triangles asked for")
    plain: Measure = _doc(None, "Blender's Decimate (Collapse) without weights")
    facekeep: Measure = _doc(None, "Decimate driven by FaceKeep's weights")
    simplifier: Measure = _doc(None, "FaceKeep's simplifier at plain's triangle count")
    facekeep_vs_plain: VsPlain = _doc(None, "facekeep over plain")
    simplifier_vs_plain: VsPlain = _doc(None, "simplifier over plain")
    in_motion: typing.Optional[InMotion] = _doc(None, "rigged samples: the same in motion")


@dataclasses.dataclass
class TradeoffRow(Record):
    """One Decimate strength."""
    strength: float = _doc(0.0, "Decimate's factor over the model height")
    face_error: float = _doc(0.0, "face mean error")
    body_error: float = _doc(0.0, "body mean error")
    face_ratio: float = _doc(0.0, "over plain's")
    body_ratio: float = _doc(0.0, "over plain's")
    triangles: int = _doc(0, "the LOD's triangles")


@dataclasses.dataclass
class Tradeoff(Record):
    """Face against body error for several Decimate strengths at one ratio."""
    ratio: float = _doc(0.0, "the ratio")
    default_strength: float = _doc(0.0, "the strength FaceKeep uses")
    rows: typing.List[TradeoffRow] = _doc([], "one per strength")


@dataclasses.dataclass
class EvalDetection(Record):
    """What the detection found on a sample."""
    status: str = _doc("", "ok or no_face")
    confidence: float = _doc(0.0, "as the report's")
    boxes: int = _doc(0, "as the report's")
    views: int = _doc(0, "as the report's")
    seconds: float = _doc(0.0, "the detection's time, file opening included")
    biased_max_score: float = _doc(0.0, "thesis §3.6.3")
    timings: typing.Dict[str, float] = _doc({}, "seconds per stage")
    quality: typing.Optional[DetectionQuality] = _doc(None, "against the face box (none for a negative)")
    feature_vertices: typing.Optional[int] = _doc(None, "vertices of the eyes-nose-mouth region")


@dataclasses.dataclass
class EvalSample(Record):
    """One sample of the evaluation."""
    name: str = _doc("", "the sample (blend_samples/manifest.json)")
    title: str = _doc("", "its title")
    height: float = _doc(0.0, "the model's height (errors are over it)")
    detection: EvalDetection = _doc(None, "what the detection found")
    ratios: typing.List[EvalRow] = _doc([], "one per ratio, highest first")
    verdict: str = _doc("", "which LOD a person would pick at the lowest ratio, and why")
    tradeoff: typing.Optional[Tradeoff] = _doc(None, "the strength trade-off")
    seconds: float = _doc(0.0, "the sample's time")
    error: typing.Optional[str] = _doc(None, "why the sample could not be evaluated")
    traceback: typing.Optional[str] = _doc(None, "that error's traceback")


@dataclasses.dataclass
class Evaluation(Record):
    """DIR/report.json of `facekeep evaluate` (report.html beside it shows the same)."""
    command: str = _doc("evaluate", "the command")
    ratios: typing.List[float] = _doc([], "the ratios")
    settings: dict = _doc({}, "the detection settings")
    decimate: dict = _doc({}, "the Decimate mapping's cap and strength")
    machine: str = _doc("", "host, cores and Blender version")
    samples: typing.List[EvalSample] = _doc([], "one per sample")


FILES = (("NAME.report.json", Report), ("a line of DIR/.facekeep/written", WrittenFile), ("summary.json", Summary), ("worker job file", Job),
         ("cluster task", TaskSpec), ('the object property "facekeep" (in the .blend)', StoredResult),
         ('the object property "facekeep_lod" (in the .blend)', LodLink), ("evaluate's report.json", Evaluation))


def describe():
    """docs/formats.md: every file kind's fields, from the classes."""
    lines = ["# The files FaceKeep writes", "",
             "Generated from `addon/facekeep/core/formats.py` (`PYTHONPATH=addon python3 -m facekeep.core.formats "
             "> docs/formats.md`); a test fails when this file and the classes differ.", "",
             f"Every JSON file carries `schema_version` (now {SCHEMA_VERSION}); a reader refuses a newer one.",
             "Fields a reader does not know are ignored; missing fields take the default shown.", ""]
    seen, todo = set(), [cls for _, cls in FILES]
    where = dict((cls, name) for name, cls in FILES)
    while todo:
        cls = todo.pop(0)
        if cls in seen:
            continue
        seen.add(cls)
        title = f"`{cls.__name__}`" + (f": {where[cls]}" if cls in where else "")
        doc = (cls.__doc__ or "").strip()
        if doc.startswith(cls.__name__ + "("):  # (the signature dataclasses gives an undocumented class)
            doc = ""
        lines += [f"## {title}", "", doc.splitlines()[0] if doc else "", "",
                  "| field | type | default | meaning |", "|---|---|---|---|"]
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            lines.append(f"| `{f.name}` | {_type_name(hints[f.name])} | `{json.dumps(default)}` | {f.metadata.get('doc', '')} |")
            for sub in _records_in(hints[f.name]):
                todo.append(sub)
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _records_in(hint):
    if isinstance(hint, type) and issubclass(hint, Record):
        return [hint]
    return [r for a in typing.get_args(hint) for r in _records_in(a)]


def _type_name(hint):
    if isinstance(hint, type):
        return {"str": "string", "int": "integer", "float": "number", "bool": "boolean", "dict": "object",
                "list": "array"}.get(hint.__name__, f"`{hint.__name__}`")
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Union:
        return " or ".join(_type_name(a) if a is not type(None) else "null" for a in args)
    if origin is list:
        return f"array of {_type_name(args[0])}"
    if origin is dict:
        return f"object of {_type_name(args[1])}"
    return str(hint)


if __name__ == "__main__":
    print(describe(), end="")
