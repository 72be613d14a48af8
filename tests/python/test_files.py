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
    """"Whole files or none": a writer that fails leaves neither its half-written file nor
    Blender's NAME@, and the file it was to replace stays as it was."""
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
    """"Inputs are only read": a target that is an input, also through a hard or a symbolic
    link, is refused and the input keeps its bytes."""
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


# -- the output folder as a hostile or careless user leaves it -----------------------------

def _outside(tmp_path):
    """A folder outside the output folder, holding a file that must stay as it is."""
    d = tmp_path / "elsewhere"
    d.mkdir()
    (d / "precious.txt").write_text("keep me")
    return d


def _untouched(d):
    return listing(d) == ["precious.txt"] and (d / "precious.txt").read_text() == "keep me"


@pytest.mark.parametrize("planted", ["lock", "written", "folder"])
def test_links_in_the_state_folder_are_refused_and_nothing_lands_outside(tmp_path, planted):
    """"Nothing FaceKeep writes lands outside --output-dir": a link at .facekeep/lock,
    .facekeep/written, or .facekeep itself, pointing elsewhere, is refused with the reason; the
    file or folder it points to is neither truncated, appended to nor written into."""
    outside = _outside(tmp_path)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    state = out_dir / files.STATE_DIR
    if planted == "folder":
        state.symlink_to(outside)
    else:
        state.mkdir()
        (state / planted).symlink_to(outside / "precious.txt")
    out = files.OutputDir(out_dir, "R1")
    with pytest.raises(FaceKeepError, match="link"):
        out.lock()
        out.write_json(str(out_dir / "x.report.json"), {"status": "ok"})  # (records in the ledger)
    out.unlock()
    assert _untouched(outside)


def test_a_state_folder_that_is_a_file_is_refused(tmp_path):
    (tmp_path / files.STATE_DIR).write_text("not a folder")
    with pytest.raises(FaceKeepError, match="not a folder"):
        files.OutputDir(tmp_path, "R1").lock()


def _blender_save_over(path, data):
    """What Blender's save does: write a new file and rename it onto the name (a new inode)."""
    tmp = str(path) + "@"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def test_an_edit_saved_over_an_output_is_never_replaced(tmp_path):
    """"A file FaceKeep did not write is never replaced": the artist opens DIR/NAME.blend,
    touches up the weights, saves; the next run refuses that output (with the reason) instead
    of replacing the edit. Also an edit written into the same file in place (same inode).
    --force (OutputDir force) replaces it; an input, a folder or a link never."""
    target = tmp_path / "char.blend"
    out = files.OutputDir(tmp_path, "R1")
    with out.atomic(str(target)) as tmp:
        open(tmp, "wb").write(b"BLENDER by FaceKeep")
    assert out.conflict(str(target)) is None  # FaceKeep's own, unchanged: may be replaced
    _blender_save_over(target, b"BLENDER edited by the artist")
    again = files.OutputDir(tmp_path, "R2")
    assert "changed after FaceKeep wrote it" in again.conflict(str(target))
    with pytest.raises(FaceKeepError, match="changed after FaceKeep wrote it"):
        with again.atomic(str(target)) as tmp:
            open(tmp, "wb").write(b"BLENDER new run")
    assert target.read_bytes() == b"BLENDER edited by the artist"
    # written into in place: same inode, other size and time
    with out.atomic(str(tmp_path / "b.weights")) as tmp:
        open(tmp, "w").write("object \"a\" 1\n1.0\n")
    with open(tmp_path / "b.weights", "a") as f:
        f.write("2.0\n")
    assert "changed" in files.OutputDir(tmp_path, "R3").conflict(str(tmp_path / "b.weights"))
    forced = files.OutputDir(tmp_path, "R4", force=True)
    assert forced.conflict(str(target)) is None
    forced.write_json(str(target), {"replaced": True})
    assert json.loads(target.read_text()) == {"replaced": True}


def test_a_forged_ledger_line_is_no_licence(tmp_path):
    """A ledger line naming the artist's file, with no identity or a made-up one, or the
    identity of another file, does not make that file replaceable."""
    artist = tmp_path / "char.blend"
    artist.write_bytes(b"the artist's own file")
    other = tmp_path / "other.blend"
    other.write_bytes(b"x")
    files.OutputDir(tmp_path, "R0")._state_fd()
    with open(tmp_path / files.STATE_DIR / "written", "a") as f:
        f.write(json.dumps({"name": "char.blend", "run": "forged"}) + "\n")
        f.write(json.dumps({"name": "char.blend", "run": "forged", "id": [1, 2, 3, 4]}) + "\n")
        f.write(json.dumps({"name": "char.blend", "run": "forged", "id": files.identity(other)}) + "\n")
        f.write("{broken\n")
    out = files.OutputDir(tmp_path, "R1")
    assert "changed after FaceKeep wrote it" in out.conflict(str(artist))
    with pytest.raises(FaceKeepError):
        out.write_json(str(artist), {})
    assert artist.read_bytes() == b"the artist's own file"


def test_a_link_in_the_output_folder_is_not_a_target(tmp_path):
    outside = _outside(tmp_path)
    (tmp_path / "char.blend").symlink_to(outside / "precious.txt")
    out = files.OutputDir(tmp_path, "R1", force=True)
    assert "is a link" in out.conflict(str(tmp_path / "char.blend"))
    assert _untouched(outside)


def test_a_file_that_appears_after_planning_is_not_replaced(tmp_path):
    """The check is made again when the file is put in place, not only when the run is planned."""
    out = files.OutputDir(tmp_path, "R1")
    target = str(tmp_path / "char.blend")
    assert out.conflict(target) is None
    with pytest.raises(FaceKeepError, match="not written by FaceKeep"):
        with out.atomic(target) as tmp:
            open(tmp, "w").write("FaceKeep's")
            open(target, "w").write("saved meanwhile")
    assert open(target).read() == "saved meanwhile"
    assert listing(tmp_path) == ["char.blend"]  # (no temporary left)


@pytest.mark.parametrize("stem", ["a" * 210, "é" * 120, "x" * 255])
def test_a_name_too_long_for_the_file_system_is_shortened(tmp_path, stem):
    """"One bad file costs one file": a 210-character stem (or a 240-byte one in UTF-8) would
    make FaceKeep's temporary names too long for the file system; the name is shortened the
    same way in every run, and every output of it can be written."""
    limit = batch.stem_limit(str(tmp_path))
    inp = f"/lib/{stem[:250]}.blend"
    (name,) = batch.output_names([inp], limit=limit)
    assert len(name.encode()) <= limit and name == batch.output_names([inp], limit=limit)[0]
    out = files.OutputDir(tmp_path, files.new_token())
    item = batch.plan([inp], [inp], out, ("weights", "glb", "fbx", "obj"))[0]
    assert item.conflict is None
    for target in item.outputs:
        with out.atomic(target) as tmp:
            open(tmp, "w").write("x")
            open(tmp + "@", "w").write("x")  # Blender's saver's name, the longest of all
    assert len(listing(tmp_path)) == 1 + len(item.outputs)
    # two long stems that share their first 200 bytes stay two names
    a, b = batch.output_names(["/l/" + "q" * 230 + "1.obj", "/l/" + "q" * 230 + "2.obj"], limit=limit)
    assert a != b


def test_a_closed_cluster_run_takes_no_late_file(tmp_path):
    """A task of a cluster run (joined) still running when its client has written the summary
    (a lost scheduler, a hung worker) cannot put a file in place any more."""
    client = files.OutputDir(tmp_path, "RUN").open_run()
    task = files.OutputDir(tmp_path, "RUN", joined=True)
    task.write_json(str(tmp_path / "a.report.json"), {"status": "ok"})
    client.close_run()
    with pytest.raises(FaceKeepError, match="closed"):
        task.write_json(str(tmp_path / "b.report.json"), {"status": "ok"})
    assert not (tmp_path / "b.report.json").exists()
    assert files.remove_temps(str(tmp_path)) == []


def test_the_ledger_is_read_incrementally(tmp_path):
    out = files.OutputDir(tmp_path, "R1")
    out.write_json(str(tmp_path / "a.json"), {})
    assert set(out.written()) == {"a.json"}
    files.OutputDir(tmp_path, "R2").write_json(str(tmp_path / "b.json"), {})
    assert set(out.written()) == {"a.json", "b.json"}
    os.remove(tmp_path / files.STATE_DIR / "written")
    assert out.written() == {}


def test_workers_start_only_while_their_measured_memory_fits():
    """--jobs assumes no fixed size per worker once workers were measured: with workers that
    need 3 GiB, another starts only when the memory free now covers it and what the running
    ones may still grow by (else the kernel kills one); a run with none running may always
    start one."""
    gib = 1 << 30
    assert batch.fits(1 * gib, 8 * gib, [0.5 * gib] * 3)           # the default guess: 1 GiB each
    # 4 GiB free now; the two running (at 2 and 1 GiB) may still take 1 + 2 of them
    assert not batch.fits(3 * gib, 4 * gib, [2 * gib, 1 * gib])
    assert batch.fits(3 * gib, 6 * gib, [2 * gib, 1 * gib])
    w = batch._Workers("blender", "cli", "/tmp", {})
    assert w.need() == batch.WORKER_MEMORY and w.may_start(available=0)  # none running
    w.peak = 3 * gib
    w.running = [(type("P", (), {"pid": os.getpid()})(), [])]
    assert w.need([2 * gib]) == 3 * gib and w.need([4 * gib]) == 4 * gib
    assert not w.may_start(available=2 * gib) and w.may_start(available=64 * gib)


def test_a_worker_s_peak_memory_is_measured(tmp_path):
    """The coordinator reaps its workers itself (wait4) to read their peak memory."""
    import subprocess
    import sys
    w = batch._Workers("blender", "cli", str(tmp_path), {})
    proc = subprocess.Popen([sys.executable, "-c", "b = bytearray(200 << 20); b[::4096] = b'x' * len(b[::4096])"])
    w.running = [(proc, ["item"])]
    for _ in range(200):
        done = w.finished()
        if done:
            break
        __import__("time").sleep(0.05)
    assert done and done[0][0].returncode == 0 and w.peak >= 200 << 20 and not w.running


def test_what_this_run_wrote_is_known_as_this_runs(tmp_path):
    """The stopped run removes what it wrote of a half-done input: only files this run put in
    place and nobody changed since count as its own."""
    target = tmp_path / "char.blend"
    out = files.OutputDir(tmp_path, "R1")
    with out.atomic(str(target)) as tmp:
        open(tmp, "wb").write(b"BLENDER by FaceKeep")
    assert out.written_by_this_run(str(target))
    assert not files.OutputDir(tmp_path, "R2").written_by_this_run(str(target))  # (another run's)
    assert not out.written_by_this_run(str(tmp_path / "other.blend"))
    _blender_save_over(target, b"BLENDER edited by the artist")
    assert not out.written_by_this_run(str(target))
