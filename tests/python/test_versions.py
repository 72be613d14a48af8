"""The version is written in several places (the add-on's bl_info, the extension manifest,
CMake's project, the native module built from it); they must say the same."""
import pathlib
import re

import facekeep

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_every_version_says_the_same(fk):
    bl_info = ".".join(str(x) for x in facekeep.bl_info["version"])
    manifest = re.search(r'^version\s*=\s*"([^"]+)"', (ROOT / "addon" / "facekeep" / "blender_manifest.toml")
                         .read_text(), re.M).group(1)
    cmake = re.search(r"project\(FaceKeep VERSION ([0-9.]+)", (ROOT / "CMakeLists.txt").read_text()).group(1)
    assert bl_info == manifest == cmake == fk.__version__, (bl_info, manifest, cmake, fk.__version__)
