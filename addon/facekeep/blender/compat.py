"""Work-arounds for Debian's Blender 3.4 with Debian's Python packages."""
import warnings


def fix_numpy_bool():
    """Blender 3.4's glTF add-on still uses np.bool, which numpy 1.24 removed."""
    import numpy as np
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        missing = not hasattr(np, "bool")
    if missing:
        np.bool = bool
