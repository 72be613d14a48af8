"""FaceKeep's command line, run inside Blender:

    blender --background --factory-startup --disable-autoexec --python addon/cli.py -- detect INPUT... --output-dir DIR [options]
    blender --background --factory-startup --disable-autoexec --python addon/cli.py -- evaluate SAMPLE... --output-dir DIR

`detect` writes DIR/NAME.blend, DIR/NAME.report.json, the requested exports and
DIR/summary.json; exit status 0 when every input was processed, 1 when some
failed, the run was stopped or could not start, 2 for a usage error. `evaluate`
writes DIR/report.json and DIR/report.html. Run with -- --help for every option.

Blender ignores exceptions of --python scripts (it exits 0 after printing them),
so every failure is caught here and turned into a one-line message and status 1.
"""
import os
import sys
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

USAGE = ("usage: blender --background --factory-startup --disable-autoexec --python addon/cli.py -- "
         "{detect INPUT... | evaluate SAMPLE...} --output-dir DIR [options] (-- --help for all)")


def main(argv):
    from facekeep.core import batch
    from facekeep.core.errors import FaceKeepError
    batch.note_startup()
    try:
        args = batch.parse(argv)
    except batch.UsageError as exc:
        print(exc, file=sys.stderr)
        print(USAGE, file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    try:
        if args.command == "worker":
            from facekeep.blender.batch import run_worker
            return run_worker(args.job)
        if args.command == "detect":
            import bpy
            from facekeep.blender.batch import run_items
            return batch.coordinate(args, bpy.app.binary_path, os.path.abspath(__file__), inline=run_items)
        from facekeep.blender.evaluate import run_evaluate
        return run_evaluate(args)
    except FaceKeepError as exc:
        print(f"facekeep: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("facekeep: interrupted", file=sys.stderr)
        return 1
    except Exception as exc:  # a defect: one line for the user, the traceback on request
        if os.environ.get("FACEKEEP_DEBUG"):
            traceback.print_exc()
        print(f"facekeep: internal error: {type(exc).__name__}: {exc} (FACEKEEP_DEBUG=1 shows the traceback)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    sys.exit(main(argv))  # Blender exits with a --python script's SystemExit code
