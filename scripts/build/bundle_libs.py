"""Makes the built native module self-contained, the way `auditwheel repair` makes a wheel:
every shared library it loads beyond glibc (OpenCV, Embree, TBB, libstdc++ and what they
need) is copied next to it into libs_<abi>/ (one folder per Python ABI: cp311 and cp313
bring different library versions), and run paths are set to $ORIGIN so that the module
finds them there and they find each other, on a machine without Debian's libraries.

    python3 scripts/build/bundle_libs.py MODULE.so     (needs ldd and patchelf)

The release build (scripts/build/release.sh) sets two variables: FACEKEEP_BUNDLE_FOLDER, one
folder for every core (built in one root, they load the same libraries), and
FACEKEEP_SYSTEM_LIBS, libraries left to the system: an old libstdc++ bundled and loaded first
shadows the system's newer one for everything loaded after it (Debian unstable's NumPy then
fails: GLIBCXX_3.4.29 not found), and every system the floor admits has a libstdc++ at least
as new as the build root's (check_floor.py checks that too).

Prints the newest glibc symbol version the module and its libraries need: the oldest glibc
a machine must have to load it.
"""
import os
import re
import shutil
import subprocess
import sys

from check_floor import required_versions

# glibc's own libraries: the system's, always (bundling them breaks the loader)
GLIBC = re.compile(r"^(libc|libm|libpthread|libdl|librt|libresolv|libutil|libanl|ld-linux[-\w]*)\.so")


def system_lib(soname):
    """Whether a library stays the system's: glibc's, or one FACEKEEP_SYSTEM_LIBS names
    (comma-separated sonames without their version: libstdc++,libgcc_s)."""
    extra = [n.strip() for n in os.environ.get("FACEKEEP_SYSTEM_LIBS", "").split(",") if n.strip()]
    return bool(GLIBC.match(soname)) or any(soname.startswith(n + ".so") for n in extra)


def needed(path):
    """Resolved paths of the shared libraries `path` loads (transitively, as ldd reports)."""
    out = subprocess.run(["ldd", path], capture_output=True, text=True, check=True).stdout
    libs = []
    for line in out.splitlines():
        m = re.match(r"\s*(\S+) => (\S+) \(", line)
        if m and not system_lib(m.group(1)):
            libs.append((m.group(1), m.group(2)))
        elif "not found" in line:
            raise SystemExit(f"bundle_libs: {line.strip()} (for {path})")
    return libs


def glibc_needed(path):
    return required_versions(path).get("GLIBC", (0, 0))


def main(module):
    module = os.path.abspath(module)
    abi = re.search(r"cpython-(\d+)", os.path.basename(module))
    folder = os.environ.get("FACEKEEP_BUNDLE_FOLDER") or (f"libs_cp{abi.group(1)}" if abi else "libs")
    dest = os.path.join(os.path.dirname(module), folder)
    # the libraries as the system resolves them, before the module points at its own copies
    subprocess.run(["patchelf", "--remove-rpath", module], check=True)
    libs = needed(module)
    shutil.rmtree(dest, ignore_errors=True)
    os.makedirs(dest)
    newest = glibc_needed(module)
    for soname, path in libs:
        target = os.path.join(dest, soname)
        shutil.copy2(os.path.realpath(path), target)
        os.chmod(target, 0o755)
        subprocess.run(["patchelf", "--set-rpath", "$ORIGIN", target], check=True)
        newest = max(newest, glibc_needed(target))
    subprocess.run(["patchelf", "--set-rpath", f"$ORIGIN/{folder}", module], check=True)
    size = sum(os.path.getsize(os.path.join(dest, f)) for f in os.listdir(dest))
    print(f"bundle_libs: {len(libs)} libraries ({size / 1e6:.0f} MB) in {dest}; needs glibc >= "
          f"{'.'.join(map(str, newest))}")


if __name__ == "__main__":
    for m in sys.argv[1:]:
        main(m)
