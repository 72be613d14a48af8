"""The artist's path in a real Blender window (run under Xvfb by tests/blender/run.sh):
Detect Face pressed in the 3D View runs modally with progress and writes the group;
Esc in the middle of a second run cancels it and leaves the file as it was. Takes a
screenshot of the FaceKeep tab. Exits 0 when every check passed."""
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

SHOT = os.environ.get("FACEKEEP_UI_SHOT", os.path.join(fkt.ROOT, "build", "ui_panel.png"))
state = {"phase": "start", "t": time.time(), "before": None}


def view3d():
    win = bpy.context.window_manager.windows[0]
    area = next(a for a in win.screen.areas if a.type == 'VIEW_3D')
    region = next(r for r in area.regions if r.type == 'WINDOW')
    return win, area, region


def finish(ok):
    print("UI TEST", "PASSED" if ok else "FAILED", flush=True)
    os._exit(0 if ok and not fkt._failures else 1)


def tick():
    try:
        return step()
    except Exception as exc:  # a broken test must not hang the window
        import traceback
        traceback.print_exc()
        fkt.check(False, f"exception: {exc}")
        finish(False)


def step():
    win, area, region = view3d()
    victim = bpy.data.objects["Victim"]
    if state["phase"] == "start":
        area.spaces[0].show_region_ui = True
        fkt.select([victim])
        with bpy.context.temp_override(window=win, area=area, region=region):
            res = bpy.ops.object.facekeep_detect('INVOKE_DEFAULT')
        fkt.check(res == {'RUNNING_MODAL'}, f"Detect Face runs modally ({res})")
        state.update(phase="running", t=time.time())
        return 0.5
    if state["phase"] == "running":
        if "FaceKeep" in victim.vertex_groups and "facekeep" in victim:
            fkt.check(victim["facekeep"]["status"] == "ok", "the modal run found the face")
            fkt.check(not any(s.name.startswith("FaceKeep render") for s in bpy.data.scenes),
                      "the render scene is gone")
            # Review Weights, framed on the head, with the FaceKeep tab open (a click on its tab)
            with bpy.context.temp_override(window=win, area=area, region=region):
                fkt.check(bpy.ops.object.facekeep_review() == {'FINISHED'}, "Review Weights")
                r3d = area.spaces[0].region_3d
                r3d.view_perspective = 'PERSP'
                r3d.view_rotation = (0.7071, 0.7071, 0.0, 0.0)  # from the front (-Y)
                r3d.view_location = (0.0, -0.1, 1.68)
                r3d.view_distance = 0.9
            ui = next(r for r in area.regions if r.type == 'UI')
            tab_x = ui.x + ui.width - 8
            state.update(phase="click", tab_x=tab_x, ui=(ui.x, ui.y, ui.width, ui.height))
            return 1.0
        if time.time() - state["t"] > 300:
            fkt.check(False, "the modal run finished within 300 s")
            finish(False)
        return 0.5
    if state["phase"] == "click":
        x, y, w, h = state["ui"]
        # the category tabs run down the region's right edge: Item, Tool, View, FaceKeep
        win.event_simulate(type='MOUSEMOVE', value='NOTHING', x=x + w - 8, y=y + h - 185)
        win.event_simulate(type='LEFTMOUSE', value='PRESS', x=x + w - 8, y=y + h - 185)
        win.event_simulate(type='LEFTMOUSE', value='RELEASE', x=x + w - 8, y=y + h - 185)
        state["phase"] = "shot"
        return 1.0
    if state["phase"] == "shot":
        with bpy.context.temp_override(window=win, area=area, region=region):
            bpy.ops.screen.screenshot(filepath=SHOT)
            bpy.ops.object.mode_set(mode='OBJECT')
        fkt.check(os.path.exists(SHOT), f"screenshot of the panel: {SHOT}")
        if True:
            # a second run, cancelled with Esc after a few renders (0.5 s)
            victim.vertex_groups.remove(victim.vertex_groups["FaceKeep"])
            del victim["facekeep"]
            state["before"] = fkt.datablocks()
            with bpy.context.temp_override(window=win, area=area, region=region):
                bpy.ops.object.facekeep_detect('INVOKE_DEFAULT')
            state.update(phase="cancel", t=time.time())
            return 0.5
    if state["phase"] == "cancel":
        # Esc in the middle of the run: its render scene is there (a run of the victim takes
        # ~2.5 s; Esc at a fixed 3 s came after its end once rendering got faster)
        fkt.check(any(s.name.startswith("FaceKeep render") for s in bpy.data.scenes),
                  "the second run was still going when Esc was pressed")
        win.event_simulate(type='ESC', value='PRESS')
        win.event_simulate(type='ESC', value='RELEASE')
        state.update(phase="after_cancel", t=time.time())
        return 2.0
    if state["phase"] == "after_cancel":
        fkt.check("FaceKeep" not in victim.vertex_groups and "facekeep" not in victim, "Esc wrote nothing")
        changes = fkt.diff_datablocks(state["before"], fkt.datablocks())
        fkt.check(not changes, f"Esc left no data-block behind ({changes})")
        finish(True)
    return None


fkt.open_sample("victim")
bpy.context.scene.facekeep.refine = True
bpy.app.timers.register(tick, first_interval=2.0)
