"""File writes and batch planning without Blender: atomic writes leave nothing on failure,
inputs and foreign files are never replaced, one run per folder, stable names, --jobs caps."""
import json
import os

import pytest

from facekeep.core import batch, files
from facekeep.core.errors import FaceKeepError


def listing(d):
    return sorted(os.listdir(d))


def test_atomic_write_failure_leaves_nothing_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "a.json"
    files.write_json(target, {"v": 1})
    with pytest.raises(RuntimeError):
        with files.atomic_path(target, token="T1") as tmp:
            with open(tmp, "w") as f:
                f.write('{"v": 2')  # half written
            with open(tmp + "@", "w") as f:  # as Blender's saver leaves it
                f.write("x")
            raise RuntimeError("the writer failed")
    assert listing(tmp_path) == ["a.json"]
    assert json.loads(target.read_text()) == {"v": 1}


def test_atomic_write_needs_a_written_file(tmp_path):
    with pytest.raises(FaceKeepError, match="nothing was written"):
        with files.atomic_path(tmp_path / "b.glb"):
            pass  # an exporter that said FINISHED but wrote nothing
    assert listing(tmp_path) == []


def test_atomic_write_refuses_an_input_also_through_links(tmp_path):
    src = tmp_path / "char.blend"
    src.write_bytes(b"BLENDER original")
    hard = tmp_path / "hard.blend"
    os.link(src, hard)
    soft = tmp_path / "soft.blend"
    soft.symlink_to(src)
    for target in (src, hard, soft):
        with pytest.raises(FaceKeepError, match="never overwrites an input"):
            files.write_text(target, "replaced", protect=[str(src)])
    assert src.read_bytes() == b"BLENDER original"
    with pytest.raises(FaceKeepError, match="folder"):
        files.write_text(tmp_path, "x")


def test_remove_temps_by_run(tmp_path):
    for name in ("x.blend" + files.TEMP_MARK + "R1.blend", "x.blend" + files.TEMP_MARK + "R1.blend@",
                 "y.obj" + files.TEMP_MARK + "R2.obj"):
        (tmp_path / ("." + name)).write_text("")
    (tmp_path / "keep.blend").write_text("")
    assert len(files.remove_temps(str(tmp_path), "R1")) == 2
    assert len(files.remove_temps(str(tmp_path))) == 1
    assert listing(tmp_path) == ["keep.blend"]


def test_one_run_per_folder(tmp_path):
    a = files.OutputDir(tmp_path, "run-a").lock()
    with pytest.raises(files.FolderBusy, match="another FaceKeep run .*run-a"):
        files.OutputDir(tmp_path, "run-b").lock()
    a.unlock()
    files.OutputDir(tmp_path, "run-b").lock().unlock()


def test_conflicts_inputs_and_foreign_files(tmp_path):
    inp = tmp_path / "char.fbx"
    inp.write_bytes(b"fbx")
    (tmp_path / "char.blend").write_bytes(b"the artist's own file")
    out = files.OutputDir(tmp_path, "run-1", protect=[str(inp)])
    assert "overwrite the input" in out.conflict(str(inp))
    assert "not written by FaceKeep" in out.conflict(str(tmp_path / "char.blend"))
    assert out.conflict(str(tmp_path / "new.blend")) is None
    out.write_json(str(tmp_path / "mine.json"), {})
    assert out.conflict(str(tmp_path / "mine.json")) is None  # FaceKeep wrote it: may be replaced
    # planning: the .fbx export would be the input, the .blend is the artist's
    items = batch.plan([str(inp)], [str(inp)], out, ("fbx",))
    assert items[0].name == "char" and "char.blend" in items[0].conflict
    items = batch.plan([str(inp)], [str(inp)], files.OutputDir(tmp_path / "o", "r", protect=[str(inp)]), ("fbx",))
    assert items[0].conflict is None


def test_names_are_stable_across_runs(tmp_path):
    a, b = str(tmp_path / "a" / "x.blend"), str(tmp_path / "b" / "x.blend")
    both = batch.output_names([a, b])
    assert both[0] != both[1] and all(n.startswith("x_") for n in both)
    # a later run with one of them into the same folder keeps the name an earlier run gave it
    assert batch.output_names([a], previous={a: both[0], b: both[1]}) == [both[0]]
    # a new input whose stem an earlier run gave another input gets a name of its own
    c = str(tmp_path / "c" / "x.blend")
    assert batch.output_names([c], previous={a: "x"})[0].startswith("x_")
    assert batch.output_names([a], previous={a: "x"}) == ["x"]


def test_previous_names_read_from_reports(tmp_path):
    out = files.OutputDir(tmp_path, "r1")
    out.write_json(batch.report_path(str(tmp_path), "x_12345678"),
                   {"input": "/lib/a/x.blend", "name": "x_12345678", "status": "ok"})
    (tmp_path / "junk.report.json").write_text("{not json")
    assert batch.previous_names(str(tmp_path)) == {"/lib/a/x.blend": "x_12345678"}
    assert batch.read_report(batch.report_path(str(tmp_path), "x_12345678"), run_id="r2") is None


def test_jobs_are_capped_by_inputs_cores_and_memory():
    assert batch.worker_slots(8, 3, cpus=16, mem_available=64 << 30) == 3
    assert batch.worker_slots(8, 100, cpus=2, mem_available=64 << 30) == 2
    assert batch.worker_slots(8, 100, cpus=16, mem_available=3 * batch.WORKER_MEMORY) == 3
    assert batch.worker_slots(8, 100, cpus=16, mem_available=1) == 1
