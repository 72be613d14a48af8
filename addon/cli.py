"""FaceKeep's command line, run inside Blender:

    blender --background --factory-startup --python addon/cli.py -- detect INPUT... --output-dir DIR [options]
    blender --background --factory-startup --python addon/cli.py -- evaluate SAMPLE... --output-dir DIR

`detect` writes DIR/NAME.blend, DIR/NAME.report.json, the requested exports and
DIR/summary.json; exit status 0 when every input was processed, 1 when some
failed, 2 for a usage error. `evaluate` writes DIR/report.json and DIR/report.html.
Run with -- --help for every option.
"""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def main(argv):
    from facekeep.core import batch
    try:
        args = batch.parse(argv)
    except batch.UsageError as exc:
        print(exc, file=sys.stderr)
        print("usage: blender --background --factory-startup --python addon/cli.py -- "
              "{detect INPUT... | evaluate SAMPLE...} --output-dir DIR [options] (-- --help for all)", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    if args.command == "detect":
        if args.worker:
            from facekeep.blender.batch import run_worker
            return run_worker(args)
        import bpy
        return batch.coordinate(args, bpy.app.binary_path, os.path.abspath(__file__))
    from facekeep.blender.evaluate import run_evaluate
    return run_evaluate(args)


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    sys.exit(main(argv))
