"""The LOD chain in a glTF binary (no bpy): MSFT_lod on each original's node, its levels'
nodes taken out of the scene (a client without the extension draws the original alone, as the
extension asks), MSFT_screencoverage in the node's extras.

Blender's glTF exporter writes every level as a node of its own; chain() rewrites the JSON
chunk of the file it wrote and leaves the binary chunk as it is.
"""
import json
import struct

MAGIC, VERSION = 0x46546C67, 2  # "glTF", glTF 2.0
JSON_CHUNK, BIN_CHUNK = 0x4E4F534A, 0x004E4942


def read_glb(data):
    """(the JSON document, the BIN chunk's bytes or None) of a GLB; ValueError if it is not one."""
    if len(data) < 20:
        raise ValueError("not a GLB: shorter than its header")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != MAGIC or version != VERSION or length > len(data):
        raise ValueError("not a glTF 2.0 binary")
    chunks, at = [], 12
    while at + 8 <= length:
        size, kind = struct.unpack_from("<II", data, at)
        chunks.append((kind, bytes(data[at + 8:at + 8 + size])))
        at += 8 + size
    if not chunks or chunks[0][0] != JSON_CHUNK:
        raise ValueError("a GLB's first chunk must be its JSON")
    binary = next((body for kind, body in chunks[1:] if kind == BIN_CHUNK), None)
    return json.loads(chunks[0][1].decode("utf-8")), binary


def write_glb(doc, binary):
    """The GLB of a JSON document and a BIN chunk (None: none), each padded to 4 bytes."""
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)
    parts = [struct.pack("<II", len(text), JSON_CHUNK), text]
    if binary is not None:
        body = binary + b"\0" * (-len(binary) % 4)
        parts += [struct.pack("<II", len(body), BIN_CHUNK), body]
    body = b"".join(parts)
    return struct.pack("<III", MAGIC, VERSION, 12 + len(body)) + body


def chain(doc, levels):
    """Make the LOD chains of `levels` [(the original's node name, [its levels' node names, most
    detailed first], [their screen coverages])] in the document: the original's node gets
    MSFT_lod ids and MSFT_screencoverage (each level's coverage, then 0: the last level is never
    culled), the levels' nodes leave the scene and their parents. Returns the originals chained;
    a name the file does not hold (the exporter leaves out what is hidden) is left alone."""
    nodes = doc.get("nodes", [])
    index = {}
    for i, node in enumerate(nodes):
        index.setdefault(node.get("name"), i)
    chained, taken = [], set()
    for base, names, coverages in levels:
        if base not in index:
            continue
        ids = [(index[n], c) for n, c in zip(names, coverages) if n in index]
        if not ids:
            continue
        node = nodes[index[base]]
        node.setdefault("extensions", {})["MSFT_lod"] = {"ids": [i for i, _ in ids]}
        node.setdefault("extras", {})["MSFT_screencoverage"] = [float(c) for _, c in ids] + [0.0]
        taken.update(i for i, _ in ids)
        chained.append(base)
    if taken:
        for scene in doc.get("scenes", []):
            scene["nodes"] = [i for i in scene.get("nodes", []) if i not in taken]
        for node in nodes:
            if "children" in node:
                node["children"] = [i for i in node["children"] if i not in taken]
                if not node["children"]:
                    del node["children"]
        used = doc.setdefault("extensionsUsed", [])
        if "MSFT_lod" not in used:
            used.append("MSFT_lod")
    return chained
