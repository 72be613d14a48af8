"""The JSON files FaceKeep writes, as classes (no bpy): one dataclass per kind of file, with
to_dict / from_dict, and a schema_version in every file (as glTF's asset.version).

    NAME.report.json   Report      one input of a batch run
    summary.json       Summary     the whole run, an Entry per input
    worker job file    Job         what the coordinator hands a worker (items: JobItem)
    report "lods"      LodReport   what Make LODs made, a LodLevel per ratio
    obj["facekeep"]    StoredResult  what Detect Face left on each character object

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


@dataclasses.dataclass
class LodReport(Record):
    """What Make LODs made (the report's `lods`)."""
    ratios: typing.List[LodLevel] = _doc([], "one per ratio, in the order given")
    objects: typing.List[str] = _doc([], "the character's objects the LODs were made of")
    unbound_modifiers: typing.Dict[str, typing.List[str]] = _doc(
        {}, "object -> its modifiers with bind data that were left off its LODs")
    notes: typing.List[str] = _doc([], "what an artist should hear (ratios not reached, objects dropped, ...)")


# -- one input ----------------------------------------------------------------------------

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
    biased_max_score: typing.Optional[float] = _doc(None, "thesis §3.6.3")
    metrics: dict = _doc({}, "everything the detection measured (core.pipeline.Metrics)")
    seconds: dict = _doc({}, "seconds per stage, Blender's start-up included when this process had one")
    settings: dict = _doc({}, "the detection settings (core.settings.Settings)")
    outputs: typing.List[str] = _doc([], "the files written for this input (absolute paths), the report not included")
    lods: typing.Optional[LodReport] = _doc(None, "what --lods made")
    input_identity: typing.Optional[dict] = _doc(None, "size, SHA-256 and stat of the input: what --resume compares")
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
                   confidence=report.confidence, report=report_path, outputs=list(report.outputs),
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
    total: int = _doc(0, "inputs of the whole run (for the progress lines)")
    force: bool = _doc(False, "--force")
    joined: bool = _doc(False, "a task of a cluster run (writes only while its client keeps the run open)")
    coordinator_pid: int = _doc(0, "the coordinator's process (a worker ends with it)")
    items: typing.List[JobItem] = _doc([], "this worker's inputs")

    OUTPUT_OPTIONS = ("settings", "objects", "decimate", "export", "lods")

    def output_options(self):
        """Every option that changes what is written for an input (a report records them)."""
        return {k: getattr(self, k) for k in self.OUTPUT_OPTIONS}


# -- on the object ------------------------------------------------------------------------

@dataclasses.dataclass
class StoredResult(Record):
    """The object's custom property `facekeep` after Detect Face (an ID property group: the
    nested parts are kept as JSON strings, `<field>_json`, which ID properties hold as they are)."""
    status: str = _doc("no_face", "ok or no_face")
    confidence: float = _doc(0.0, "as the report's")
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


FILES = (("NAME.report.json", Report), ("summary.json", Summary), ("worker job file", Job),
         ('the object property "facekeep" (in the .blend)', StoredResult))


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
        lines += [f"## {title}", "", (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else "", "",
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
