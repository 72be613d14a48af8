"""Checks that every shared object under DIR (the add-on: its cores and libs_cpXY/) loads on a
glibc no newer than the floor: no symbol version it requires from glibc's libraries is above
it. The versions are read from each file's version references (`objdump -p`), which list
exactly what the dynamic loader will demand.

    python3 scripts/build/check_floor.py DIR [--glibc 2.31]

    python3 scripts/build/check_floor.py DIR --glibc 2.31 --glibcxx 3.4.28   (libstdc++ not bundled)

Prints one line per file (the newest GLIBC_ and GLIBCXX_ it needs) and exits 1 when a file
needs more than the floor(s), or when DIR holds no core.
"""
import argparse
import os
import re
import subprocess
import sys


def required_versions(path):
    """{"GLIBC": (2, 31), "GLIBCXX": (3, 4, 28), ...}: the newest version `path` requires of
    each versioned library family, from its version references."""
    out = subprocess.run(["objdump", "-p", path], capture_output=True, text=True, check=True).stdout
    refs = out.split("Version References:", 1)
    newest = {}
    if len(refs) == 2:
        for family, version in re.findall(r"\s0x[0-9a-f]+ 0x[0-9a-f]+ \d+ ([A-Z_]+?)_(\d+(?:\.\d+)*)\b", refs[1]):
            v = tuple(int(x) for x in version.split("."))
            newest[family] = max(newest.get(family, v), v)
    return newest


def is_elf(path):
    with open(path, "rb") as f:
        return f.read(4) == b"\x7fELF"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--glibc", default="2.31", help="the floor (default 2.31, Debian 11)")
    ap.add_argument("--glibcxx", default=None,
                    help="the system libstdc++'s GLIBCXX_ floor when it is not bundled (3.4.28: Debian 11's)")
    args = ap.parse_args()
    floor = tuple(int(x) for x in args.glibc.split("."))
    floor_cxx = tuple(int(x) for x in args.glibcxx.split(".")) if args.glibcxx else None
    files = sorted(os.path.join(r, f) for r, _, fs in os.walk(args.dir) for f in fs
                   if ".so" in f and not os.path.islink(os.path.join(r, f)) and is_elf(os.path.join(r, f)))
    cores = [f for f in files if os.path.basename(f).startswith("_native.")]
    if not cores:
        print(f"check_floor: no core (_native.*.so) under {args.dir}", file=sys.stderr)
        return 1
    above, needs = [], []
    for path in files:
        need = required_versions(path)
        needs.append(need)
        glibc = need.get("GLIBC", (0,))
        mark = "  ABOVE THE FLOOR" if glibc > floor or (floor_cxx and need.get("GLIBCXX", (0,)) > floor_cxx) else ""
        cxx = ".".join(map(str, need["GLIBCXX"])) if "GLIBCXX" in need else "-"
        print(f"  GLIBC_{'.'.join(map(str, glibc)):<6} GLIBCXX_{cxx:<8} {os.path.relpath(path, args.dir)}{mark}")
        if mark:
            above.append(path)
    newest = max(n.get("GLIBC", (0,)) for n in needs)
    newest_cxx = max(n.get("GLIBCXX", (0,)) for n in needs)
    print(f"check_floor: {len(files)} files ({len(cores)} cores) need glibc >= {'.'.join(map(str, newest))}"
          f" and libstdc++ GLIBCXX >= {'.'.join(map(str, newest_cxx))}; floor {args.glibc}"
          f"{' / ' + args.glibcxx if args.glibcxx else ''}: {'FAIL' if above else 'ok'}")
    return 1 if above else 0


if __name__ == "__main__":
    sys.exit(main())
