"""Quality measures and the evaluation report (no bpy).

Definitions (blend_samples/manifest.json holds the ground-truth face boxes):
- precision: share of all importance that lies on vertices inside the face box;
- recall: share of the face box's front-facing vertices (normal . front < -0.2 for
  the samples' -Y front) with importance >= 0.25;
- face / body error: distance from the original's face-box vertices / all other
  vertices to the LOD surface, mean and max, over the model height;
- face image error: 1 - SSIM between close-ups of the original and the LOD
  (untextured, same camera) over the face box's projection.
"""
import base64
import html
import math

import numpy as np

from .formats import DetectionQuality, ErrorStats
from .images import encode_png


def inside_box(positions, box):
    lo, hi = np.asarray(box["min"]), np.asarray(box["max"])
    return ((positions >= lo) & (positions <= hi)).all(axis=1)


def detection_quality(positions, normals, weights, box, front=(0.0, -1.0, 0.0)):
    inside = inside_box(positions, box)
    facing = inside & (normals @ np.asarray(front) > 0.2)
    total = float(weights.sum())
    precision = float(weights[inside].sum() / total) if total > 0 else 0.0
    recall = float((weights[facing] >= 0.25).mean()) if facing.any() else 0.0
    return DetectionQuality(precision=round(precision, 4), recall=round(recall, 4),
                            face_box_vertices=int(inside.sum()), front_facing_face_vertices=int(facing.sum()))


def error_stats(distances, height):
    if len(distances) == 0:
        return ErrorStats(mean=0.0, max=0.0)
    return ErrorStats(mean=round(float(np.mean(distances) / height), 7),
                      max=round(float(np.max(distances) / height), 7))


def motion_sentence(ratio, m):
    """In motion, in one sentence (one ratio of a rigged sample)."""
    p, s = m.plain, m.simplifier
    out = (f"In motion at ratio {ratio:g} ({len(s.poses)} poses: {s.poses[0]} .. {s.poses[-1]}), FaceKeep's "
           f"simplifier: face {_f(s.face_error.mean)} ({_f(m.face_vs_plain, 3)}x plain Decimate's), body "
           f"{_f(s.body_error.mean)} ({_f(m.body_vs_plain, 3)}x)")
    for label, x in (("FaceKeep's simplifier", s), ("plain Decimate", p)):
        out += f"; {label} folds at {', '.join(x.folds)}" if x.folds else f"; {label} folds nowhere"
    return out + "."


def data_uri(img):
    return "data:image/png;base64," + base64.b64encode(encode_png(img)).decode()


def svg_plot(series, title, xlabel="ratio (share of triangles kept)", ylabel="mean error / model height",
             width=460, height=300):
    """A small line plot: series = [(label, colour, dash, [(x, y), ...])], log-scaled y."""
    pts = [p for _, _, _, s in series for p in s if p[1] > 0]
    if not pts:
        return "<p>(no data)</p>"
    xs = [p[0] for p in pts]
    ys = [math.log10(p[1]) for p in pts]
    x0, x1 = min(xs), max(xs)
    y0, y1 = math.floor(min(ys)), math.ceil(max(ys))
    if x1 == x0:
        x1 = x0 + 1
    if y1 == y0:
        y1 = y0 + 1
    L, R, T, B = 60, 130, 28, 42
    W, H = width - L - R, height - T - B

    def px(x):
        return L + (x - x0) / (x1 - x0) * W

    def py(y):
        return T + H - (math.log10(y) - y0) / (y1 - y0) * H

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" '
           f'font-size="11"><text x="{L}" y="16" font-size="13">{html.escape(title)}</text>',
           f'<rect x="{L}" y="{T}" width="{W}" height="{H}" fill="none" stroke="#999"/>']
    for e in range(y0, y1 + 1):
        y = T + H - (e - y0) / (y1 - y0) * H
        out.append(f'<line x1="{L}" x2="{L + W}" y1="{y:.1f}" y2="{y:.1f}" stroke="#eee"/>'
                   f'<text x="{L - 6}" y="{y + 4:.1f}" text-anchor="end">1e{e}</text>')
    for x in sorted(set(xs)):
        out.append(f'<text x="{px(x):.1f}" y="{T + H + 14}" text-anchor="middle">{x:g}</text>')
    out.append(f'<text x="{L + W / 2}" y="{height - 6}" text-anchor="middle">{html.escape(xlabel)}</text>'
               f'<text x="14" y="{T + H / 2}" transform="rotate(-90 14 {T + H / 2})" text-anchor="middle">'
               f'{html.escape(ylabel)}</text>')
    for i, (label, colour, dash, s) in enumerate(series):
        s = sorted(p for p in s if p[1] > 0)
        if not s:
            continue
        d = " ".join(f"{'M' if j == 0 else 'L'}{px(x):.1f},{py(y):.1f}" for j, (x, y) in enumerate(s))
        out.append(f'<path d="{d}" fill="none" stroke="{colour}" stroke-width="2" stroke-dasharray="{dash}"/>')
        for x, y in s:
            out.append(f'<circle cx="{px(x):.1f}" cy="{py(y):.1f}" r="3" fill="{colour}"/>')
        ly = T + 10 + 16 * i
        out.append(f'<line x1="{L + W + 10}" x2="{L + W + 34}" y1="{ly}" y2="{ly}" stroke="{colour}" '
                   f'stroke-width="2" stroke-dasharray="{dash}"/><text x="{L + W + 38}" y="{ly + 4}">'
                   f'{html.escape(label)}</text>')
    out.append("</svg>")
    return "".join(out)


CSS = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222;line-height:1.4}
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}img{border:1px solid #ddd;margin:2px}
.good{color:#080}.bad{color:#b00}figure{display:inline-block;margin:0 8px 8px 0;text-align:center}
figcaption{font-size:12px;color:#555}.note{color:#555;font-size:13px}"""


def _f(x, digits=4):
    return "–" if x is None else f"{x:.{digits}g}"


def render_html(report, pictures):
    """report: a core.formats.Evaluation (report.json); pictures: per sample name a dict with
    'heat' (image), 'closeups' and 'closeups_textured' {ratio: (original, plain, FaceKeep Decimate,
    FaceKeep simplifier)}."""
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>FaceKeep evaluation</title>"
             f"<style>{CSS}</style></head><body><h1>FaceKeep evaluation</h1>",
             "<p>Every sample is reduced three ways at each ratio: Blender's Decimate modifier (Collapse) "
             "<b>plain</b>, Decimate <b>driven by FaceKeep</b>'s face weights, and <b>FaceKeep's simplifier</b> "
             "(the Make LODs objects) at plain's triangle count. Errors are distances from the original's "
             "vertices to the LOD surface over the model height (face box, eyes-nose-mouth: within a quarter "
             "eye distance of the detected landmarks, rest of the body); the face image errors are 1 − SSIM "
             "between untextured and textured close-ups of the original and the LOD.</p>",
             f"<p class='note'>{html.escape(report.machine)}</p>"]
    for s in report.samples:
        name = s.name
        pics = pictures.get(name, {})
        det = s.detection
        parts.append(f"<h2>{html.escape(s.title or name)}</h2>")
        if s.error:
            parts.append(f"<p class='bad'>error: {html.escape(s.error)}</p>")
            continue
        q = det.quality
        parts.append(f"<p>Detection: <b>{html.escape(det.status)}</b>, confidence {det.confidence:.2f}, "
                     f"precision {_f(q.precision if q else None, 3)}, recall {_f(q.recall if q else None, 3)}, "
                     f"{det.boxes} boxes in {det.views} views, {det.seconds:.1f} s.</p>")
        if "heat" in pics:
            parts.append(f"<figure><img src='{data_uri(pics['heat'])}'><figcaption>importance (blue 0 → red 1)"
                         "</figcaption></figure>")
        modes = [m for m in ("plain", "facekeep", "simplifier") if s.ratios and getattr(s.ratios[0], m) is not None]
        names = {"plain": "plain", "facekeep": "FK Decimate", "simplifier": "FK simplifier"}
        head = "".join(f"<th>{what} {names[m]}</th>" for what in ("triangles", "face mean", "face max",
                                                                "eyes-nose-mouth", "body mean", "1−SSIM", "1−SSIM tex.")
                       for m in modes)
        rows = [f"<table><tr><th>ratio</th>{head}</tr>"]
        for r in s.ratios:
            cells = []
            for get in (lambda x: x.triangles, lambda x: _f(x.face_error.mean), lambda x: _f(x.face_error.max),
                        lambda x: _f(x.features_error.mean) if x.features_error is not None else "–",
                        lambda x: _f(x.body_error.mean), lambda x: _f(x.face_image_error, 3),
                        lambda x: _f(x.face_image_error_textured, 3)):
                cells.extend(f"<td>{get(getattr(r, m))}</td>" for m in modes)
            rows.append(f"<tr><td>{r.ratio:g}</td>{''.join(cells)}</tr>")
        rows.append("</table>")
        parts.extend(rows)
        if s.verdict:
            parts.append(f"<p><b>{html.escape(s.verdict)}</b></p>")
        for r in s.ratios:
            if r.in_motion is not None:
                parts.append(f"<p>{html.escape(motion_sentence(r.ratio, r.in_motion))}</p>")
        series = []
        for m, dash in (("plain", "6 3"), ("facekeep", "2 2"), ("simplifier", "")):
            if m in modes:
                for part, colour in (("face", "#c33"), ("body", "#36c")):
                    series.append((f"{part}, {names[m]}", colour, dash,
                                   [(r.ratio, getattr(getattr(r, m), part + "_error").mean) for r in s.ratios]))
        parts.append(svg_plot(series, f"{name}: error against ratio"))
        if s.tradeoff:
            parts.append("<h3>Trade-off at ratio %g: Decimate strength (factor = strength × model height)</h3>"
                         % s.tradeoff.ratio)
            t = ["<table><tr><th>strength</th><th>face error mean</th><th>body error mean</th>"
                 "<th>face ratio vs plain</th><th>body ratio vs plain</th></tr>"]
            for row in s.tradeoff.rows:
                t.append(f"<tr><td>{row.strength:g}</td><td>{_f(row.face_error)}</td>"
                         f"<td>{_f(row.body_error)}</td><td>{_f(row.face_ratio, 3)}</td>"
                         f"<td>{_f(row.body_ratio, 3)}</td></tr>")
            t.append("</table>")
            parts.extend(t)
        for key, kind in (("closeups", "untextured"), ("closeups_textured", "textured")):
            for ratio, imgs in sorted(pics.get(key, {}).items(), reverse=True):
                parts.append(f"<div><b>ratio {ratio:g}, {kind}</b><br>")
                for label, img in zip(("original", "plain Decimate", "FaceKeep Decimate", "FaceKeep simplifier"),
                                      imgs):
                    if img is not None:
                        parts.append(f"<figure><img src='{data_uri(img)}' width='220'><figcaption>{label}"
                                     "</figcaption></figure>")
                parts.append("</div>")
    parts.append("</body></html>")
    return "\n".join(parts)
