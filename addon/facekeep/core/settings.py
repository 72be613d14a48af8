"""Detection settings: one dataclass shared by the panel, the operator and the batch command."""
import dataclasses
import os

from .errors import FaceKeepError

DEFAULT_CASCADE_DIRS = ("/usr/share/opencv4", "/usr/share/opencv", "/usr/local/share/opencv4")
DEFAULT_CASCADES = ("haarcascades/haarcascade_frontalface_alt2.xml",
                    "lbpcascades/lbpcascade_frontalface_improved.xml")
ENGINES = ("WORKBENCH", "EEVEE", "CYCLES")
PASSES = ("realistic", "shading", "occlusion")
UP_AXES = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1), "-X": (-1, 0, 0), "-Y": (0, -1, 0), "-Z": (0, 0, -1)}


@dataclasses.dataclass
class Settings:
    engine: str = "WORKBENCH"           # realistic pass engine; shading is Workbench, occlusion Cycles
    passes: tuple = ("realistic", "shading")
    sampling: str = "DYNAMIC"           # DYNAMIC (geosphere levels) or FIXED (lat/long grid)
    n_long: int = 8                     # FIXED
    n_lat: int = 3                      # FIXED
    hit_threshold: int = 3              # DYNAMIC: stop once this many views have face boxes
    max_level: int = 2                  # DYNAMIC: last geosphere level (0 = 4 views, 1 = +12, 2 = +48)
    resolution: int = 512               # square renders, pixels
    cascades: tuple = DEFAULT_CASCADES  # file names relative to cascade_dir, or absolute paths
    cascade_dir: str = ""               # "" = found automatically
    up_axis: str = "Z"
    close_iterations: int = 1
    keep_distance: float = 0.1          # fraction of model height (thesis §3.6.3)
    smooth_iterations: int = 0          # one-ring smoothing after the geodesic falloff
    saturation: float = 0.4             # importance mapping: the score fraction that maps to 1
    grow: float = 0.2                   # geodesic falloff width, fraction of the face region's size
    importance: float = 1.0             # A in 1 + A * d / d_max (.weights export)
    group_name: str = "FaceKeep"
    decimate_ratio: float = 0.1
    refine: bool = True                 # close-up views around the found face
    refine_views: int = 5
    head_closeups: bool = True          # when sampling agrees little (confidence < 2 x min): frame the top
    head_fraction: float = 0.2          # ... this share of the model's height
    cycles_samples: int = 16
    min_confidence: float = 0.25        # below it the result is reported as "no face"

    def validate(self):
        if self.engine not in ENGINES:
            raise FaceKeepError(f"engine must be one of {', '.join(ENGINES)}, got {self.engine!r}")
        unknown = [p for p in self.passes if p not in PASSES]
        if unknown or not self.passes:
            raise FaceKeepError(f"passes must be a non-empty subset of {', '.join(PASSES)}, got {self.passes!r}")
        if self.sampling not in ("DYNAMIC", "FIXED"):
            raise FaceKeepError(f"sampling must be DYNAMIC or FIXED, got {self.sampling!r}")
        if self.up_axis not in UP_AXES:
            raise FaceKeepError(f"up axis must be one of {', '.join(UP_AXES)}, got {self.up_axis!r}")
        for name, lo, hi in (("resolution", 64, 4096), ("n_long", 1, 64), ("n_lat", 1, 32),
                             ("hit_threshold", 1, 1000), ("max_level", 0, 4), ("refine_views", 0, 32),
                             ("close_iterations", 0, 20), ("smooth_iterations", 0, 100)):
            value = getattr(self, name)
            if not lo <= value <= hi:
                raise FaceKeepError(f"{name} must be in {lo}..{hi}, got {value}")
        if not 0 < self.saturation <= 1:
            raise FaceKeepError(f"saturation must be in (0, 1], got {self.saturation}")
        if not 0 <= self.grow <= 2:
            raise FaceKeepError(f"grow must be in [0, 2], got {self.grow}")
        if not 0 < self.decimate_ratio <= 1:
            raise FaceKeepError(f"decimate ratio must be in (0, 1], got {self.decimate_ratio}")
        if not self.group_name.strip():
            raise FaceKeepError("the vertex group name is empty")
        return self

    @property
    def up(self):
        return UP_AXES[self.up_axis]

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
        d = dataclasses.asdict(self)
        d["passes"] = list(self.passes)
        d["cascades"] = list(self.cascades)
        return d

    @classmethod
    def from_dict(cls, d):
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - fields
        if unknown:
            raise FaceKeepError(f"unknown settings: {', '.join(sorted(unknown))}")
        s = cls(**d)
        s.passes = tuple(s.passes)
        s.cascades = tuple(s.cascades)
        return s
