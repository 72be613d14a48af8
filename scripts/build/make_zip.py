"""Packs addon/facekeep (with the built native module, without caches) into an add-on zip."""
import os
import sys
import zipfile

src, out = sys.argv[1], sys.argv[2]
tmp = out + ".part"
with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
    base = os.path.dirname(os.path.abspath(src))
    for root, dirs, files in os.walk(src):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for f in sorted(files):
            if f.endswith((".pyc", ".pyo")):
                continue
            path = os.path.join(root, f)
            z.write(path, os.path.relpath(path, base))
os.replace(tmp, out)
print(f"add-on zip: {out}")
