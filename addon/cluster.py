"""FaceKeep's batch on a Dask cluster, run with the system Python (not inside Blender):

    /usr/bin/python3 addon/cluster.py detect INPUT... --output-dir DIR [--scheduler tcp://HOST:PORT]
        [--resume] [--timeout SECONDS] [--blender PATH] [detect options]

One task per input file; each runs the single-input Blender command on a worker that has the
resource `blender` (start workers with `--resources blender=1` per Blender they may run).
Without --scheduler a LocalCluster sized to this machine runs the tasks (the same slots the
local batch's --jobs allows). Inputs and DIR must be on storage every worker sees, at the same
paths. --resume skips inputs whose outputs are complete, newer than the input and made with
the same settings. A task whose Blender crashes is retried once; a worker lost mid-task is
replaced by Dask (the task runs again elsewhere). Ctrl-C cancels what is left and leaves only
complete outputs. Writes DIR/summary.json like the local batch (plus, per input, the worker
and how long the task waited); exit status 0 when every input was processed, 1 when some
failed or the run was stopped or could not start, 2 for a usage error.
"""
import argparse
import contextlib
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

USAGE = ("usage: python3 addon/cluster.py detect INPUT... --output-dir DIR [--scheduler tcp://HOST:PORT] "
         "[--resume] [--timeout S] [--blender PATH] [detect options]")


# -- the task: it runs on the workers, sent by value (this is the client's __main__), so it
# uses only the standard library and distributed, nothing of FaceKeep ----------------------

POLL_SECONDS = 0.5
STDERR_TAIL = 64 << 10  # the part of Blender's stderr kept for the error message


def _die_with_parent():
    """preexec_fn: the Blender process gets SIGKILL when the worker process that started it dies."""
    import ctypes
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def run_task(spec):
    """On a worker: run Blender for one input; returns its report with where and when it ran.
    The Blender process dies with the worker process (PR_SET_PDEATHSIG) and is killed on the
    per-file timeout or when the client stops the run (a Dask Event polled here). Raises
    RuntimeError when Blender fails without a report of this run (the client's retry runs it
    again, elsewhere when Dask chooses). The report is read as plain JSON (run_id and status
    only) and returned as such: the workers have no FaceKeep, so the spec (core.formats.TaskSpec)
    and the report are read by their field names; the client reads the report as a
    core.formats.Report."""
    started = time.time()
    worker = stop = None
    try:
        from distributed import Event, Queue, get_worker
        worker = get_worker().address
        stop = Event(spec["stop_event"])
        # the client's hang clock starts now, not when the scheduler handed the task over:
        # a worker holds more tasks than it runs at once, and they wait there
        Queue(spec["started_queue"]).put(spec["key"])
    except Exception:  # outside a worker (tests): no stop event
        pass
    # Blender's stderr goes to a file, not a pipe: a file that warns about every missing
    # texture writes far more than a pipe holds, and a pipe read only after the exit blocks it
    import tempfile
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(spec["argv"], stdout=subprocess.DEVNULL, stderr=err,
                                preexec_fn=_die_with_parent, start_new_session=True)
        reason = None
        try:
            while True:
                try:
                    proc.wait(timeout=POLL_SECONDS)
                    break
                except subprocess.TimeoutExpired:
                    pass
                if time.time() - started > spec["timeout"]:
                    reason = f"timed out after {spec['timeout']:g} s"
                elif stop is not None and stop.is_set():
                    reason = "stopped"
                if reason:
                    break
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        size = err.seek(0, os.SEEK_END)
        err.seek(max(0, size - STDERR_TAIL))
        stderr = err.read().decode("utf-8", errors="replace")
    rep = None
    try:
        with open(spec["report"], encoding="utf-8") as f:
            rep = json.load(f)
        if not isinstance(rep, dict) or rep.get("run_id") != spec["run_id"] or "status" not in rep:
            rep = None
    except (OSError, ValueError):
        rep = None
    ended = time.time()
    if rep is None or reason:
        last = [ln for ln in stderr.splitlines() if ln.startswith("facekeep") or "rror" in ln][-1:]
        why = reason or (f"Blender exited ({proc.returncode})" + (f": {last[0]}" if last else ""))
        raise RuntimeError(f"{os.path.basename(spec['input'])}: {why}")
    rep["worker"] = worker
    rep["waited_seconds"] = round(max(0.0, started - spec["submitted"]), 3)
    rep["task_seconds"] = round(ended - started, 3)
    return rep



# -- the client ----------------------------------------------------------------------------

def parse(argv):
    from facekeep.core import batch
    from facekeep.core.cluster import CLIENT_OPTIONS
    p = argparse.ArgumentParser(prog="facekeep-cluster", add_help=False)
    p.add_argument("command", nargs="?")
    for name, spec in CLIENT_OPTIONS:
        p.add_argument(name, **spec)
    p.add_argument("-h", "--help", action="store_true")
    own, rest = p.parse_known_args(argv)
    if own.help:
        print(__doc__.strip())
        raise SystemExit(0)
    if own.command != "detect":
        raise batch.UsageError("facekeep-cluster: the command is detect")
    if own.timeout <= 0:
        raise batch.UsageError("--timeout must be > 0")
    args = batch.parse(["detect"] + rest)  # the local batch's options, validated the same way
    if args.join or args.name or args.jobs != 1:
        raise batch.UsageError("--join, --name and --jobs are the local batch's; the cluster has workers")
    return own, args, rest


def main(argv):
    from facekeep.core import batch
    from facekeep.core.errors import FaceKeepError
    try:
        own, args, rest = parse(argv)
    except batch.UsageError as exc:
        print(exc, file=sys.stderr)
        print(USAGE, file=sys.stderr)
        return 2
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        import distributed  # noqa: F401
    except ImportError:
        print("facekeep: Dask's distributed is missing (Debian: apt-get install python3-distributed)",
              file=sys.stderr)
        return 1
    try:
        return run(own, args, rest)
    except FaceKeepError as exc:
        print(f"facekeep: {exc}", file=sys.stderr)
        return 1


def log(msg):
    print(msg, file=sys.stderr, flush=True)


_stopped_by = {"signal": None}


def _sigterm(signum, frame):
    _stopped_by["signal"] = "SIGTERM"
    raise KeyboardInterrupt


def hang_limit(timeout):
    """Seconds after a task started on a worker past which the client calls the worker hung:
    the task kills its Blender at `timeout` and answers within a poll, so only a stopped or
    hung worker process is still silent this long after."""
    return timeout + 10 + 0.05 * timeout


def run(own, args, rest):
    import distributed
    signal.signal(signal.SIGTERM, _sigterm)  # stopped like Ctrl-C: cancel, keep what is whole
    from facekeep.core import batch, cluster, files

    t0 = time.time()
    run_id = files.new_token()
    inputs, out, summary_path = batch.open_output(args, run_id)
    settings = batch.settings_from(args)
    out.lock(name="cluster-lock")  # no second cluster run into this folder
    out.lock(shared=True)          # no local run either, while ours runs
    out.open_run()                 # its tasks write while it is open (closed before the summary)
    try:
        return _run(own, args, rest, t0, run_id, inputs, settings, out, summary_path, distributed, batch, cluster)
    finally:
        out.close_run()
        out.remove_temps()
        out.unlock()


class _SchedulerLost(Exception):
    pass


def _processing(client):
    """{task key: worker address} of the tasks the scheduler has running; _SchedulerLost when
    it cannot be asked."""
    if client.status != "running":  # reconnecting: the scheduler's tasks are gone even if it comes back
        raise _SchedulerLost(f"the connection is {client.status}")
    try:
        proc = client.processing()
    except Exception as exc:  # (CommClosedError, OSError, TimeoutError: all mean the scheduler is gone)
        raise _SchedulerLost(str(exc) or type(exc).__name__) from None
    return {k: w for w, keys in proc.items() for k in keys}


def _watch(client, futures, timeout, on_result, on_error, distributed, started_queue=None):
    """Wait for every future; on_result(fut, report) / on_error(fut, message) for each as it
    ends. A task running longer than hang_limit(timeout) since it said it started (on
    `started_queue`) is given up (its worker is stopped or hung: the task would have ended
    itself), and a lost scheduler ends the wait with every unfinished input reported as such."""
    pending = set(futures)
    started = {}  # key -> (time it started, worker)
    limit = hang_limit(timeout)
    while pending:
        try:
            done, _ = distributed.wait(list(pending), timeout=2 * POLL_SECONDS, return_when="FIRST_COMPLETED")
        except Exception:  # the wait's own timeout (its class differs between versions): nothing ended
            done = set()
        lost = None
        for fut in done:
            pending.discard(fut)
            if fut.status == "cancelled":  # not by us: the scheduler dropped it (lost, restarted)
                lost = lost or "the scheduler dropped the task"
                on_error(fut, None)
                continue
            try:
                on_result(fut, fut.result())
            except Exception as exc:  # crashed twice, timed out, or its workers kept dying
                message = str(exc) or type(exc).__name__
                if type(exc).__name__ == "KilledWorker":
                    message = f"the workers running it died ({message})"
                on_error(fut, f"failed twice: {message}")
        if not pending:
            break
        try:
            running = _processing(client)
        except _SchedulerLost as exc:
            lost = str(exc)
        if lost is not None:
            return lost
        now = time.time()
        try:
            news = started_queue.get(batch=True) if started_queue is not None else []
        except Exception:  # (the scheduler gone: said on the next round)
            news = []
        for key in [k for k in started if k not in running]:
            del started[key]  # ended, or back in the queue for its retry
        for key in news:  # (after: `running` may predate a start just said) a retry's clock starts again
            started[key] = (now, running.get(key, "?"))
        for fut in [f for f in pending if f.key in started and now - started[f.key][0] > limit]:
            pending.discard(fut)
            client.cancel([fut])
            on_error(fut, f"the worker {started[fut.key][1]} gave no answer {limit:.0f} s after it started this "
                          f"input (the task's own timeout is {timeout:g} s): the worker process is stopped or hung")
    return None


def _run(own, args, rest, t0, run_id, inputs, settings, out, summary_path, distributed, batch, cluster):
    from facekeep.core.formats import Report
    items = batch.plan(inputs, list(args.inputs), out, args.export, levels=batch.level_files(args))
    results, failed = {}, {}  # input -> report of this run / input -> why it has none
    for item in items:
        if item.conflict:
            results[item.input] = cluster.write_error_report(out, item, f"refused: {item.conflict}")
            log(f"[facekeep] error   {os.path.basename(item.input)}: {results[item.input].message}")
    todo = [i for i in items if not i.conflict]
    if own.resume:
        options = batch.output_options(args, settings)
        skipped = [i for i in todo if cluster.is_done(i, options)]
        for i in skipped:
            rep = batch.read_report(i.report)
            results[i.input] = dataclasses.replace(rep, skipped=True)
        todo = [i for i in todo if i not in skipped]
        log(f"[facekeep] --resume: {len(skipped)} input(s) already done, {len(todo)} to do")

    os.environ["PYTHONPATH"] = os.pathsep.join([HERE] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
    local = None
    if own.scheduler:
        client = distributed.Client(own.scheduler, timeout=30)
        where = own.scheduler
    else:
        slots = batch.worker_slots(os.cpu_count() or 1, max(len(todo), 1))
        local = distributed.LocalCluster(n_workers=slots, threads_per_worker=1, processes=True,
                                         resources={"blender": 1}, dashboard_address=":0", silence_logs=40)
        client = distributed.Client(local)
        where = "a LocalCluster on this machine"
    interrupted = False
    workers = 0
    lost = None
    try:
        info = client.scheduler_info()
        workers = len(info.get("workers", {}))
        log(f"[facekeep] scheduler: {where} ({workers} worker(s) now), run {run_id}")
        try:
            link = client.dashboard_link
            import bokeh  # noqa: F401 (the dashboard needs it)
            log(f"[facekeep] dashboard: {link}")
        except Exception:
            log("[facekeep] dashboard: not available (Debian: apt-get install python3-bokeh)")
        stop = distributed.Event(f"facekeep-stop-{run_id}", client=client)
        command = cluster.blender_command(own.blender, os.path.join(HERE, "cli.py"))
        raw_inputs = {a for a in rest if not a.startswith("-") and os.path.abspath(a) in args.inputs}
        forward = cluster.forwarded_options([a for a in rest if a not in raw_inputs])
        futures = {}
        for item in todo:
            task = cluster.Task(item.input, item.name, out.path, run_id, command, own.timeout, stop.name, time.time(),
                                forward)
            fut = client.submit(run_task, cluster.task_spec(task), resources={"blender": 1}, retries=1, pure=False,
                                key=cluster.task_key(item.name, run_id))
            futures[fut] = item
        tty = cluster.stderr_is_tty()
        cr = "\r" if tty else ""  # a terminal gets one progress bar line, redrawn
        progress = {"done": 0}

        def count():
            progress["done"] += 1
            line = "[facekeep] " + cluster.progress_line(progress["done"], len(todo), time.time() - t0, tty)
            if tty:
                print("\r" + line, end="", file=sys.stderr, flush=True)
            else:
                log(line)

        def on_result(fut, raw):
            item = futures[fut]
            rep = results[item.input] = Report.from_dict(raw)  # (the task returns plain JSON: see run_task)
            log(f"{cr}[facekeep] {rep.status:<7} {os.path.basename(item.input)} on {rep.worker} "
                f"({rep.task_seconds or 0:.1f} s, waited {rep.waited_seconds or 0:.1f} s)")
            count()

        def on_error(fut, message):
            item = futures[fut]
            if message is None:
                return  # the scheduler was lost: said once for all of them below
            failed[item.input] = message
            log(f"{cr}[facekeep] error   {os.path.basename(item.input)}: {message}")
            count()

        try:
            lost = _watch(client, futures, own.timeout, on_result, on_error, distributed,
                          distributed.Queue(cluster.started_queue(run_id), client=client))
            if lost is not None:
                log(f"[facekeep] the scheduler {where} was lost ({lost}): "
                    f"{sum(1 for i in todo if i.input not in results and i.input not in failed)} input(s) unfinished")
        except KeyboardInterrupt:
            interrupted = True
            _stopped_by["signal"] = _stopped_by["signal"] or "SIGINT"
            log(f"[facekeep] {_stopped_by['signal']}: cancelling the remaining tasks")
            if lost is None:
                with contextlib.suppress(Exception):
                    stop.set()
                    client.cancel(list(futures))
                time.sleep(2 * POLL_SECONDS + 1)  # the running tasks kill their Blender
    finally:
        _close(client, local)
    # from here on no task of this run puts a file in place (a Blender still running on a lost
    # or hung worker is refused at its commit), so the statuses below stay true to the folder
    out.close_run()
    entries = []
    for item in items:
        rep = results.get(item.input)
        on_disk = batch.read_report(item.report, run_id) if not item.conflict else None
        if on_disk is not None and (rep is None or rep.status != on_disk.status):
            rep = on_disk if rep is None else dataclasses.replace(
                on_disk, worker=rep.worker, waited_seconds=rep.waited_seconds, task_seconds=rep.task_seconds)
        if rep is None:
            if item.input in failed:
                rep = cluster.write_error_report(out, item, failed[item.input])
            elif lost is not None:
                rep = cluster.write_error_report(out, item, f"not finished: the scheduler was lost ({lost})")
            elif interrupted:
                rep = Report(status="interrupted", message="not processed: the run was stopped")
            else:
                rep = batch.error_report(item, "no report was written by this run", run_id)
        entries.append(cluster.entry(item, rep))
    summary = cluster.summary(run_id, inputs, entries, time.time() - t0, interrupted, settings.to_dict(),
                              own.scheduler or "local", workers, signal_name=_stopped_by["signal"] if interrupted
                              else None, scheduler_lost=lost)
    out.write_json(summary_path, summary.to_dict())
    log(batch.summary_line(summary, summary_path))
    return summary.exit_status


def _close(client, local):
    """Close the client and the LocalCluster without waiting on a stopped worker for ever: a
    worker process still there after the close is killed."""
    pids = _local_worker_pids(local) if local is not None else []
    with contextlib.suppress(Exception):
        client.close(timeout=10)
    if local is not None:
        with contextlib.suppress(Exception):
            local.close(timeout=10)
        for pid in pids:
            with contextlib.suppress(OSError, ValueError, IndexError):
                with open(f"/proc/{pid}/stat") as f:  # still ours (a child of this process)?
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == os.getpid():
                        os.kill(pid, signal.SIGKILL)


def _local_worker_pids(local):
    """Pids of a LocalCluster's worker processes (Nanny -> WorkerProcess -> process)."""
    pids = []
    for w in list(getattr(local, "workers", {}).values()):
        pid = getattr(getattr(getattr(w, "process", None), "process", None), "pid", None)
        if pid:
            pids.append(pid)
    return pids


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
