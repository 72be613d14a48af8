"""The panel's properties are built from core/settings.py: every field marked panel=True has a
property with the same default, range and choices, and the untouched panel gives the defaults."""
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

from facekeep.core.settings import Settings, panel_fields  # noqa: E402
from facekeep.ui.properties import OPEN_LOW_STEP  # noqa: E402

bpy.ops.wm.read_factory_settings(use_empty=True)
fkt.register()
rna = bpy.types.Scene.bl_rna.properties["facekeep"].fixed_type.properties
fkt.check(len(panel_fields()) >= 10, f"the panel shows {len(panel_fields())} settings")
for f in panel_fields():
    p = rna.get(f.name)
    fkt.check(p is not None, f"{f.name}: the panel has it")
    if p is None:
        continue
    same = abs(p.default - f.default) < 1e-6 if f.type is float else p.default == f.default
    fkt.check(same, f"{f.name}: default {p.default!r} == {f.default!r}")
    m = f.metadata
    if m["range"]:
        lo = m["range"][0] + (OPEN_LOW_STEP if m["open_low"] else 0)
        fkt.check(abs(p.hard_min - lo) < 1e-6 and abs(p.hard_max - m["range"][1]) < 1e-6,
                  f"{f.name}: range {p.hard_min}..{p.hard_max} == {lo}..{m['range'][1]}")
    if m["choices"]:
        fkt.check(tuple(i.identifier for i in p.enum_items) == tuple(m["choices"]), f"{f.name}: choices")
fkt.check(bpy.context.scene.facekeep.to_settings() == Settings(),
          "the untouched panel gives the default settings")


class _Layout:
    """Stands in for a panel's layout and records the properties it draws."""
    drawn = set()
    use_property_split = False

    def prop(self, data, name, **kw):
        _Layout.drawn.add(name)

    def __getattr__(self, name):  # column, row, box, label, operator, separator: all draw into this one
        return lambda *a, **kw: self


from facekeep.ui import panels  # noqa: E402
props = bpy.context.scene.facekeep
for sampling in ("FIXED", "DYNAMIC"):
    for detector in [i.identifier for i in rna["detector"].enum_items]:
        props.sampling, props.detector = sampling, detector
        for panel in (panels.VIEW3D_PT_facekeep, panels.VIEW3D_PT_facekeep_settings):
            panel.draw(type("P", (), {"layout": _Layout()})(), bpy.context)
every = {p.identifier for p in rna if p.identifier not in ("rna_type", "name")}
fkt.check(every <= _Layout.drawn, f"every panel setting has a widget (missing: {sorted(every - _Layout.drawn)})")

# Add Decimate measures the height along the up axis the run found (AUTO), not along Z
import json  # noqa: E402
from facekeep.blender import write  # noqa: E402
bpy.ops.mesh.primitive_cube_add()
cube = bpy.context.active_object
cube["facekeep"] = {"metrics_json": json.dumps({"up_axis": "Y"})}
fkt.check(tuple(write.detected_up([cube], Settings(up_axis="AUTO"))) == (0, 1, 0), "AUTO: the run's up axis")
fkt.check(tuple(write.detected_up([cube], Settings(up_axis="X"))) == (1, 0, 0), "a fixed up axis: the setting")
del cube["facekeep"]
fkt.check(tuple(write.detected_up([cube], Settings(up_axis="AUTO"))) == (0, 0, 1), "AUTO before a run: Z")
fkt.done()
