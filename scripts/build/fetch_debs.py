"""Fetches single Debian packages from any suite of the archive and unpacks them, without apt:
the release build (scripts/build/release.sh) compiles in the oldest Debian root, whose own
Python is 3.9, against the headers of the Pythons Blender runs (libpython3.11-dev from
bookworm, 3.13 from trixie, 3.14 from sid) and a pybind11 that knows them (sid's).

    python3 scripts/build/fetch_debs.py DEST SUITE:PACKAGE [SUITE:source:PACKAGE ...]

A binary package is unpacked into DEST/PACKAGE/ (dpkg-deb -x); a source package's upstream
tarball (its .orig.tar.*, the one the archive builds from: OpenCV and Embree for the release
build) into DEST/ as it comes (opencv-4.6.0/ ...). DEST/versions.txt lists "SUITE PACKAGE
VERSION SHA256". Every file is checked against the SHA256 in the suite's Packages or Sources
index; downloads are cached in FACEKEEP_CACHE (default ~/.cache/facekeep/debs).
Exit 1 with a message when a suite, a package or the network is missing.
"""
import hashlib
import lzma
import os
import shutil
import subprocess
import sys
import urllib.request

MIRROR = os.environ.get("FACEKEEP_DEBIAN_MIRROR", "http://deb.debian.org/debian").rstrip("/")
CACHE = os.path.join(os.environ.get("FACEKEEP_CACHE") or os.path.expanduser("~/.cache/facekeep"), "debs")


def fail(message):
    print(f"fetch_debs: {message}", file=sys.stderr)
    raise SystemExit(1)


def download(url, path):
    tmp = path + ".part"
    try:
        with urllib.request.urlopen(url, timeout=120) as r, open(tmp, "wb") as f:
            shutil.copyfileobj(r, f)
    except OSError as e:
        fail(f"cannot download {url}: {e}")
    os.replace(tmp, path)


def index(suite, kind):
    """{package: {field: value}} of SUITE's main/binary-amd64/Packages or main/source/Sources
    (fetched once per run; a multi-line field's value keeps its lines)."""
    name = "binary-amd64/Packages" if kind == "binary" else "source/Sources"
    path = os.path.join(CACHE, f"{name.replace('/', '-')}-{suite}.xz")
    download(f"{MIRROR}/dists/{suite}/main/{name}.xz", path)
    packages = {}
    for stanza in lzma.open(path, "rt", encoding="utf-8").read().split("\n\n"):
        fields, key = {}, None
        for line in stanza.splitlines():
            if line and line[0].isspace() and key:
                fields[key] += "\n" + line.strip()
            elif ":" in line:
                key, value = line.split(":", 1)
                fields[key] = value.strip()
        if "Package" in fields:
            packages[fields["Package"]] = fields
    return packages


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def fetch(url, path, digest, what):
    if not os.path.exists(path) or sha256(path) != digest:
        download(url, path)
    if sha256(path) != digest:
        fail(f"{path}: SHA-256 differs from {what}")


def main(dest, wanted):
    os.makedirs(CACHE, exist_ok=True)
    os.makedirs(dest, exist_ok=True)
    indexes = {}
    lines = []
    for item in wanted:
        parts = item.split(":")
        if len(parts) == 2:
            (suite, name), kind = parts, "binary"
        elif len(parts) == 3 and parts[1] == "source":
            suite, _, name = parts
            kind = "source"
        else:
            fail(f"{item!r}: expected SUITE:PACKAGE or SUITE:source:PACKAGE")
        if (suite, kind) not in indexes:
            indexes[suite, kind] = index(suite, kind)
        fields = indexes[suite, kind].get(name)
        if fields is None:
            fail(f"{name} is not among {suite}'s main {kind} packages")
        if kind == "binary":
            deb = os.path.join(CACHE, os.path.basename(fields["Filename"]))
            fetch(f"{MIRROR}/{fields['Filename']}", deb, fields["SHA256"], f"{suite}'s index")
            target = os.path.join(dest, name)
            shutil.rmtree(target, ignore_errors=True)
            subprocess.run(["dpkg-deb", "-x", deb, target], check=True)
            digest = fields["SHA256"]
        else:
            # the upstream tarball: NAME_VERSION.orig.tar.*, not the extra components (orig-contrib)
            files = [f.split() for f in fields["Checksums-Sha256"].splitlines() if f.strip()]
            orig = [(d, f) for d, _, f in files if ".orig.tar." in f]
            if len(orig) != 1:
                fail(f"{name} in {suite}: expected one .orig.tar.*, found {[f for _, f in orig]}")
            digest, filename = orig[0]
            tarball = os.path.join(CACHE, filename)
            fetch(f"{MIRROR}/{fields['Directory']}/{filename}", tarball, digest, f"{suite}'s Sources")
            subprocess.run(["tar", "-C", dest, "-xf", tarball], check=True)
        lines.append(f"{suite} {name} {fields['Version']} {digest}")
        print(f"fetch_debs: {suite} {kind} {name} {fields['Version']}")
    with open(os.path.join(dest, "versions.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        print(__doc__, file=sys.stderr)
        raise SystemExit(2)
    main(sys.argv[1], sys.argv[2:])
