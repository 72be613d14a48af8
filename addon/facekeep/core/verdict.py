"""Whether the region is a face, and how sure (no bpy): agreement and confidence, the 3D
landmarks and the direction the face looks, the weights shaped and mirrored about the face's
plane, the reason a region is not a face, and the run's Metrics (judge). Everything here reads
one search's Evidence (core/evidence.py); the search loop (core/pipeline.py) asks."""
import numpy as np

from .detectors import LANDMARKS
from .geometry import nearest_axis, smoothstep
from .results import CORE_LANDMARKS, Metrics, landmark_positions

# Confidence is full once boxes from this many distinct sampling directions land on the face
# region. One frontal view gives 3-4 boxes (cascades x passes) from one direction, so the count
# is of directions; 3 was chosen with the 0.25 threshold on the issue-4 samples (weakest real
# face 0.50, Mr. Fixit 0.17). It equals the default hit_threshold only by coincidence.
FULL_AGREEMENT_DIRECTIONS = 3
# A sampling direction within 60 degrees of where the face looks should see it: BlazeFace found
# the samples' faces in 61 of 72 renders at +-60 degrees of yaw (issue 8's measurement); a
# goggled monster's "face" was found from 2 of its 7 such directions, every real sample's from
# all or all but one.
FACING_COSINE = 0.5
# A face needs boxes from at least this many distinct directions: one box, or boxes from one
# direction only (a frontal view gives 3-4 from cascades x passes), never make a face.
MIN_AGREEING_DIRECTIONS = 2
# A face agrees little below this multiple of min_confidence: the search then frames head views,
# adds render passes, and (AUTO) lets the other up axis try. Of the issue-4 samples only Sydney
# (0.10) and Mr. Fixit (0.17) were below 0.5, every other one was at least 0.63.
LITTLE_AGREEMENT_FACTOR = 2.0


def agrees_little(confidence, min_confidence):
    """Whether a face at this confidence agrees too little to stop looking."""
    return confidence < LITTLE_AGREEMENT_FACTOR * min_confidence


def review_reason(confidence, min_confidence):
    """Why a face found at this confidence should be checked by eye, or "". A face that still
    agrees little when the search has done all it does is borderline. On characters no
    constant was chosen on, every false face lay below this bar (OpenArena's sarge turned 0.26,
    its robot in centimetres 0.27, the skull robot 0.28, the gargoyle 0.48; a generated block
    head with no face painted 0.29) and every human face of the UFO:AI and OpenArena families
    above it (0.52-1.00); generated block faces found weakly lie below it too (one at 0.29)
    (docs/measurements.md, "Stylised characters")."""
    if not agrees_little(confidence, min_confidence):
        return ""
    return (f"review: confidence {confidence:.2f} is below {LITTLE_AGREEMENT_FACTOR * min_confidence:.2f}, "
            "where false faces lie; check the weights in Weight Paint")


def agreement(ev, region):
    """Confidence from agreement: which boxes and directions put score on the region, and,
    once the landmarks say where the face looks, which share of the sampling directions
    that face it (within the detector's field, FACING_COSINE) found it there.

    Returns (confidence, boxes on the region, agreeing sampling directions, box share,
    (facing sampling directions, of them agreeing) or None)."""
    on_region = [b for b in ev.accepted_boxes() if b.vertices.size and region[b.vertices].any()]
    agreeing = {b.view for b in on_region if b.kind == "sampling"}
    share = len(on_region) / len(ev.boxes) if ev.boxes else 0.0
    confidence = min(1.0, len(agreeing) / FULL_AGREEMENT_DIRECTIONS) * share if region.any() else 0.0
    facing = ev.face_direction(on_region)
    seen = None
    if facing is not None:
        expected = [i for i, v in enumerate(ev.views)
                    if v.kind == "sampling" and float(np.dot(v.direction, facing)) >= FACING_COSINE]
        seen = (len(expected), len(agreeing.intersection(expected)))
        # Laplace's rule of succession: one or two facing directions say little either way
        confidence *= (seen[1] + 1) / (seen[0] + 1)
    return confidence, on_region, len(agreeing), share, seen


def landmarks_3d(ev, on_region, positions):
    """Landmarks of the boxes on the face: per kind the median of its surface points over
    all views, the character vertex nearest to it, how many views voted, and the
    direction the face looks."""
    votes = [{"view": b.view, "kind": kind, "point": point}
             for b in on_region for kind, point in b.marks.items()]
    out = {}
    for kind, name in enumerate(LANDMARKS):
        pts = [m["point"] for m in votes if m["kind"] == kind]
        if not pts:
            continue
        med = np.median(np.asarray(pts), axis=0)
        nearest = int(np.argmin(np.linalg.norm(positions - med, axis=1)))
        out[name] = {"position": [round(float(x), 6) for x in med], "vertex": nearest,
                     "views": len({m["view"] for m in votes if m["kind"] == kind})}
    direction = []
    if all(k in out for k in ("right_eye", "left_eye", "mouth")):
        found = landmark_positions(out)
        re, le, mo = (found[k] for k in ("right_eye", "left_eye", "mouth"))
        n = np.cross(le - re, mo - re)  # the normal of the eyes-mouth triangle, turned toward the cameras
        seen = np.sum([ev.views[m["view"]].direction for m in votes], axis=0)
        if np.linalg.norm(n) > 0:
            n /= np.linalg.norm(n)
            if np.dot(n, seen) < 0:
                n = -n
            direction = [round(float(x), 4) for x in n]
    return {"landmarks": out, "landmark_views": len({m["view"] for m in votes}), "face_direction": direction}


def mirrored(fk, mesh, weights, landmarks, mirror):
    """The weights made symmetric about the face's mirror plane, the plane between its eyes
    (landmarks, _landmarks_3d): a face is, and the scores of one side can fall short of the
    other's (Sydney: her right chin 0.02, her left 0.72, her mesh mirrored to within a tenth
    of the eye distance), so a LOD would keep one half of a face better than the other.
    fk.mirror_max pairs each weighted vertex with the vertex nearest to its mirror image
    within the mean length of its edges, so a part without a counterpart (a fringe over one
    eye, a hat brim's side) lends nothing. Unchanged without both eyes (the cascades) and
    with the mirror setting off."""
    found = landmark_positions(landmarks)
    if not mirror or not ("right_eye" in found and "left_eye" in found) or not weights.any():
        return weights
    right, left = found["right_eye"], found["left_eye"]
    axis = left - right
    if not np.linalg.norm(axis) > 0:
        return weights
    return fk.mirror_max(mesh, weights, ((right + left) / 2).astype(np.float32),
                              (axis / np.linalg.norm(axis)).astype(np.float32))


def core_vertices(landmarks):
    """The vertices nearest to the eyes, the nose tip and the mouth (landmarks_3d's) that were found."""
    return [landmarks[k]["vertex"] for k in (LANDMARKS[i] for i in CORE_LANDMARKS) if k in landmarks]


def mirror_pieces(mesh, weighted, landmarks):
    """Which vertices may gain weight from the mirror (bool[V]), or None for all of them: those of
    a piece of the mesh (a connected component of the welded mesh) that holds the vertex nearest
    to an eye, the nose or the mouth, or that has weight of its own (weighted: bool[V]). The
    mirror pairs a vertex with the vertex nearest to its mirror image within the mean length of
    its edges, which is what an eyeball, an eyebrow or an ear on the other side needs; but on a
    low-poly head whose eyes BlazeFace finds a little off-centre the nearest one can lie on
    another piece: a block character's head corner gave its weight to the corner of a hat's brim
    beside it (the brim had none of its own), and a fifth of the face region lay outside the
    face. None without landmarks (the cascades alone) or when every piece may gain."""
    marks = core_vertices(landmarks)
    if not marks or not weighted.any():
        return None
    labels = mesh.component_labels()
    allowed = np.zeros(int(labels.max()) + 1, bool)
    allowed[labels[weighted]] = True
    allowed[labels[marks]] = True
    return None if allowed.all() else allowed[labels]


def flat_side_weights(weights, positions, triangles, sides, nodes, facing, marks):
    """The weights spread over the flat sides the face region lies on (sides: geometry.flat_sides):
    a side that holds a triangle of the region (all three corners at weight >= 0.5) gives all
    its vertices its highest weight. A face painted on a flat side covers it, but a box head cut
    into a grid had only the vertices near BlazeFace's box centre weighted (7 of the 25 on its
    front; the box spans the eyes and mouth, the paint the whole side). A side of more than half
    the model's area is left alone (a character that is all one plane, as a cut-out), and so is a side
    without a landmark's vertex (marks: the vertices nearest to the eyes, nose and mouth).
    Only sides that look where the face looks (facing: the landmarks' face direction; within
    the detector's field, FACING_COSINE) spread: a box head's other sides hold triangles of the
    weights' falloff too (a head with bangs over one eye: precision 0.71 -> 0.51 without it).
    nodes: the welded node of every vertex (its copies on other sides, at seams, gain too).
    sides may be a function that gives them: it is called only once a region triangle looks
    where the face looks and a landmark's vertex is known (finding the sides of 1.8M triangles
    took 2.2 s)."""
    if sides is None or not len(triangles) or facing is None or not len(facing) or not len(marks):
        return weights
    t = np.asarray(triangles, np.int64)
    region = weights >= 0.5
    p = np.asarray(positions, np.float64)
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    area = np.linalg.norm(n, axis=1)
    looks = n @ np.asarray(facing, np.float64) >= FACING_COSINE * area * np.linalg.norm(facing)
    candidates = region[t].all(axis=1) & looks
    if not candidates.any():
        return weights
    sides = sides() if callable(sides) else sides
    # the face is painted on the side: one of its triangles has a landmark's vertex (a quad mesh
    # is full of planar quads, two triangles each: the UFO:AI heads' whole cheeks gained from
    # those when any side did)
    nodes = np.asarray(nodes, np.int64)
    painted = np.isin(nodes[t], nodes[np.asarray(marks, np.int64)]).any(axis=1)
    painted = np.isin(sides, np.unique(sides[painted & (sides >= 0)]))
    held = painted & candidates
    if not held.any():
        return weights
    on = np.isin(sides, np.unique(sides[held]))
    side_area = np.bincount(sides[on], weights=area[on])
    on &= side_area[np.where(on, sides, 0)] * 2 <= area.sum()
    if not on.any():
        return weights
    best = np.zeros(int(sides.max()) + 1, np.float64)
    np.maximum.at(best, sides[on], weights[t[on]].max(axis=1))
    gain = np.zeros(int(nodes.max()) + 1, np.float64)
    np.maximum.at(gain, nodes[t[on].ravel()], np.repeat(best[sides[on]], 3))
    return np.maximum(weights, gain[nodes].astype(weights.dtype))


def face_weights(fk, mesh, filtered, positions, landmarks, settings, triangles=(), sides=None, facing=None):
    """The face's weights from the filtered scores (shape_weights), spread over the flat sides it
    lies on (flat_side_weights) and mirrored about the face's plane (mirrored) onto the pieces
    that may take it (mirror_pieces); returns (weights, those pieces' mask or None for all)."""
    marks = core_vertices(landmarks)
    shaped = flat_side_weights(shape_weights(fk, mesh, filtered, positions, settings), positions, triangles, sides,
                               mesh.weld_map, facing, marks)
    weights = mirrored(fk, mesh, shaped, landmarks, settings.mirror)
    allowed = mirror_pieces(mesh, shaped > 0, landmarks) if weights is not shaped else None
    if allowed is not None:
        weights = np.where(allowed, weights, shaped).astype(np.float32)
    return weights, allowed


def no_face(ev, region, confidence, agree_dirs, min_confidence):
    """Why the region is not a face (the message), or None when it is."""
    if not ev.boxes:
        return "no face was detected in any view"
    if agree_dirs < MIN_AGREEING_DIRECTIONS:
        return (f"no reliable face: boxes from only {agree_dirs} direction(s) agree, "
                f"{MIN_AGREEING_DIRECTIONS} are needed ({len(ev.boxes)} boxes)")
    if not region.any() or confidence < min_confidence:
        return (f"no reliable face: confidence {confidence:.2f} is below {min_confidence:.2f} "
                f"({len(ev.boxes)} boxes, {agree_dirs} agreeing directions)")
    return None


def looks_along_up(ev, on_region, positions):
    """Whether the face of these boxes (on the region, from _strength) looks nearer along
    the up axis (up or down) than along any horizontal axis, by its landmarks (False
    without them: an empty face_direction)."""
    direction = landmarks_3d(ev, on_region, positions).get("face_direction")
    return bool(direction) and nearest_axis(direction).lstrip("-") == ev.settings.up_axis.lstrip("-")


def shape_weights(fk, mesh, filtered, positions, settings):
    """Filtered scores -> importance in [0, 1] that covers the whole face.

    The radial scores peak at box centres, so d / d_max leaves the rim of the face
    low. Scores above `saturation` x max count as fully important; around that core
    importance falls off linearly along the surface over `grow` x the region's
    size (geodesic, so the same on coarse and dense meshes), then `smooth_iterations`
    of one-ring smoothing and a smoothstep soften the edge.
    """
    region = filtered > 0
    if not region.any():
        return np.zeros(len(filtered), np.float32)
    core = np.clip(fk.importance_weights(filtered) / np.float32(settings.saturation), 0.0, 1.0)
    pts = positions[region]
    size = float(np.linalg.norm(pts.max(0) - pts.min(0)))
    w = core
    if settings.grow > 0 and size > 0:
        w = fk.geodesic_dilate(mesh, core, radius=settings.grow * size)
    if settings.smooth_iterations:
        w = fk.smooth(mesh, w, iterations=settings.smooth_iterations)
    return smoothstep(np.asarray(w, np.float32)).astype(np.float32)


def judge(ev, fk, mesh, positions, filtered, info, renders, source_names, outliers, triangles=(), sides=None):
    """The search's verdict on its face region (filtered, info: fk.filter_groups'): (status "ok"
    or "no_face", weights, region, Metrics, message). Adds to ev.warnings when an up axis found
    by AUTO is not confirmed. triangles and sides (geometry.flat_sides): see flat_side_weights."""
    s = ev.settings
    region = filtered > 0
    confidence, on_region, agree_dirs, share, seen = agreement(ev, region)
    landmarks = landmarks_3d(ev, on_region, positions)
    weights, _ = face_weights(fk, mesh, filtered, positions, landmarks["landmarks"], s, triangles, sides,
                              landmarks["face_direction"])
    metrics = Metrics(
        confidence=round(float(confidence), 4),
        views=len(ev.views),
        sampling_views=sum(1 for v in ev.views if v.kind == "sampling"),
        refine_views=sum(1 for v in ev.views if v.kind == "refine"),
        renders=renders,
        boxes=len(ev.boxes),
        hit_views=ev.hit_views(),
        agreeing_views=len({b.view for b in on_region}),
        agreeing_sampling_views=agree_dirs,
        boxes_on_face=len(on_region),
        box_share_on_face=round(float(share), 4),
        facing_views=seen[0] if seen else 0,
        facing_views_agreeing=seen[1] if seen else 0,
        sources_agreeing=[source_names[c] if c < len(source_names) else str(c)
                          for c in sorted({b.cascade for b in on_region})],
        passes_agreeing=sorted({b.pass_name for b in on_region}),
        biased_max_score=round(float(info.biased_max_score), 4),
        group_count=int(info.group_count),
        kept_groups=[int(g) for g in info.kept_groups],
        face_vertices=int(region.sum()),
        important_vertices=int((weights >= 0.5).sum()),
        vertices=int(len(weights)),
        outlier_vertices=outliers,
        warnings=list(ev.warnings),
        up_axis=s.up_axis,
        up_axis_detected=ev.up_found,
        probe_renders=ev.probe_renders,
        **landmarks
    )
    status = "ok"
    message = (f"face found: {metrics.face_vertices} vertices, confidence {confidence:.2f}, "
               f"{len(ev.boxes)} boxes in {metrics.views} views")
    reason = no_face(ev, region, confidence, agree_dirs, s.min_confidence)
    if reason is None:
        metrics.review = review_reason(confidence, s.min_confidence)
        if not metrics.review and ev.up_from_shape:
            # no face told the axis; under an end of the body a face-like thing at the other end
            # is as likely (a lying block character's feet seen upside down made one at 0.62)
            metrics.review = (f"review: the up axis {s.up_axis} was taken from the model's shape, no face "
                              "confirmed it; check the weights in Weight Paint")
        if metrics.review:
            message = message.replace("face found", f"face found ({metrics.review})", 1)
    else:
        status, message = "no_face", reason
        weights = np.zeros_like(weights)
        if ev.up_found:
            # the axis came from landmarks of boxes that, all together, are not a face
            # (Mr. Fixit's goggles): nothing confirms it
            metrics.up_axis_detected = False
            ev.warnings.append(f"no face, so the up axis {s.up_axis} that the detector's "
                               "landmarks suggested is not confirmed")
            metrics.warnings = list(ev.warnings)
    if ev.warnings:
        message += "; warning: " + "; ".join(ev.warnings)
    return status, weights, region, metrics, message
