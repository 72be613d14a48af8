"""Writing files so that nobody ever sees half of one, and inputs are never written (no bpy).

Every file FaceKeep writes goes through `atomic_path`: the writer (Python, Blender's
saver, an exporter) writes a hidden temporary name next to the target, which is
renamed onto the target only when the writer finished; on any failure the temporary
name is removed. Temporary names carry TEMP_MARK and a token (a run id), so a clean-up
can find every one a run made, including the `NAME@` Blender's saver makes of its own.

An output folder used by the batch (`OutputDir`) also holds `.facekeep/`: a lock (one
run at a time) and a ledger of the file names FaceKeep wrote there. A file in the
folder that FaceKeep did not write, one changed since FaceKeep wrote it (an artist's save
over it), a link, or one of the run's inputs (also through a hard or symbolic link), is
never replaced.
"""
import contextlib
import errno
import fcntl
import glob
import hashlib
import json
import os
import stat
import time

from .errors import FaceKeepError
from .formats import Identity, WrittenFile

TEMP_MARK = ".fk-part-"
STATE_DIR = ".facekeep"


def new_token():
    """A run id: sortable by start time, unique across machines."""
    return time.strftime("%Y%m%dT%H%M%S") + "-" + os.urandom(4).hex()


def temp_name(path, token):
    """A hidden name next to `path` that keeps its extension (savers and exporters look at it)."""
    d, base = os.path.split(os.path.abspath(path))
    return os.path.join(d, f".{base}{TEMP_MARK}{token}{os.path.splitext(base)[1]}")


def same_file(a, b):
    """True when paths a and b name one file (also through links); False when either is missing."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_target(path, protect=()):
    """A FaceKeepError when writing `path` would replace a protected file or a folder."""
    for p in protect:
        if same_file(path, p):
            raise FaceKeepError(f"{path} is the input {p}; FaceKeep never overwrites an input "
                                "(choose another output folder)")
    if os.path.isdir(path):
        raise FaceKeepError(f"{path} is a folder; it cannot be replaced by a file")


def _remove(path):
    with contextlib.suppress(FileNotFoundError):
        os.remove(path)


@contextlib.contextmanager
def atomic_path(path, token=None, protect=(), on_commit=None):
    """Yields a temporary path for the caller to write; renames it onto `path` when the
    block ends without error and the file exists, removes it otherwise. `protect`: paths
    that `path` must not be (inputs). `on_commit(path, tmp)`: a context manager the rename
    runs in (it may raise to refuse it, or hold a lock across it)."""
    check_target(path, protect)
    tmp = temp_name(path, token or os.urandom(4).hex())
    try:
        yield tmp
        if not os.path.isfile(tmp):
            raise FaceKeepError(f"nothing was written for {path}")
        check_target(path, protect)  # again: the folder may have changed meanwhile
        with (on_commit(path, tmp) if on_commit else contextlib.nullcontext()):
            os.chmod(tmp, 0o644)
            os.replace(tmp, path)
    finally:
        _remove(tmp)
        _remove(tmp + "@")  # Blender's saver writes NAME@ and renames it


def write_text(path, text, **kw):
    with atomic_path(path, **kw) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
    return path


def write_json(path, data, **kw):
    return write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n", **kw)


def remove_temps(directory, token=None):
    """Remove every temporary name (of run `token`, or of any run) in `directory`; returns them."""
    pattern = os.path.join(glob.escape(directory), f".*{TEMP_MARK}{glob.escape(token) if token else ''}*")
    removed = sorted(glob.glob(pattern))
    for p in removed:
        _remove(p)
    return removed


class FolderBusy(FaceKeepError):
    pass


def identity(path):
    """What tells a file apart from one saved over it under the same name: size, modification
    time (ns), inode and device of the name itself (a link is not followed), or None."""
    try:
        st = os.lstat(path)
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode):
        return None
    return [st.st_size, st.st_mtime_ns, st.st_ino, st.st_dev]


def content_identity(path, chunk=1 << 20):
    """What --resume compares an input by: size, SHA-256 of the content, and the stat fields
    (mtime, inode, device, ctime) that let a later check skip the hashing when none changed
    (a restore from backup or `cp -p` keeps the mtime, never the ctime)."""
    st = os.stat(path)
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(chunk), b""):
            h.update(block)
    return Identity(size=st.st_size, sha256=h.hexdigest(), stat=[st.st_mtime_ns, st.st_ino, st.st_dev,
                                                                 st.st_ctime_ns])


def same_content(path, recorded):
    """Whether the file at `path` is still the content `recorded` (a core.formats.Identity)."""
    if not isinstance(recorded, Identity):
        return False
    try:
        st = os.stat(path)
    except OSError:
        return False
    if st.st_size != recorded.size:
        return False
    if recorded.stat == [st.st_mtime_ns, st.st_ino, st.st_dev, st.st_ctime_ns]:
        return True
    try:
        return content_identity(path).sha256 == recorded.sha256
    except OSError:
        return False


class OutputDir:
    """A batch output folder: targets inside it, the lock, the ledger of what FaceKeep wrote.

    The state folder `.facekeep/` must be a real folder of this user: it is opened without
    following links and every file in it is opened relative to it, also without following
    links, so a link planted there can neither make FaceKeep write outside the output folder
    nor truncate or append to another file. The ledger holds, per file written, its name and
    its identity (`identity`) at the moment it was renamed into place: a file under that name
    may be replaced only while it is still that file. An artist's save over it (a new file
    under the same name) or a ledger line forged for a file FaceKeep did not write is no
    licence. force: replace such files all the same (never an input, a folder or a link)."""

    def __init__(self, path, run_id, protect=(), force=False, joined=False):
        self.path = os.path.abspath(path)
        self.run_id = run_id
        self.protect = tuple(protect)
        self.force = bool(force)
        self.joined = bool(joined)  # a task of a cluster run: writes only while the run is open
        self.state = os.path.join(self.path, STATE_DIR)
        self._lock = None
        self._locks = []

    def target(self, name):
        return os.path.join(self.path, name)

    # -- the state folder, without following links ------------------------------------------

    def _state_fd(self, create=True):
        """A descriptor of `.facekeep/` (made when missing and create); FaceKeepError when it is a
        link, not a folder, or another user's."""
        if create:
            try:
                os.mkdir(self.state, 0o755)
            except FileExistsError:
                pass
            except OSError as exc:
                raise FaceKeepError(f"cannot use output folder {self.path}: {exc.strerror}") from None
        try:
            fd = os.open(self.state, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
        except FileNotFoundError:
            if not create:
                return None
            raise FaceKeepError(f"cannot use output folder {self.path}: {self.state} vanished") from None
        except OSError as exc:
            if exc.errno in (errno.ELOOP, errno.ENOTDIR):
                raise FaceKeepError(f"{self.state} is not a folder but a link or a file; FaceKeep keeps its lock "
                                    "and ledger there and follows no link (remove it)") from None
            raise FaceKeepError(f"cannot use output folder {self.path}: {exc.strerror}") from None
        st = os.fstat(fd)
        if st.st_uid != os.geteuid():
            os.close(fd)
            raise FaceKeepError(f"{self.state} belongs to another user (uid {st.st_uid}); FaceKeep writes its lock "
                                "and ledger only into a folder of its own user (remove it)")
        return fd

    def _open_state(self, name, flags, create=True):
        """Open `.facekeep/NAME` with `flags`, never through a link; None when it is missing
        and not created."""
        dfd = self._state_fd(create=create)
        if dfd is None:
            return None
        try:
            return os.open(name, flags | os.O_NOFOLLOW, 0o644, dir_fd=dfd)
        except FileNotFoundError:
            if flags & os.O_CREAT:
                raise
            return None
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise FaceKeepError(f"{os.path.join(self.state, name)} is a link; FaceKeep follows no link in its "
                                    "state folder (remove it)") from None
            raise FaceKeepError(f"cannot open {os.path.join(self.state, name)}: {exc.strerror}") from None
        finally:
            os.close(dfd)

    # -- one run at a time ------------------------------------------------------------------

    def lock(self, shared=False, name="lock"):
        """Take the folder for this run; FolderBusy when another run holds it. shared: a task
        of a cluster run (core/cluster.py) that shares the folder with the run's other tasks
        and its client, which holds the same lock shared for the whole run, so a local run
        cannot start in between (and the cluster run's own lock, name "cluster-lock", keeps out
        a second cluster run)."""
        try:
            fd = self._open_state(name, os.O_RDWR | os.O_CREAT)
        except OSError as exc:
            raise FaceKeepError(f"cannot write to output folder {self.path}: {exc.strerror}") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise FaceKeepError(f"{os.path.join(self.state, name)} is not a plain file (remove it)")
        try:
            fcntl.flock(fd, (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)
        except OSError as exc:
            holder = os.read(fd, 4096).decode(errors="replace").strip()
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES):
                raise FolderBusy(f"another FaceKeep run is writing to {self.path} ({holder or 'unknown'}); "
                                 "wait for it to end or choose another --output-dir") from None
            raise FaceKeepError(f"cannot lock output folder {self.path}: {exc.strerror}") from None
        if not shared:  # (a shared holder must not erase the line of the one who wrote it)
            os.ftruncate(fd, 0)
            os.write(fd, f"run {self.run_id}, pid {os.getpid()}, started {time.strftime('%Y-%m-%d %H:%M:%S')}\n"
                     .encode())
        self._locks.append(fd)
        self._lock = fd
        return self

    def unlock(self):
        for fd in self._locks:
            os.close(fd)  # closing releases the flock
        self._locks = []
        self._lock = None

    # -- what FaceKeep wrote ----------------------------------------------------------------

    def record(self, path, written_file=None):
        """Note in the ledger that FaceKeep writes `path`, with the identity of `written_file`
        (the temporary name about to be renamed onto it; renaming keeps the identity)."""
        ident = identity(written_file or path)
        line = json.dumps(WrittenFile(name=os.path.basename(path), run=self.run_id,
                                      id=list(ident) if ident is not None else None).to_dict()) + "\n"
        fd = self._open_state("written", os.O_WRONLY | os.O_APPEND | os.O_CREAT)
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise FaceKeepError(f"{os.path.join(self.state, 'written')} is not a plain file (remove it)")
            os.write(fd, line.encode())
        finally:
            os.close(fd)

    def written(self):
        """{name: identity} of the files FaceKeep wrote into this folder (the newest line per
        name wins; a line without an identity, as older versions wrote, has None). The ledger
        only grows, so a second call reads just what was appended since the first."""
        fd = self._open_state("written", os.O_RDONLY, create=False) if os.path.lexists(self.state) else None
        if fd is None:
            self._known, self._known_pos, self._runs = {}, 0, {}
            return {}
        known, pos = getattr(self, "_known", {}), getattr(self, "_known_pos", 0)
        runs = getattr(self, "_runs", {})
        if pos == 0:
            runs = {}
        with os.fdopen(fd, "rb") as f:
            if os.fstat(f.fileno()).st_size < pos:  # replaced by a shorter one: read it all again
                known, pos = {}, 0
            f.seek(pos)
            data = f.read()
        end = data.rfind(b"\n") + 1  # a line still being appended waits for the next call
        for line in data[:end].decode("utf-8", errors="replace").splitlines():
            with contextlib.suppress(ValueError, KeyError, TypeError, AttributeError):
                rec = WrittenFile.from_dict(json.loads(line))
                if rec.name:
                    known[str(rec.name)] = list(rec.id) if isinstance(rec.id, list) else None
                    runs[str(rec.name)] = rec.run
        self._known, self._known_pos, self._runs = known, pos + end, runs
        return dict(known)

    def written_by_this_run(self, path):
        """Whether `path` is a file this run wrote and nobody changed since (the ledger's last
        line for its name is this run's, with the file's identity)."""
        known = self.written()
        name = os.path.basename(path)
        ident = identity(path)
        return ident is not None and self._runs.get(name) == self.run_id and known.get(name) == ident

    def conflict(self, path, written=None):
        """Why `path` must not be written (an input, a folder, a link, a file FaceKeep did not
        write or one changed since), or None."""
        for p in self.protect:
            if same_file(path, p):
                return f"its output {os.path.basename(path)} would overwrite the input {p}"
        if os.path.dirname(os.path.abspath(path)) != self.path:
            return f"its output {path} is outside the output folder {self.path}"
        if os.path.isdir(path) and not os.path.islink(path):
            return f"its output {path} is a folder"
        if not os.path.lexists(path):
            return None
        if os.path.islink(path):
            return f"its output {path} is a link; it is left alone (remove it or choose another --output-dir)"
        if self.force:
            return None
        known = self.written() if written is None else written
        name = os.path.basename(path)
        if name not in known:
            return (f"its output {path} exists and was not written by FaceKeep; it is left alone "
                    "(remove it, choose another --output-dir, or --force to replace it)")
        if known[name] is None or known[name] != identity(path):
            return (f"its output {path} was changed after FaceKeep wrote it (saved over by an edit?); it is "
                    "left alone (remove it, choose another --output-dir, or --force to replace it)")
        return None

    @contextlib.contextmanager
    def _commit(self, path, tmp):
        """Around the rename of `tmp` onto `path`: the run still open (a cluster task's), the
        target checked again (the folder may have changed since the run was planned), then the
        new file recorded."""
        with self._run_open():
            why = self.conflict(path)
            if why:
                raise FaceKeepError(why.replace("its output ", "", 1))
            self.record(path, tmp)
            yield

    # -- a run that several processes write (a cluster run) ---------------------------------

    def _run_file(self):
        return "run-" + "".join(c if c.isalnum() or c in "-_" else "_" for c in self.run_id)

    def open_run(self):
        """The client of a cluster run: mark the run open; its tasks (joined=True) write only
        while it is (close_run)."""
        fd = self._open_state(self._run_file(), os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        try:
            os.write(fd, b"open\n")
        finally:
            os.close(fd)
        return self

    def close_run(self):
        """The client: wait for the commits in flight, then mark the run closed, so a task that
        still runs (a lost scheduler, a hung worker) cannot put a file in place after the
        summary was written."""
        fd = self._open_state(self._run_file(), os.O_RDWR, create=False)
        if fd is None:
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            os.ftruncate(fd, 0)
            os.pwrite(fd, b"closed\n", 0)
            with contextlib.suppress(OSError):
                os.unlink(os.path.join(self.state, self._run_file()))
        finally:
            os.close(fd)

    @contextlib.contextmanager
    def _run_open(self):
        """For a task of a cluster run (joined): hold the run's mark shared across the commit
        and refuse it when the client closed the run; for any other run, nothing."""
        if not getattr(self, "joined", False):
            yield
            return
        fd = self._open_state(self._run_file(), os.O_RDONLY, create=False)
        if fd is None:
            raise FaceKeepError(f"run {self.run_id} was closed by its client (its summary is written); this "
                                "late result is dropped")
        try:
            fcntl.flock(fd, fcntl.LOCK_SH)
            if os.pread(fd, 16, 0) != b"open\n":
                raise FaceKeepError(f"run {self.run_id} was closed by its client (its summary is written); this "
                                    "late result is dropped")
            yield
        finally:
            os.close(fd)

    @contextlib.contextmanager
    def atomic(self, path):
        """atomic_path for a target in this folder: protected inputs, foreign or changed files
        refused at the commit too, the new file recorded in the ledger."""
        with atomic_path(path, token=self.run_id, protect=self.protect, on_commit=self._commit) as tmp:
            yield tmp

    def write_json(self, path, data):
        with self.atomic(path) as tmp:
            with open(tmp, "w", encoding="utf-8") as f:
                json.dump(data, f, indent=2, sort_keys=True)
                f.write("\n")
        return path

    def remove_temps(self, any_run=False):
        return remove_temps(self.path, None if any_run else self.run_id)
