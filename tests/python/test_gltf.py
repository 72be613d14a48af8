"""core/gltf.py: a GLB read and written back bit for bit, and the LOD chain made in its JSON;
core/lod.py's switching coverages."""
import json
import struct

import pytest

from facekeep.core import gltf
from facekeep.core import lod as core_lod


def glb(doc, binary=b"\x01\x02\x03"):
    return gltf.write_glb(doc, binary)


def test_a_glb_round_trips():
    doc = {"asset": {"version": "2.0"}, "nodes": [{"name": "é"}]}
    data = glb(doc)
    assert len(data) % 4 == 0 and struct.unpack_from("<I", data, 8)[0] == len(data)
    back, binary = gltf.read_glb(data)
    assert back == doc and binary == b"\x01\x02\x03\x00"
    assert gltf.read_glb(gltf.write_glb(doc, None)) == (doc, None)
    for bad in (b"", b"glTF" + b"\0" * 16, b"x" * 40):
        with pytest.raises(ValueError):
            gltf.read_glb(bad)


def test_the_chain_takes_the_levels_out_of_the_scene():
    doc = {"scene": 0, "scenes": [{"nodes": [0, 4]}],
           "nodes": [{"name": "Rig", "children": [1, 2, 3]}, {"name": "Body"}, {"name": "Body_LOD1"},
                     {"name": "Body_LOD2"}, {"name": "Ground"}],
           "extensionsUsed": ["KHR_materials_emissive_strength"]}
    done = gltf.chain(doc, [("Body", ["Body_LOD1", "Body_LOD2", "Body_LOD9"], [0.5, 0.2, 0.1])])
    assert done == ["Body"]
    body = doc["nodes"][1]
    assert body["extensions"]["MSFT_lod"] == {"ids": [2, 3]}
    assert body["extras"]["MSFT_screencoverage"] == [0.5, 0.2, 0.0]  # (Body_LOD9 is not in the file)
    assert doc["nodes"][0]["children"] == [1] and doc["scenes"][0]["nodes"] == [0, 4]
    assert doc["extensionsUsed"] == ["KHR_materials_emissive_strength", "MSFT_lod"]
    json.dumps(doc)
    assert gltf.chain(doc, [("Head", ["Head_LOD1"], [0.5])]) == []  # (not in the file)
    # nothing to chain: the document is left as it was
    plain = {"nodes": [{"name": "A"}], "scenes": [{"nodes": [0]}]}
    assert gltf.chain(plain, [("A", ["A_LOD1"], [0.5])]) == [] and plain == {"nodes": [{"name": "A"}],
                                                                          "scenes": [{"nodes": [0]}]}


def test_switching_coverages():
    import numpy as np
    d = np.array([0.1, 0.3, 0.01, 0.02, np.nan])
    face = np.array([True, True, False, False, False])
    face_max, body_mean, body_max, unmeasured = core_lod.level_errors(d, face)
    assert (face_max, round(body_mean, 6), body_max, unmeasured) == (0.3, 0.015, 0.02, 1)
    # a character 1.8 units tall with a 1 mm face error at 1080 px: below 1.8 / (0.001 x 1080)
    assert core_lod.screen_coverage(0.001, 0.0005, 1.8) == 1.0
    assert core_lod.screen_coverage(0.01, 0.0005, 1.8) == pytest.approx(1.8 / (0.01 * 1080))
    assert core_lod.screen_coverage(0.001, 0.01, 1.8) == pytest.approx(1.8 / (0.01 * 1080))
    assert core_lod.screen_coverage(0.0, 0.0, 1.8) == 1.0
    assert core_lod.chain([0.8, 0.9, 0.2, 0.3]) == [0.8, 0.8, 0.2, 0.2]
    assert core_lod.level_errors(d[:0], face[:0]) == (0.0, 0.0, 0.0, 0)
