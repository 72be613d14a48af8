"""Batch runs over many files (no bpy): arguments, scheduling of Blender workers, summary.

The command runs in one Blender process (the coordinator) that starts worker
Blender processes (--jobs of them) on chunks of the inputs. A worker writes one
report per input; when a worker dies (Blender itself crashed on a file), the
coordinator marks the input it was on as an error and hands the rest of its
chunk to a new worker, so one bad file never stops the others.

Each run has a run id; workers stamp it on their reports and the coordinator
counts only reports of its own run. The output folder is locked for the run
(core.files.OutputDir), outputs are written under temporary names and renamed
when complete, and an output that would replace an input, or a file FaceKeep
did not write, refuses that input instead. SIGTERM / SIGINT stop the workers,
remove their temporary files and write a summary marked interrupted.
Exit status: 0 every input processed (a model without a face counts as
processed), 1 some input failed or the run was stopped or could not start,
2 usage error.
"""
import argparse
import contextlib
import dataclasses
import glob
import hashlib
import json
import os
import signal
import sys
import tempfile
import time

from . import files
from .errors import FaceKeepError
from .formats import STATUSES, Entry, Job, JobItem, Report, Summary
from .settings import Settings
from .settings import fields as settings_fields

_startup = {"seconds": None}


def process_age():
    """Seconds since this process started (Linux /proc), or None elsewhere."""
    try:
        with open("/proc/self/stat") as f:
            start_ticks = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return None


def note_startup(script_started=None):
    """Called first by addon/cli.py: how long Blender took to reach our script.
    script_started: time.perf_counter() at the script's first line (the imports since then
    are FaceKeep's time, not Blender's start-up)."""
    age = process_age()
    if age is not None and script_started is not None:
        age = max(0.0, age - (time.perf_counter() - script_started))
    _startup["seconds"] = age


def take_startup():
    """The Blender start-up seconds, once per process (the first input a process handles
    carries it in its report), else None."""
    seconds, _startup["seconds"] = _startup["seconds"], None
    return None if seconds is None else round(seconds, 3)


INPUT_EXTENSIONS = (".blend", ".glb", ".gltf", ".fbx", ".obj", ".dae", ".zae", ".stl", ".ply")
EXPORTS = ("weights", "glb", "fbx", "obj")


class UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def _csv(kind, allowed=None):
    def parse(text):
        items = [t.strip() for t in text.split(",") if t.strip()]
        bad = [t for t in items if allowed and t not in allowed]
        if bad or not items:
            raise argparse.ArgumentTypeError(f"{kind}: expected a comma list of {', '.join(allowed or ['names'])}, "
                                             f"got {text!r}")
        return tuple(items)
    return parse


def _shard(text):
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard takes K/N, got {text!r}") from None
    if n < 1 or not 0 <= k < n:
        raise argparse.ArgumentTypeError(f"--shard K/N needs 0 <= K < N, got {text!r}")
    return k, n


def _ratio_option(flag):
    """An argparse type for a comma list of ratios (core.lod.parse_ratios, as the panel's)."""
    def parse(text):
        from .lod import parse_ratios
        try:
            return parse_ratios(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{flag}: {exc}") from None
    return parse


def add_settings_options(p):
    """One option per Settings field (core/settings.py holds names, defaults, ranges, help)."""
    g = p.add_argument_group("detection settings (as in the panel)")
    for f in settings_fields():
        m = f.metadata
        if m["cli"] is False:
            continue
        flag = "--" + (m["cli"] or f.name).replace("_", "-")
        if f.type is bool:
            if f.default:
                g.add_argument("--no-" + flag[2:], dest=f.name, action="store_false", help="skip: " + m["help"])
            else:
                g.add_argument(flag, dest=f.name, action="store_true", help=m["help"])
            continue
        kw = {"dest": f.name, "help": m["help"]}
        if f.type is tuple:
            default = f.default_factory()
            kw.update(type=_csv(f.name, m["choices"]), default=default,
                      help=m["help"] + " (comma list" + (f" of {','.join(m['choices'])}" if m["choices"] else "")
                      + f"; default {','.join(default)})")
        else:
            kw.update(type=f.type, default=f.default)
            if m["choices"]:
                kw["choices"] = m["choices"]
                if all(c == c.upper() for c in m["choices"]):
                    kw["type"] = str.upper
            elif m["range"]:
                kw["help"] += f" ({m['range'][0]}..{m['range'][1]}, default {f.default})"
        g.add_argument(flag, **kw)


def settings_from(args):
    s = Settings(**{f.name: getattr(args, f.name) for f in settings_fields() if f.metadata["cli"] is not False})
    if getattr(args, "decimate", None) is not None:  # --decimate RATIO: the setting's own range checks it
        s.decimate_ratio = args.decimate
    try:
        return s.validate()
    except FaceKeepError as exc:
        raise UsageError(str(exc)) from None


def parser():
    p = _Parser(prog="facekeep", description="FaceKeep batch commands (run inside blender --background)")
    sub = p.add_subparsers(dest="command")
    det = sub.add_parser("detect", help="find the face of every input and write the results")
    det.add_argument("inputs", nargs="+", metavar="INPUT")
    det.add_argument("--output-dir", required=True)
    det.add_argument("--objects", type=_csv("objects"), default=None, help="names of the character objects")
    det.add_argument("--decimate", type=float, default=None, metavar="RATIO", help="add the Decimate modifier")
    det.add_argument("--export", type=_csv("exports", EXPORTS), default=(), help="comma list of " + ",".join(EXPORTS))
    det.add_argument("--lods", type=_ratio_option("--lods"), default=(), metavar="RATIOS",
                     help="add <object>_LOD1, _LOD2, ... at these triangle ratios (e.g. 0.5,0.25,0.1) made by "
                          "FaceKeep's simplifier to the .blend and the glb/fbx exports (one LOD chain each)")
    det.add_argument("--lod-files", action="store_true",
                     help="with --lods: glb/fbx as one file per level, NAME_LOD0 (the original) .. NAME_LOD<n>, "
                          "for pipelines that import the levels one by one, instead of one chain")
    det.add_argument("--jobs", type=int, default=1, help="Blender processes in parallel")
    det.add_argument("--force", action="store_true",
                     help="replace files in the output folder that FaceKeep did not write or that were changed "
                          "since (an artist's edit); inputs, folders and links are never replaced")
    det.add_argument("--shard", type=_shard, default=None, metavar="K/N", help="process inputs K, K+N, ... (K from 0)")
    # internal: a task of a cluster run (addon/cluster.py) writes its one input into the run's
    # folder under the name the client planned, as part of run RUNID, and no summary
    det.add_argument("--join", default=None, metavar="RUNID", help=argparse.SUPPRESS)
    det.add_argument("--name", default=None, help=argparse.SUPPRESS)
    add_settings_options(det)
    ev = sub.add_parser("evaluate", help="decimate samples plainly and with FaceKeep, and measure both")
    ev.add_argument("samples", nargs="+", metavar="SAMPLE", help="sample names from blend_samples/manifest.json")
    ev.add_argument("--output-dir", required=True)
    ev.add_argument("--ratios", type=_ratio_option("--ratios"), default=(0.5, 0.25, 0.1, 0.05))
    ev.add_argument("--samples-dir", default=None, help="where the built .blend samples are")
    add_settings_options(ev)
    wk = sub.add_parser("worker")  # internal: the coordinator's worker processes
    wk.add_argument("job", help="the job file the coordinator wrote")
    return p


def parse(argv):
    args = parser().parse_args(argv)
    if args.command is None:
        raise UsageError("facekeep: give a command: detect or evaluate")
    if args.command == "worker":
        return args
    args.output_dir = os.path.abspath(args.output_dir)  # Blender's savers refuse relative paths
    if args.command == "detect":
        if args.jobs < 1:
            raise UsageError("--jobs must be >= 1")
        if (args.join or args.name) and len(args.inputs) != 1:
            raise UsageError("--join and --name take exactly one input")
        if args.lod_files and not args.lods:
            raise UsageError("--lod-files needs --lods")
        for path in args.inputs:
            if not path.lower().endswith(INPUT_EXTENSIONS):
                raise UsageError(f"{path}: unsupported input type (use {', '.join(INPUT_EXTENSIONS)})")
        args.inputs = [os.path.abspath(p) for p in args.inputs]
    settings_from(args)  # validates
    return args


# -- what a run writes, and under which names ---------------------------------------------

SUMMARY = "summary.json"
# Memory one worker Blender is taken to need before any worker of the run has ended (twice
# the samples' peak, 0.5 GB); from then on the largest peak a worker had (its wait4 maximum
# RSS) decides whether another one may start (_Workers.may_start): inputs of millions of
# triangles need several GB each.
WORKER_MEMORY = 1 << 30
STOP_GRACE_SECONDS = 10  # how long stopped workers get before they are killed


def report_path(output_dir, name):
    return os.path.join(output_dir, name + ".report.json")


LEVEL_FILE_EXPORTS = ("glb", "fbx")  # the exports --lod-files writes one file per level of


def output_paths(output_dir, name, exports, level_files=0):
    """Every file the run writes for one input, the report last. level_files: the LOD levels
    (--lods with --lod-files): glb and fbx then as NAME_LOD0 .. NAME_LOD<n>, one per level."""
    ext = {"weights": ".weights", "glb": ".glb", "fbx": ".fbx", "obj": ".obj"}
    out = [os.path.join(output_dir, name + ".blend")]
    for e in exports:
        if level_files and e in LEVEL_FILE_EXPORTS:
            out += [os.path.join(output_dir, f"{name}_LOD{k}{ext[e]}") for k in range(level_files + 1)]
        else:
            out.append(os.path.join(output_dir, name + ext[e]))
    return out + [report_path(output_dir, name)]


def level_files(args):
    """The LOD levels whose files --lod-files writes (0: one chain per file)."""
    return len(args.lods) if getattr(args, "lod_files", False) else 0


def read_report(path, run_id=None):
    """The Report at `path` (only one of run `run_id` when given), else None (missing, not a
    report, or of a newer schema)."""
    try:
        with open(path, encoding="utf-8") as f:
            rep = Report.from_dict(json.load(f))
    except (OSError, ValueError, TypeError):
        return None
    if not rep.name or not isinstance(rep.name, str) or rep.status not in STATUSES:
        return None
    if run_id is not None and rep.run_id != run_id:
        return None
    return rep


def write_report(out, path, rep):
    """Write Report `rep` at `path` unless that would replace what must not be replaced (or the
    file system refuses): True when written. One input's report never ends the run."""
    try:
        out.write_json(path, rep.to_dict())
        return True
    except (FaceKeepError, OSError):
        return False


def error_report(item, message, run_id):
    return Report(input=item.input, name=item.name, status="error", message=message, run_id=run_id)


def previous_names(output_dir):
    """{input path: name} of the reports already in output_dir (earlier runs)."""
    out = {}
    for rp in glob.glob(os.path.join(glob.escape(output_dir), "*.report.json")):
        rep = read_report(rp)
        if rep and isinstance(rep.input, str) and rep.input and rp == report_path(output_dir, rep.name):
            out[rep.input] = rep.name
    return out


# What the longest name written for an input adds to its stem: the report's temporary name
# with Blender's saver's "@" (core/files.py temp_name), with room for a level's suffix
NAME_OVERHEAD = (len(".") + len(".report.json") + len(files.TEMP_MARK) + len(files.new_token()) + len(".json")
                 + len("@") + len("_LOD99"))


def stem_limit(output_dir):
    """The longest stem (in bytes) whose every output name fits the output folder's file system."""
    try:
        name_max = os.pathconf(output_dir if os.path.isdir(output_dir) else os.path.dirname(output_dir),
                               "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    return max(16, name_max - NAME_OVERHEAD)


def short_stem(stem, limit):
    """`stem` when it fits `limit` bytes, else its start (whole characters) and a hash of all
    of it: the same long stem gives the same short one in every run."""
    raw = stem.encode("utf-8", errors="surrogateescape")
    if len(raw) <= limit:
        return stem
    head = raw[:limit - 9].decode("utf-8", errors="ignore")
    return head + "_" + hashlib.sha1(raw).hexdigest()[:8]


def output_names(inputs, previous=None, limit=200):
    """A file name stem per input. An input keeps the name an earlier run into the same folder
    gave it (`previous`, {input: name}); otherwise its file name's stem (shortened to `limit`
    bytes, stem_limit), plus a short hash of its path when another input of the run, or an
    earlier one, has that stem."""
    previous = {k: v for k, v in (previous or {}).items() if len(v.encode("utf-8", "surrogateescape")) <= limit}
    taken = {}
    for inp, name in previous.items():
        taken.setdefault(name, inp)
    stems = [short_stem(os.path.splitext(os.path.basename(p))[0], limit - 9) for p in inputs]
    out = []
    for path, stem in zip(inputs, stems):
        path = os.path.abspath(path)
        if path in previous:
            out.append(previous[path])
        elif stems.count(stem) > 1 or taken.get(stem, path) != path:
            out.append(stem + "_" + hashlib.sha1(path.encode("utf-8", "surrogateescape")).hexdigest()[:8])
        else:
            out.append(stem)
    return out


@dataclasses.dataclass
class Item:
    input: str
    name: str
    outputs: list          # absolute paths, the report last
    conflict: str = None   # why this input is refused before it runs

    @property
    def report(self):
        return self.outputs[-1]


def plan(inputs, all_inputs, out, exports, names=None, levels=0):
    """Items for `inputs` (names over `all_inputs`, so shards agree) with their outputs checked:
    an output that is an input, or a file FaceKeep did not write, refuses that input. names:
    the stems to use for `all_inputs` (a cluster task gets its client's); levels: output_paths'
    level_files."""
    names = dict(zip(all_inputs, names or output_names(all_inputs, previous_names(out.path),
                                                        stem_limit(out.path))))
    written = out.written()
    items, claimed = [], {}
    for path in inputs:
        item = Item(path, names[path], output_paths(out.path, names[path], exports, levels))
        for target in item.outputs:
            why = out.conflict(target, written)
            if why is None and target in claimed:
                why = f"its output {target} is also {claimed[target]}'s"
            if why:
                item.conflict = why
                break
        for target in item.outputs:
            claimed.setdefault(target, path)
        items.append(item)
    return items


def worker_slots(requested, n_inputs, cpus=None, mem_available=None):
    """--jobs, capped by the inputs, the cores and the memory available (None: unknown)."""
    cpus = cpus or os.cpu_count() or 1
    if mem_available is None:
        mem_available = _mem_available()
    by_memory = max(1, mem_available // WORKER_MEMORY) if mem_available else requested
    return max(1, min(requested, n_inputs, cpus, by_memory))


def fits(need, available, running_rss):
    """Whether a worker that needs `need` bytes fits in `available` (MemAvailable now) while the
    running workers, now at `running_rss` bytes each, may still grow to `need` each."""
    growth = sum(max(0, need - rss) for rss in running_rss)
    return available - growth >= need


def _rss(pid):
    """Resident memory of process `pid` in bytes (0 when it cannot be read)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _mem_available():
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _exit_reason(code):
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


# -- the coordinator -------------------------------------------------------------------------

class _Workers:
    """The worker Blender processes of one run, each in a process group of its own."""

    def __init__(self, blender, cli, job_dir, job):
        self.blender, self.cli, self.job_dir, self.job = blender, cli, job_dir, job
        self.running = []  # (process, items)
        self.count = 0
        self.peak = 0      # the largest peak RSS of a worker that ended (bytes)

    def start(self, items):
        import subprocess  # (here: a single input runs without workers, and the import took 2 ms of it)
        self.count += 1
        path = os.path.join(self.job_dir, f"worker{self.count}.json")
        job = dataclasses.replace(self.job, items=[JobItem(input=i.input, name=i.name) for i in items])
        with open(path, "w") as f:
            json.dump(job.to_dict(), f)
        cmd = [self.blender, "--background", "--factory-startup", "--disable-autoexec", "--python", self.cli,
               "--", "worker", path]
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=None,
                                start_new_session=True)
        self.running.append((proc, items))

    def finished(self):
        """The workers that ended, reaped here with their peak memory (wait4's maximum RSS),
        the largest of which is what the next worker is expected to need."""
        done = []
        for entry in list(self.running):
            proc = entry[0]
            try:
                pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            except ChildProcessError:  # reaped elsewhere already
                pid, status, usage = proc.pid, None, None
            if pid == 0:
                continue
            if status is not None:
                proc.returncode = os.waitstatus_to_exitcode(status)
                self.peak = max(self.peak, usage.ru_maxrss * 1024)  # (Linux: KiB)
            elif proc.poll() is None:
                continue
            self.running.remove(entry)
            done.append(entry)
        return done

    def need(self, running_rss=()):
        """Memory one worker is expected to need: the most any worker of this run has held (the
        peak of those that ended, the resident memory of those running), at least WORKER_MEMORY."""
        return max([WORKER_MEMORY, self.peak, *running_rss])

    def may_start(self, available=None):
        """Whether one more worker fits (always, when none runs)."""
        if not self.running:
            return True
        available = _mem_available() if available is None else available
        if available is None:
            return True
        rss = [_rss(p.pid) for p, _ in self.running]
        return fits(self.need(rss), available, rss)

    def stop(self):
        """TERM every worker's group, KILL what is left after STOP_GRACE_SECONDS."""
        import subprocess  # (see start)
        for proc, _ in self.running:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGTERM)
        deadline = time.time() + STOP_GRACE_SECONDS
        for proc, _ in self.running:
            try:
                proc.wait(max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        stopped = self.running
        self.running = []
        return stopped


@contextlib.contextmanager
def _stop_signals(flag):
    """SIGTERM / SIGINT set flag['signal'] instead of ending the coordinator at once."""
    def handler(signum, _frame):
        flag["signal"] = signum
    old = {}
    try:
        for s in (signal.SIGTERM, signal.SIGINT):
            old[s] = signal.signal(s, handler)
    except ValueError:  # not the main thread: no handlers
        pass
    try:
        yield
    finally:
        for s, h in old.items():
            if h is not None:  # None: a handler installed from C (Blender's), which Python cannot restore
                signal.signal(s, h)


def open_output(args, run_id, summary=True):
    """The run's inputs (after --shard), its OutputDir (created) and the summary's path (None
    without one); FaceKeepError when the folder cannot be made or the summary not written."""
    inputs = list(args.inputs)
    if args.shard:
        k, n = args.shard
        inputs = inputs[k::n]
    try:
        os.makedirs(args.output_dir, exist_ok=True)
    except OSError as exc:
        raise FaceKeepError(f"cannot create output folder {args.output_dir}: {exc.strerror}") from None
    out = files.OutputDir(args.output_dir, run_id, protect=args.inputs, force=getattr(args, "force", False))
    summary_path = os.path.join(out.path, SUMMARY) if summary else None
    why = out.conflict(summary_path) if summary_path else None
    if why:
        raise FaceKeepError(f"cannot write the summary: {why.replace('its output ', '')}")
    return inputs, out, summary_path


def coordinate(args, blender, cli, log=None, inline=None):
    """Run the inputs (after --shard) in worker Blender processes; write summary.json; return the
    exit status. Raises FaceKeepError when the run cannot start (the folder is busy or unusable).
    inline(job): runs a job's items in this process; used when there is a single input (nothing
    to schedule, one Blender start-up instead of two). A crash of Blender itself then ends the
    run without a summary (exit status non-zero); with two or more inputs each runs in a worker."""
    log = log or (lambda m: print(m, file=sys.stderr, flush=True))
    t0 = time.time()
    joined = getattr(args, "join", None)
    inputs, out, summary_path = open_output(args, joined or files.new_token(), summary=not joined)
    out.joined = bool(joined)
    out.lock(shared=bool(joined))
    try:
        if not joined:  # (a cluster task leaves the temporaries to its client: other tasks are writing)
            stale = out.remove_temps(any_run=True)  # left by a run that was killed
            if stale:
                log(f"[facekeep] removed {len(stale)} temporary file(s) of an earlier run that was stopped")
        return _run(args, blender, cli, log, t0, out, inputs, summary_path, inline)
    finally:
        out.unlock()


def output_options(args, settings):
    """Every option that changes what a run writes for an input, as plain data (a job carries
    them; a report records them, and --resume redoes an input whose report's differ)."""
    return job_of(args, settings).output_options()


def job_of(args, settings, **kw):
    """The Job of a run's arguments (kw: the run's own fields: run id, output folder, ...)."""
    return Job(settings=settings.to_dict(), objects=list(args.objects) if args.objects else None,
               decimate=args.decimate, export=list(args.export), lods=list(args.lods),
               lod_files=bool(getattr(args, "lod_files", False)), **kw)


def _run(args, blender, cli, log, t0, out, inputs, summary_path, inline=None):
    settings = settings_from(args)
    items = plan(inputs, list(args.inputs), out, args.export, names=[args.name] if getattr(args, "name", None) else None,
                 levels=level_files(args))
    results = {}  # input -> Report of this run
    for item in items:
        if item.conflict:
            rep = error_report(item, f"refused: {item.conflict}", out.run_id)
            write_report(out, item.report, rep)  # (refused too when the report itself is the conflict)
            results[item.input] = rep
            log(f"[facekeep] error   {os.path.basename(item.input)}: {rep.message}")
    pending = [i for i in items if not i.conflict]
    jobs = worker_slots(args.jobs, len(pending)) if pending else 0
    if pending and jobs < args.jobs:
        log(f"[facekeep] --jobs {args.jobs} capped to {jobs} (inputs, cores, memory)")
    chunk = max(1, -(-len(pending) // max(jobs, 1)))
    flag = {"signal": None}
    job = job_of(args, settings, run_id=out.run_id, coordinator_pid=os.getpid(), output_dir=out.path,
                 protect=list(args.inputs), total=len(inputs), force=out.force, joined=out.joined)
    with tempfile.TemporaryDirectory(prefix="facekeep-run-") as job_dir, _stop_signals(flag):
        workers = _Workers(blender, cli, job_dir, job)
        waiting = False
        in_process = inline is not None and len(pending) == 1
        if in_process:
            item = pending.pop()
            inline(dataclasses.replace(job, items=[JobItem(input=item.input, name=item.name)]))
            rep = read_report(item.report, out.run_id)
            results[item.input] = rep or error_report(item, "no report was written by this run", out.run_id)
            jobs = 0
        while (pending or workers.running) and not flag["signal"]:
            while pending and len(workers.running) < jobs:
                if not workers.may_start():  # what the workers measured does not leave room for one more
                    if not waiting:
                        log(f"[facekeep] {len(workers.running)} worker(s) running: the next waits for memory "
                            f"(a worker has needed {workers.need() / 2**30:.1f} GiB)")
                    waiting = True
                    break
                waiting = False
                batch, pending = pending[:chunk], pending[chunk:]
                workers.start(batch)
            time.sleep(0.2)
            for proc, batch in workers.finished():
                pending[:0] = _collect(out, proc, batch, results, log)
        if flag["signal"]:
            name = signal.Signals(flag["signal"]).name
            log(f"[facekeep] {name}: stopping {len(workers.running)} worker(s)")
            for proc, batch in workers.stop():
                _collect(out, proc, batch, results, None)
            out.remove_temps()
            # a worker stopped between putting an input's first file in place and its report
            # leaves that input half done: what this run wrote of it goes too (whole inputs or none)
            for item in items:
                if item.input not in results:
                    for target in item.outputs:
                        if out.written_by_this_run(target):
                            with contextlib.suppress(OSError):
                                os.remove(target)
    interrupted = flag["signal"] is not None
    entries = []
    for item in items:
        rep = results.get(item.input)
        if rep is None:
            rep = (Report(status="interrupted", message="not processed: the run was stopped") if interrupted else
                   error_report(item, "no report was written by this run", out.run_id))
        entries.append(Entry.of(item.input, item.name, rep, item.report if os.path.exists(item.report) else None))
    summary = Summary(run_id=out.run_id, inputs=len(inputs), counts=Summary.count(entries),
                      seconds=round(time.time() - t0, 2), jobs=jobs, in_process=in_process, interrupted=interrupted,
                      signal=signal.Signals(flag["signal"]).name if interrupted else None,
                      shard=list(args.shard) if args.shard else None, settings=settings.to_dict(), results=entries)
    if summary_path is None:  # a cluster task: its client writes the summary
        return summary.exit_status
    out.write_json(summary_path, summary.to_dict())
    log(summary_line(summary, summary_path))
    return summary.exit_status


def summary_line(summary, path):
    """The run's last line on stderr."""
    c = summary.counts
    review = sum(1 for e in summary.results if e.status == "ok" and e.review)
    return (f"[facekeep] {c['ok']} ok" + (f" ({review} to review)" if review else "") +
            f", {c['no_face']} no face, {c['error']} failed"
            + (f", {c['interrupted']} not processed (stopped)" if summary.interrupted else "")
            + (f" ({summary.skipped} skipped by --resume)" if summary.skipped else "")
            + f" of {summary.inputs} in {summary.seconds} s; summary: {path}")


def _collect(out, proc, batch, results, log):
    """Read the reports of a worker that ended; returns the items to run again (after the one
    it died on, which gets an error report). log None: the worker was stopped, not crashed."""
    missing = []
    for item in batch:
        rep = read_report(item.report, out.run_id)
        if rep is None:
            missing.append(item)
        else:
            results[item.input] = rep
    if not missing or log is None:
        return []
    bad = missing[0]
    reason = _exit_reason(proc.returncode)
    out.remove_temps()
    for target in bad.outputs[:-1]:  # what it wrote of this input before it died
        if os.path.exists(target) and out.conflict(target) is None:
            os.remove(target)
    rep = error_report(bad, f"Blender ended ({reason}) while processing this file", out.run_id)
    write_report(out, bad.report, rep)
    results[bad.input] = rep
    log(f"[facekeep] error   {os.path.basename(bad.input)}: {rep.message}")
    return missing[1:]
