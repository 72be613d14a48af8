"""The JSON files FaceKeep writes (core/formats.py): each kind round-trips through its class,
carries schema_version, refuses a newer schema, and docs/formats.md is what the classes say."""
import dataclasses
import json
import pathlib

import pytest

from facekeep.core import batch, files, formats
from facekeep.core.formats import (Character, DetectionQuality, Entry, ErrorStats, EvalDetection, EvalRow, EvalSample,
                                   Evaluation, Identity, InMotion, Job, JobItem, LodLevel, LodLink, LodReport, Measure,
                                   MotionMeasure, ObjectCount, Report, Summary, TaskSpec, Tradeoff, TradeoffRow, VsPlain)

DOC = pathlib.Path(__file__).resolve().parents[2] / "docs" / "formats.md"


def samples():
    lods = LodReport(ratios=[LodLevel(ratio=0.5, level=1, objects=["Body_LOD1"], triangles=10, kept=0.5)],
                     objects=["Body"], unbound_modifiers={"Body": ["Skin (Surface Deform)"]}, notes=["n"])
    rep = Report(input="/in/a.blend", name="a", status="ok", message="face found", run_id="R",
                 objects=[ObjectCount(name="Body", vertices=3, face_vertices=1)], confidence=0.9,
                 metrics={"up_axis": "Z"}, seconds={"total": 1.0}, outputs=["/o/a.blend"], lods=lods,
                 input_identity=Identity(size=1, sha256="x", stat=[1, 2, 3, 4]), options={"lods": [0.5]},
                 character=Character(objects=["Body"], left_out={"Prop": "apart"}, groups_screened=2))
    summary = Summary(run_id="R", inputs=1, counts=Summary.count([Entry.of(rep.input, rep.name, rep)]),
                      results=[Entry.of(rep.input, rep.name, rep, "/o/a.report.json")], shard=[0, 2])
    job = Job(run_id="R", output_dir="/o", protect=["/in/a.blend"], lods=[0.5], items=[JobItem("/in/a.blend", "a")])
    task = TaskSpec(argv=["blender", "-b"], input="/in/a.blend", report="/o/a.report.json", run_id="R", timeout=60.0,
                    stop_event="stop-R", submitted=1.5, key="facekeep-a-R", started_queue="facekeep-started-R")
    link = LodLink(source="Body", ratio=0.25, level=2, triangles=100)

    def measure(e):
        return Measure(triangles=10, face_error=ErrorStats(e, 2 * e), body_error=ErrorStats(e, e),
                       features_error=ErrorStats(e, e) if e < 1 else None, face_image_error=0.1, seconds=1.0)
    row = EvalRow(ratio=0.1, plain=measure(1.0), facekeep=measure(0.5), simplifier=measure(0.25),
                  facekeep_vs_plain=VsPlain(face_error=0.5, body_error=1.0), simplifier_vs_plain=VsPlain(image=None),
                  in_motion=InMotion(plain=MotionMeasure(poses=["frame 1"], face_error=ErrorStats(1, 2),
                                                         body_error=ErrorStats(1, 1)),
                                     simplifier=MotionMeasure(poses=["frame 1"], folds=["knee_L"]), face_vs_plain=0.4))
    evaluation = Evaluation(ratios=[0.1], machine="m", samples=[
        EvalSample(name="a", title="A", height=1.8, ratios=[row], verdict="v",
                   detection=EvalDetection(status="ok", confidence=0.9, timings={"total": 2.0},
                                           quality=DetectionQuality(precision=0.9, recall=0.8)),
                   tradeoff=Tradeoff(ratio=0.1, default_strength=1.0, rows=[TradeoffRow(strength=0.3)])),
        EvalSample(name="b", error="FaceKeepError: missing")])
    return [rep, summary, job, lods, task, link, evaluation]


@pytest.mark.parametrize("record", samples(), ids=lambda r: type(r).__name__)
def test_every_kind_round_trips_through_json(record):
    d = json.loads(json.dumps(record.to_dict()))
    assert d["schema_version"] == formats.SCHEMA_VERSION
    again = type(record).from_dict(d)
    assert again == record and again.to_dict() == d


def test_newer_schemas_are_refused_unknown_fields_dropped_missing_defaulted():
    d = Report(name="a", status="ok").to_dict()
    with pytest.raises(ValueError, match="newer FaceKeep"):
        Report.from_dict(dict(d, schema_version=formats.SCHEMA_VERSION + 1))
    r = Report.from_dict({"name": "a", "status": "ok", "from_the_future": 1})
    assert r.outputs == [] and r.lods is None and not hasattr(r, "from_the_future")
    with pytest.raises(ValueError):
        Summary.from_dict([1, 2])


def test_reports_on_disk_are_read_through_the_class(tmp_path):
    out = files.OutputDir(tmp_path, "R1")
    rep = Report(input="/lib/x.blend", name="x", status="no_face", run_id="R1")
    assert batch.write_report(out, batch.report_path(str(tmp_path), "x"), rep)
    got = batch.read_report(batch.report_path(str(tmp_path), "x"), run_id="R1")
    assert got == rep and isinstance(got, Report)
    raw = json.loads((tmp_path / "x.report.json").read_text())
    assert raw["schema_version"] == formats.SCHEMA_VERSION
    (tmp_path / "y.report.json").write_text(json.dumps(dict(raw, name="y", schema_version=99)))
    assert batch.read_report(str(tmp_path / "y.report.json")) is None  # a newer FaceKeep's: not ours to trust


def test_the_summary_counts_and_exit_status():
    entries = [Entry(status="ok"), Entry(status="no_face"), Entry(status="error")]
    s = Summary(counts=Summary.count(entries), results=entries)
    assert s.counts == {"ok": 1, "no_face": 1, "error": 1, "interrupted": 0} and s.exit_status == 1
    assert dataclasses.replace(s, counts=Summary.count(entries[:2])).exit_status == 0
    assert dataclasses.replace(s, counts=Summary.count(entries[:2]), scheduler_lost="gone").exit_status == 1


def test_a_face_to_review_is_said_in_the_entry_and_the_summary_line():
    report = Report(status="ok", confidence=0.3, review="review: confidence 0.30 is below 0.50")
    entry = Entry.of("a.blend", "a", report)
    assert entry.review == report.review and entry.status == "ok"
    entries = [entry, Entry.of("b.blend", "b", Report(status="ok", confidence=0.9)), Entry(status="no_face")]
    s = Summary(counts=Summary.count(entries), results=entries, inputs=3)
    assert s.exit_status == 0  # a face to review is still a face: the run did its work
    assert batch.summary_line(s, "x").startswith("[facekeep] 2 ok (1 to review), 1 no face")
    assert "to review" not in batch.summary_line(dataclasses.replace(s, results=entries[1:]), "x")


def test_the_field_list_in_docs_is_generated_from_the_classes():
    assert DOC.read_text() == formats.describe(), \
        "docs/formats.md is stale: PYTHONPATH=addon python3 -m facekeep.core.formats > docs/formats.md"
    for cls in (Report, Summary, Entry, Job, JobItem, LodReport, LodLevel, ObjectCount, Character):
        assert f"## `{cls.__name__}`" in DOC.read_text()


def test_the_object_property_round_trips_and_reads_older_ones():
    """obj["facekeep"] holds its nested parts as JSON strings (ID properties); an older one,
    without schema_version or some fields, still reads."""
    from facekeep.core.formats import StoredResult
    s = StoredResult(status="ok", confidence=0.8, metrics={"up_axis": "Y", "landmarks": {"nose_tip": {}}},
                     landmark_anchors={"nose_tip": {"object": "Head", "vertex": 3, "offset": [0, 0, 0]}})
    prop = s.to_property()
    assert all(not isinstance(v, (dict, list)) for v in prop.values()) and "metrics_json" in prop
    assert StoredResult.from_property(prop) == s
    old = StoredResult.from_property({"status": "ok", "metrics_json": '{"up_axis": "Z"}'})
    assert old.metrics == {"up_axis": "Z"} and old.landmark_anchors == {} and old.confidence == 0.0
    assert StoredResult.from_property(None) is None and StoredResult.from_property({"metrics_json": "{bad"}) is not None


def test_the_lod_link_reads_from_a_property_and_refuses_what_is_not_one():
    link = LodLink(source="Body", ratio=0.5, level=1, triangles=7)
    assert LodLink.from_property(link.to_property()) == link
    assert LodLink.from_property(None) is None and LodLink.from_property("Body") is None
    assert LodLink.from_property({"source": "Body", "schema_version": 99}) is None

