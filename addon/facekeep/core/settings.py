"""Detection settings: the one place where a setting's name, type, default, range, choices and
help text are written (no bpy).

Each field of `Settings` is declared with `setting(...)`; from that metadata come the
validation (`Settings.validate`), the command-line options (`core.batch`, `add_cli_options`),
the JSON sent to batch workers (`to_dict` / `from_dict`) and the Blender panel's properties
(`ui/properties.py` builds them from the fields marked `panel=True`). Adding a setting means
adding one `setting(...)` line here.
"""
import dataclasses
import os

from .errors import FaceKeepError

DEFAULT_CASCADE_DIRS = ("/usr/share/opencv4", "/usr/share/opencv", "/usr/local/share/opencv4")
DEFAULT_CASCADES = ("haarcascades/haarcascade_frontalface_alt2.xml",
                    "lbpcascades/lbpcascade_frontalface_improved.xml")
ENGINES = ("WORKBENCH", "EEVEE", "CYCLES")
PASSES = ("realistic", "shading", "occlusion")
SAMPLINGS = ("DYNAMIC", "FIXED")
MORE_PASSES = ("WHEN_NEEDED", "ALWAYS")
DETECTORS = ("CASCADES", "CNN", "BOTH", "HYBRID")
CNN_MODELS = ("BACK", "FRONT", "BOTH")
UP_AXES = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1), "-X": (-1, 0, 0), "-Y": (0, -1, 0), "-Z": (0, 0, -1)}


def setting(default, help, *, range=None, choices=None, label=None, panel=False, cli=None, open_low=False):
    """A Settings field. range: (lo, hi) inclusive for numbers (open_low: lo itself excluded);
    choices: allowed values (for a tuple field: allowed items); label: the panel's name;
    panel: shown as a property in the panel; cli: the option name (without --), False for none."""
    meta = {"help": help, "range": range, "choices": choices, "label": label, "panel": panel, "cli": cli,
            "open_low": open_low}
    if isinstance(default, tuple):
        return dataclasses.field(default_factory=lambda: default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


@dataclasses.dataclass
class Settings:
    engine: str = setting("WORKBENCH", "render engine of the realistic (textured) pass; shading is Workbench, "
                          "occlusion Cycles", choices=ENGINES, label="Engine", panel=True)
    passes: tuple = setting(("realistic", "shading"), "passes rendered per view, in order", choices=PASSES)
    more_passes: str = setting("WHEN_NEEDED", "ALWAYS: every pass in every view (the thesis); WHEN_NEEDED: "
                               "the first pass alone, the others only when its sampling views agree little "
                               "(then over those views again and in every later view)", choices=MORE_PASSES)
    sampling: str = setting("DYNAMIC", "DYNAMIC: geosphere levels until enough views found a face; FIXED: a "
                            "latitude/longitude grid", choices=SAMPLINGS, label="Sampling", panel=True)
    n_long: int = setting(8, "FIXED sampling: longitudes", range=(1, 64), label="Longitudes", panel=True)
    n_lat: int = setting(3, "FIXED sampling: latitudes", range=(1, 32), label="Latitudes", panel=True)
    hit_threshold: int = setting(3, "DYNAMIC sampling: stop once this many view directions found a face",
                                 range=(1, 1000), label="Hit Views", panel=True)
    max_level: int = setting(2, "DYNAMIC sampling: last geosphere level (0: 4 views, 1: +12, 2: +48, 3: +192)",
                             range=(0, 4), label="Max Level", panel=True)
    resolution: int = setting(256, "square renders, pixels (BlazeFace reads 256 or 128)", range=(64, 4096),
                              label="Resolution", panel=True)
    detector: str = setting("HYBRID", "CASCADES: OpenCV's Haar/LBP cascades (the thesis); CNN: MediaPipe's "
                            "BlazeFace, with landmarks; BOTH: every box of both in every view; HYBRID: BlazeFace "
                            "in every view, the cascades too in the close-ups (the cascades alone when the "
                            "BlazeFace model is missing)", choices=DETECTORS, label="Detector", panel=True)
    cnn_model: str = setting("BOTH", "BlazeFace model: BACK (256 px input, faces small in the frame), FRONT "
                             "(128 px, faces filling the frame: head-only models) or BOTH", choices=CNN_MODELS)
    cascades: tuple = setting(DEFAULT_CASCADES, "cascade files, relative to the cascade folder or absolute")
    cascade_dir: str = setting("", "folder holding haarcascades/ and lbpcascades/ (empty: found automatically)")
    up_axis: str = setting("AUTO", "the character's up axis; AUTO: found from BlazeFace's landmarks on six "
                           "probe views (Z when no face with landmarks is seen there)", choices=tuple(UP_AXES) + ("AUTO",), label="Up Axis",
                           panel=True, cli="up")
    close_iterations: int = setting(1, "morphological closing iterations (thesis §3.6.1)", range=(0, 20))
    keep_distance: float = setting(0.1, "groups within this fraction of the model height of the dominant one "
                                   "are kept (thesis §3.6.3)", range=(0.0, 1.0))
    smooth_iterations: int = setting(0, "one-ring smoothing after the geodesic falloff", range=(0, 100))
    saturation: float = setting(0.4, "importance mapping: the score fraction that maps to 1", range=(0.0, 1.0),
                                open_low=True)
    grow: float = setting(0.2, "geodesic falloff width, fraction of the face region's size", range=(0.0, 2.0))
    mirror: bool = setting(True, "the weights mirrored about the plane between BlazeFace's eyes, so that both "
                           "halves of a face weigh alike (nothing to mirror without the CNN's landmarks)")
    importance: float = setting(1.0, "A in the exported weights 1 + A * importance", range=(0.0, 100.0),
                                label="Importance", panel=True)
    group_name: str = setting("FaceKeep", "the vertex group that receives the importance", label="Vertex Group",
                              panel=True)
    decimate_ratio: float = setting(0.1, "Decimate ratio (share of triangles kept)", range=(0.0, 1.0),
                                    open_low=True, label="Ratio", panel=True, cli=False)
    refine: bool = setting(True, "close-up views around the found face, scored again", label="Close-ups",
                           panel=True)
    refine_views: int = setting(5, "how many close-up views", range=(0, 9))
    head_closeups: bool = setting(True, "when the sampling views agree little (as core.verdict.agrees_little says), "
                                  "frame the top of the model from around it")
    head_fraction: float = setting(0.2, "the head close-ups frame this share of the model's height",
                                   range=(0.0, 1.0), open_low=True)
    cycles_samples: int = setting(16, "Cycles samples of the occlusion (and a Cycles realistic) pass",
                                  range=(1, 4096))
    min_confidence: float = setting(0.25, "below this confidence the result is reported as no face",
                                    range=(0.0, 1.0))

    def validate(self):
        for f in dataclasses.fields(self):
            check_value(f, getattr(self, f.name))
        if not self.group_name.strip():
            raise FaceKeepError("the vertex group name is empty")
        return self

    @property
    def up(self):
        """The up vector; AUTO is resolved by each run (Result.metrics.up_axis), Z until then."""
        return UP_AXES.get(self.up_axis, UP_AXES["Z"])

    def cascade_paths(self):
        """Absolute paths of the cascades; a FaceKeepError naming any that is missing."""
        dirs = [self.cascade_dir] if self.cascade_dir else list(DEFAULT_CASCADE_DIRS)
        paths = []
        for name in self.cascades:
            if os.path.isabs(name):
                candidates = [name]
            else:
                candidates = [os.path.join(d, name) for d in dirs]
            found = next((c for c in candidates if os.path.isfile(c)), None)
            if found is None:
                where = candidates[0] if len(candidates) == 1 else f"any of {', '.join(dirs)}"
                raise FaceKeepError(f"cascade file {name!r} not found in {where} "
                                    "(Debian: apt-get install opencv-data, or set the cascade folder "
                                    "in the add-on preferences)")
            paths.append(found)
        if not paths:
            raise FaceKeepError("no cascade files are selected")
        return paths

    def to_dict(self):
        return {f.name: list(v) if isinstance(v, tuple) else v
                for f, v in ((f, getattr(self, f.name)) for f in dataclasses.fields(self))}

    @classmethod
    def from_dict(cls, d):
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = set(d) - set(fields)
        if unknown:
            raise FaceKeepError(f"unknown settings: {', '.join(sorted(unknown))}")
        return cls(**{k: tuple(v) if fields[k].type in (tuple, "tuple") else v for k, v in d.items()})


def _kind(field):
    """The field's type (a type, or its name under postponed annotations)."""
    return field.type if isinstance(field.type, type) else {"int": int, "float": float, "str": str,
                                                             "bool": bool, "tuple": tuple}[field.type]


def check_value(field, value):
    """A FaceKeepError naming the setting when value breaks its field's type, range or choices."""
    m, name = field.metadata, field.name
    kind = _kind(field)
    ok_type = (isinstance(value, kind) and not (kind is int and isinstance(value, bool))) or \
        (kind is float and isinstance(value, int) and not isinstance(value, bool))
    if not ok_type:
        raise FaceKeepError(f"{name} must be a {kind.__name__}, got {value!r}")
    if m["choices"] is not None:
        if kind is tuple:
            bad = [v for v in value if v not in m["choices"]]
            if bad or not value:
                raise FaceKeepError(f"{name} must be a non-empty subset of {', '.join(m['choices'])}, got {value!r}")
        elif value not in m["choices"]:
            raise FaceKeepError(f"{name} must be one of {', '.join(m['choices'])}, got {value!r}")
    if m["range"] is not None:
        lo, hi = m["range"]
        if not (lo < value <= hi if m["open_low"] else lo <= value <= hi):
            raise FaceKeepError(f"{name} must be in {'(' if m['open_low'] else '['}{lo}, {hi}], got {value}")


def fields():
    return dataclasses.fields(Settings)


def from_pairs(items):
    """Validated Settings from "name=value" strings (the benchmark scripts' --set): a bool is
    1/true/yes, a tuple comma-separated."""
    kinds = {f.name: _kind(f) for f in fields()}
    values = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in kinds:
            raise FaceKeepError(f"--set {item!r}: expected NAME=VALUE with NAME one of {', '.join(sorted(kinds))}")
        kind = kinds[name]
        try:
            values[name] = (value.lower() in ("1", "true", "yes") if kind is bool else
                            tuple(value.split(",")) if kind is tuple else kind(value))
        except ValueError:
            raise FaceKeepError(f"--set {item!r}: {value!r} is not a {kind.__name__}") from None
    return Settings(**values).validate()


def panel_fields():
    """The settings the panel shows as properties of their own."""
    return [f for f in fields() if f.metadata["panel"]]
