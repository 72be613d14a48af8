"""The batch on a Dask cluster (addon/cluster.py): planning, resume, the task, the summary.

The client (system Python, not Blender) plans the names of every input exactly as the local
batch does (core/batch.py: names stable per output folder, conflicts with inputs and foreign
files refused), holds the output folder's lock shared for the whole run (a local run cannot
start in between) and its cluster lock exclusive (nor a second cluster run), and submits one
task per input. A task runs the single-input Blender command on its worker:

    blender --background --factory-startup --disable-autoexec --python addon/cli.py --
        detect FILE --output-dir DIR --join RUNID --name NAME [detect options]

which writes DIR/NAME.* under temporary names and renames each file when it is complete
(core/files.py), so a task that runs twice (a worker lost after finishing, a retry) leaves
whole files, never half-written or doubled ones. The task itself (run_task) lives in
addon/cluster.py, the client's __main__: Dask sends functions of __main__ by value, so the
scheduler and the workers need no FaceKeep of their own.
"""
import dataclasses
import json
import os
import sys

from . import batch, files
from .formats import Entry, Summary, TaskSpec

DONE = ("ok", "no_face")


@dataclasses.dataclass
class Task:
    """What a worker needs to process one input (plain data: it travels to the worker)."""
    input: str
    name: str
    output_dir: str
    run_id: str
    command: list          # the Blender command, without --output-dir/--join/--name/the input
    timeout: float
    stop_event: str        # name of the Dask Event that stops the run
    submitted: float       # client's time.time() at submission

    def argv(self):
        return self.command + ["--", "detect", self.input, "--output-dir", self.output_dir, "--join", self.run_id,
                               "--name", self.name] + self.forward

    forward: list = dataclasses.field(default_factory=list)


def blender_command(blender, cli):
    return [blender, "--background", "--factory-startup", "--disable-autoexec", "--python", cli]


# The client's own options (addon/cluster.py builds its parser from these), and the local
# batch's that a cluster run sets itself: none of them is passed on to the tasks
CLIENT_OPTIONS = (
    ("--scheduler", {"default": None, "help": "the Dask scheduler (tcp://HOST:PORT); none: a LocalCluster"}),
    ("--resume", {"action": "store_true", "help": "skip inputs already done with the same content and options"}),
    ("--timeout", {"type": float, "default": 1800.0, "help": "seconds one input may take"}),
    ("--blender", {"default": "blender", "help": "the Blender the workers run"}),
)
SET_BY_THE_CLIENT = ("--output-dir", "--jobs", "--shard", "--join", "--name")


def forwarded_options(argv):
    """The detect options to pass on to every task: everything after the inputs except the
    options the client itself handles."""
    own = {name: 0 if spec.get("action") == "store_true" else 1 for name, spec in CLIENT_OPTIONS}
    own.update({name: 1 for name in SET_BY_THE_CLIENT})
    out, skip = [], 0
    for a in argv:
        if skip:
            skip -= 1
            continue
        key = a.split("=", 1)[0]
        if key in own:
            skip = own[key] if "=" not in a else 0
            continue
        out.append(a)
    return out


def is_done(item, options):
    """Whether an input already has a complete output made from the same content with the same
    options (core/batch.py output_options): its report says ok or no_face, names this input's
    content (size and SHA-256: an older file restored under the name is not it) and these
    options, and every file it lists exists. What --resume skips."""
    rep = batch.read_report(item.report)
    if rep is None or rep.status not in DONE or rep.name != item.name or rep.options != options:
        return False
    if not set(item.outputs[:-1]) <= set(rep.outputs) or not all(os.path.isfile(p) for p in rep.outputs):
        return False
    return files.same_content(item.input, rep.input_identity)


def task_spec(task):
    """What travels to the worker: a core.formats.TaskSpec as plain data (a worker needs no FaceKeep
    of its own, so it reads the fields by name)."""
    return TaskSpec(argv=task.argv(), input=task.input, report=batch.report_path(task.output_dir, task.name),
                run_id=task.run_id, timeout=task.timeout, stop_event=task.stop_event, submitted=task.submitted,
                key=task_key(task.name, task.run_id), started_queue=started_queue(task.run_id)).to_dict()


def task_key(name, run_id):
    """The Dask key of an input's task."""
    return f"facekeep-{name}-{run_id}"


def started_queue(run_id):
    """The Dask Queue a task puts its key on when it starts (the client's hang clock)."""
    return f"facekeep-started-{run_id}"


def entry(item, rep):
    """A summary Entry (the local batch's fields, plus where it ran and how long it waited)."""
    return Entry.of(item.input, item.name, rep, item.report if os.path.exists(item.report) else None)


def summary(run_id, inputs, entries, seconds, interrupted, settings, scheduler, workers, signal_name=None,
            scheduler_lost=None):
    return Summary(run_id=run_id, inputs=len(inputs), counts=Summary.count(entries), seconds=round(seconds, 2),
                   jobs=workers, in_process=False, interrupted=interrupted,
                   signal=signal_name if interrupted else None, settings=settings, scheduler=scheduler,
                   scheduler_lost=scheduler_lost, skipped=sum(1 for e in entries if e.skipped), results=entries)


def eta(done, total, elapsed):
    if done == 0:
        return "?"
    left = elapsed / done * (total - done)
    return f"{int(left // 60)}:{int(left % 60):02d}"


def progress_line(done, total, elapsed, tty):
    bar = ""
    if tty:
        width = 30
        filled = int(width * done / max(total, 1))
        bar = "[" + "#" * filled + "." * (width - filled) + "] "
    return f"{bar}{done}/{total} done, {elapsed:.0f} s, ETA {eta(done, total, elapsed)}"


def write_error_report(out, item, message):
    rep = batch.error_report(item, message, out.run_id)
    batch.write_report(out, item.report, rep)
    return rep


def dump(obj):
    return json.dumps(obj, sort_keys=True)


def stderr_is_tty():
    return sys.stderr.isatty()
