"""The ``debrisflow`` command: ``run``, ``demo``, and the core's ``verify`` and ``bench``.

- ``debrisflow run SCENE.toml [--out DIR] [--node-spacing M] [--end-time S]`` runs a scene file and writes its
  outputs (``hazard.nc``, GeoTIFFs, ``summary.json``, ``quicklook.png``, ...) into ``DIR`` (relative to the working
  directory; default: the scene's ``[output] dir``, relative to the scene file); the two options override the
  scene's ``[run]`` keys of those names;
- ``debrisflow run SCENE.toml --convergence [--levels 2|3]`` runs it at the node spacings ``s``, ``s √2`` (and
  ``s · 2``) on Dask and compares them (:mod:`hazard.studies.convergence`);
- ``debrisflow demo [--out DIR]`` runs the Kot scene shipped in ``hazard/data/kot`` (default ``debrisflow-out``);
- ``debrisflow --version``;
- ``debrisflow verify ...`` and ``debrisflow bench ...`` are the core's (``python -m debrisflow.cli``);
- ``debrisflow ensemble ...`` when :mod:`hazard.studies.ensemble` is installed: that module's ``add_parser(subparsers)``
  registers it and its ``main(args) -> int`` runs it; ``debrisflow zones ...`` (:mod:`hazard.studies.zones`) and
  ``debrisflow fit ...`` (:mod:`hazard.studies.backanalysis`, back-analysis of an observed event) the same way;
- ``debrisflow qgis-install [--profile DIR]`` puts the QGIS plugin into a QGIS profile (:mod:`hazard.qgis.install`).

Exit codes: 0 done, 2 bad input (the message names the file, the field and the fix), 1 solver failure (what
failed, where and when in simulated time).

``debrisflow --help`` and ``debrisflow run --help`` import neither the core nor the GIS stack (numba, xarray, Dask
take seconds to import on a cold start): the optional subcommands are listed by name and help, and a plugin's
module is imported only when its subcommand is asked for.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import logging
import sys
import textwrap
import time
from pathlib import Path

from .common.options import OVERWRITE_HELP

#: Subcommands that belong to the core; their arguments go to ``debrisflow.cli`` unchanged.
CORE_SUBCOMMANDS = ("verify", "bench")
#: Optional subcommands: module name -> subcommand. The module provides ``add_parser(subparsers)`` and
#: ``main(args) -> int``; it is registered when it can be imported.
PLUGIN_SUBCOMMANDS = {"hazard.studies.ensemble": "ensemble", "hazard.studies.zones": "zones",
                      "hazard.studies.backanalysis": "fit", "hazard.studies.optimise": "optimise",
                      "hazard.qgis.install": "qgis-install"}
#: The one-line help ``debrisflow --help`` shows for a plugin subcommand without importing its module (a test
#: checks it against the module's own).
PLUGIN_HELP = {"ensemble": "rank placements of screens and dams (and pairs ...) over many runs on Dask",
               "zones": "intensity classes and hazard zones of a run's (or an ensemble's) maps",
               "fit": "fit scene keys (friction angle, turbulence, Ru ...) to an observed event's footprint on Dask",
               "optimise": "search screen stations and lengths under a budget: coarse screening, fine confirmation, "
                           "Pareto front",
               "qgis-install": "install the QGIS plugin (a Processing provider for every command) into a QGIS "
                               "profile"}

#: The scene keys the command line can override: option -> (section, key). Checked as the scene file's keys.
SCENE_OVERRIDES = {"node_spacing": ("run", "node_spacing"), "end_time": ("run", "end_time")}

OUTPUT_RULE = ("--out DIR is taken relative to the working directory; without --out the outputs go to the "
               "scene's [output] dir, which, like every path in a scene file, is relative to the scene file's "
               "folder. summary.json records the absolute folder the files were written to (output_dir).")

EXIT_CODES = ("exit codes: 0 done, 2 bad input (the message names the file, the field and the fix; nothing runs), "
              "1 solver failure (or a run of a study failed), 130 interrupted (Ctrl-C or SIGTERM; the output "
              "folder is left as it was)")

#: Examples for each plugin subcommand's --help (its own parser is the module's).
PLUGIN_EXAMPLES = {
    "ensemble": """\
examples:
  debrisflow ensemble kot/scene.toml --stations 1000,1100,1200,1300 --screen-length 20 --screen-width 90 \\
      --max-screens 2 --out kot-ensemble       four stations and every pair
  debrisflow ensemble kot/scene.toml --dams kot/features.gpkg:dam --max-measures 2 --max-screens 1
                                               the Kot dam against its screens, and with each
  debrisflow ensemble kot/scene.toml --members 8 --param friction_angle=normal:30:2 \\
      --param pore_pressure_ratio=uniform:0.6:1.0 --out kot-uncertain
                                               the scene's screens under uncertain friction and Ru
""",
    "optimise": """\
examples:
  debrisflow optimise kot/scene.toml --stations 950:1400 --lengths 10:40 --max-screens 2 --budget 40 \\
      --screen-width 90 --coarse-runs 16 --confirm 4 --out kot-optimise
                                               up to two screens, at most 40 m of screen in all
  debrisflow optimise kot/scene.toml --stations 950:1400 --budget 30 --objective runout
                                               the shortest runout for 30 m of screen
""",
    "fit": """\
examples:
  debrisflow fit kot/scene.toml --observed event.gpkg:affected --param friction_angle=20:36 --runs 16
                                               the friction angle that best reproduces a mapped event
  debrisflow fit kot/scene.toml --observed event.gpkg:affected --runout 1400 \\
      --param friction_angle=20:36 --param turbulence=200:2000 --runs 32 --node-spacing 8
                                               two keys, with the observed runout, on coarser nodes
""",
}

EXAMPLES = """\
examples:
  debrisflow demo                              the Kot scene shipped with the package, outputs in ./debrisflow-out
  debrisflow run scene.toml                    outputs in the scene's [output] dir
  debrisflow run scene.toml --out runs/coarse --node-spacing 8 --end-time 60
                                               a quick look: coarser nodes, 60 s simulated
  debrisflow run scene.toml --convergence --out study
                                               the scene at its spacing s, s*sqrt2 and s*2, compared
  debrisflow ensemble scene.toml --max-screens 2 --out placements
  debrisflow ensemble hazard/data/kot/scene.toml --dams hazard/data/kot/features.gpkg:dam --max-measures 2 --max-screens 1
                                               the Kot dam against its screens, and with each
  debrisflow zones debrisflow-out --return-period 100
                                               intensity classes and hazard levels of a run's maps
  debrisflow fit hazard/data/kot/scene.toml --observed event.gpkg:affected --param friction_angle=22:36 --runs 16
                                               the friction angle that best reproduces an observed event
  debrisflow verify --quick                    the core's verification cases, smallest resolutions
  debrisflow qgis-install                      the QGIS plugin: every command in the Processing toolbox

""" + "\n" + EXIT_CODES + "\n"


def _paragraph(text: str) -> str:
    return textwrap.fill(text, width=100)


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the epilog's lines; appends ``(default: X)`` to an option's help unless it has no default (None,
    False) or says its default itself."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (not action.option_strings or action.default in (None, False, argparse.SUPPRESS)
                or "default" in text):
            return text
        return text + " (default: %(default)s)"


class _VersionAction(argparse.Action):
    """``--version``: prints ``debrisflow X.Y.Z`` and exits, without importing the core."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"debrisflow {version()}")
        parser.exit()


def version() -> str:
    """The installed distribution's version (its package metadata); ``debrisflow.__version__`` when the package
    runs from a source tree without being installed."""
    from importlib import metadata

    try:
        return metadata.version("debrisflow")
    except metadata.PackageNotFoundError:
        import debrisflow

        return debrisflow.__version__


def _plugins(argv=()) -> dict:
    """Plugin subcommand -> its module when ``argv`` asks for that subcommand, else None (listed by its help
    only; importing a plugin costs seconds). Plugins whose module is not there are left out."""
    wanted = next((a for a in argv if not a.startswith("-")), None)
    found = {}
    for module, command in PLUGIN_SUBCOMMANDS.items():
        if importlib.util.find_spec(module) is None:
            continue
        # a broken plugin should fail loudly, not vanish
        found[command] = importlib.import_module(module) if command == wanted else None
    return found


def _number(text: str) -> float:
    """A number for an override option; its range is checked with the scene's keys (exit 2, with the fix)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--node-spacing", type=_number, default=None, metavar="M",
                   help="spacing of the release's node lattice, m, > 0; overrides the scene's [run] node_spacing "
                   "(default: the scene's, else the DTM cell size)")
    p.add_argument("--end-time", type=_number, default=None, metavar="S",
                   help="simulated time at which the run ends, s, > 0; overrides the scene's [run] end_time "
                   "(default: the scene's, else 300)")
    p.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    p.add_argument("--memory-limit", default=None, metavar="SIZE", help="refuse a scene whose memory estimate "
                   "exceeds SIZE (e.g. 8G; 'none': no check; default: the memory available now)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def build_parser(plugins: dict | None = None) -> argparse.ArgumentParser:
    """The ``debrisflow`` parser. ``plugins``: subcommand -> module (registered by its ``add_parser``) or None
    (listed with :data:`PLUGIN_HELP` only)."""
    p = argparse.ArgumentParser(prog="debrisflow", description="Debris-flow hazard maps: depth-integrated SPH on "
                                "real terrain (run a scene, the demo, the verification and the benchmark)",
                                epilog=EXAMPLES, formatter_class=_HelpFormatter)
    p.add_argument("--version", action=_VersionAction, help="print the version and exit")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene file and write its hazard maps", formatter_class=_HelpFormatter,
                       description="Check a scene file against its DTM, run it and write its hazard maps.",
                       epilog=_paragraph(f"output folder: {OUTPUT_RULE}") + "\n\n" + EXAMPLES)
    r.add_argument("scene", help="scene file (TOML); every key in docs/scenes.md")
    r.add_argument("--out", default=None, metavar="DIR", help="output folder, relative to the working directory "
                   "(default: the scene's [output] dir, relative to the scene file); a new or empty folder, or one "
                   "holding this program's earlier outputs")
    _add_run_options(r)
    c = r.add_argument_group("convergence study (--convergence)")
    c.add_argument("--convergence", action="store_true", help="run the scene at the node spacings s, s*sqrt2 (and "
                   "s*2) on Dask, s the scene's (or --node-spacing), and write each level's outputs, the difference "
                   "maps and an error estimate (convergence.nc, convergence.json) into DIR (default: the scene's "
                   "[output] dir with '-convergence' appended); prints the results and their change next to the "
                   "cost of each level (docs/convergence.md)")
    c.add_argument("--levels", type=int, choices=(2, 3), default=None, help="spacings in the study: 2 (s, s*sqrt2) "
                   "or 3 (also s*2) (default: 3)")
    c.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a running Dask scheduler to run the "
                   "levels on (default: a LocalCluster on this machine)")
    c.add_argument("--workers", type=int, default=None, metavar="N", help="LocalCluster workers (default: the "
                   "cores, at most one per level)")
    c.add_argument("--threads", action="store_true", help="LocalCluster workers as threads, not processes (the "
                   "CPU times then count every level running at the same time)")
    c.add_argument("--no-resume", action="store_true", help="run every level again, even those already in DIR "
                   "for the same scene and spacing")
    d = sub.add_parser("demo", help="run the Kot debris-flow demo (hazard/data/kot) and write its outputs",
                       formatter_class=_HelpFormatter, epilog=_paragraph(
                           "output folder: --out DIR is taken relative to the working directory. summary.json "
                           "records the absolute folder the files were written to (output_dir)."))
    d.add_argument("--copy-scene", default=None, metavar="DIR", help="copy the demo's scene files (DTM, layers, "
                   "scene files, credits) into DIR, a new or empty folder, to edit and run as your own; runs "
                   "nothing")
    d.add_argument("--out", default="debrisflow-out", metavar="DIR",
                   help="output folder, relative to the working directory")
    _add_run_options(d)
    for name, text in (("verify", "the core's verification cases (debrisflow.cli verify --help)"),
                       ("bench", "the core's throughput benchmark (debrisflow.cli bench --help)")):
        c = sub.add_parser(name, help=text, add_help=False)
        c.add_argument("rest", nargs=argparse.REMAINDER)
    for command, module in (plugins or {}).items():
        if module is not None:
            q = module.add_parser(sub)
            if isinstance(q, argparse.ArgumentParser):  # defaults, examples and exit codes in its --help too
                q.formatter_class = _HelpFormatter
                q.epilog = "\n\n".join(x for x in (q.epilog, PLUGIN_EXAMPLES.get(command, "").rstrip(),
                                                    EXIT_CODES) if x)
        else:
            sub.add_parser(command, help=PLUGIN_HELP.get(command, ""), add_help=False)
    return p


def scene_overrides(args) -> dict:
    """The scene keys set on the command line, as :meth:`hazard.Scene.replace` takes them (``run_end_time=``),
    each checked as the scene file's key (a :class:`~hazard.common.errors.HazardInputError` naming the option); with
    ``--out`` also the output folder (absolute), so that the summary's scene content names the real one."""
    from .scene.checks import check_key

    out = {}
    for dest, (section, key) in SCENE_OVERRIDES.items():
        value = getattr(args, dest, None)
        if value is not None:
            check_key(section, key, value, source="command line", field="--" + dest.replace("_", "-"))
            out[f"{section}_{key}"] = value
    if getattr(args, "out", None) is not None:
        out["output_dir"] = str(Path(args.out).resolve())
    return out


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in CORE_SUBCOMMANDS:
        from debrisflow.cli import main as core_main

        return core_main(argv)
    plugins = _plugins(argv)
    args = build_parser(plugins).parse_args(argv)
    import debrisflow

    from .common.interrupts import EXIT_CODE, handled, interruption

    try:
        with handled():
            if args.command == "run" and args.convergence:
                return _convergence(args)
            if args.command == "run":
                _no_study_options(args)
                return _run(Path(args.scene), args.out, progress=not args.quiet, overrides=scene_overrides(args),
                            overwrite=args.overwrite, memory_limit=args.memory_limit)
            if args.command == "demo" and args.copy_scene is not None:
                from .scene.demo import copy_scene

                target = copy_scene(args.copy_scene)
                print(f"copied the Kot scene into {target}: run it with `debrisflow run {target / 'scene.toml'}`")
                return 0
            if args.command == "demo":
                from .scene.demo import scene_path

                return _run(scene_path(), args.out, progress=not args.quiet, label="demo",
                            overrides=scene_overrides(args), overwrite=args.overwrite,
                            memory_limit=args.memory_limit)
            if args.command in plugins:
                return int(plugins[args.command].main(args))
            raise AssertionError(args.command)
    except debrisflow.InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except debrisflow.SolverError as e:
        print(f"solver failure: {e}", file=sys.stderr)
        return 1
    except BaseException as e:
        stop = interruption(e)
        if stop is None:
            raise
        print(f"\n{_interrupted_line(args, stop)}", file=sys.stderr, flush=True)
        return EXIT_CODE


def _interrupted_line(args, stop) -> str:
    """The one line printed when a command is interrupted."""
    where = getattr(args, "out", None)
    if getattr(stop, "committed", False):
        return f"interrupted ({stop.signal_name}) just after the outputs were written; they are complete"
    if args.command == "run" and getattr(args, "convergence", False):
        return (f"interrupted ({stop.signal_name}): the levels that had finished are kept in their folders; run the "
                "same command again to resume the rest")
    if args.command == "fit":
        kept = f"; {where} holds what it held before" if where else ""
        return f"interrupted ({stop.signal_name}): the fit stopped and nothing was written{kept}"
    if args.command in ("run", "demo"):
        kept = f"; {where} holds what it held before" if where else ""
        return f"interrupted ({stop.signal_name}): the run stopped and nothing was written{kept}"
    return (f"interrupted ({stop.signal_name}): finished scenarios are kept in {where}; run the same command "
            "again to resume the rest")


#: The options that only a convergence study takes: dest -> option.
STUDY_OPTIONS = {"levels": "--levels", "scheduler": "--scheduler", "workers": "--workers", "threads": "--threads",
                 "no_resume": "--no-resume"}


def _no_study_options(args) -> None:
    """Refuse the study's options on a plain run (they would be silently ignored)."""
    from .common.errors import HazardInputError

    for dest, option in STUDY_OPTIONS.items():
        if getattr(args, dest, None) not in (None, False):
            raise HazardInputError("command line", option, "is an option of a convergence study",
                                   "add --convergence, or leave it out")


def _convergence(args) -> int:
    """``debrisflow run SCENE --convergence``: the scene at two or three node spacings (hazard.studies.convergence)."""
    from .pipeline.resources import parse_size
    from .scene.scene import Scene
    from .studies.convergence import main as study

    scene_file = Path(args.scene)
    scene = Scene.from_toml(scene_file)
    overrides = scene_overrides(args)
    if overrides:
        scene = scene.replace(**overrides)
    out_dir = Path(args.out) if args.out is not None else Path(str(scene.output.dir) + "-convergence")
    levels = args.levels or 3
    print(f"convergence: {scene.title or scene_file}, {levels} node spacings -> {out_dir}", flush=True)
    return study(scene, out_dir, levels=levels, scheduler=args.scheduler, n_workers=args.workers,
                 processes=not args.threads, memory_limit=parse_size(args.memory_limit)
                 if args.memory_limit is not None else None, resume=not args.no_resume, overwrite=args.overwrite,
                 progress=not args.quiet)


class _CurrentStdout(logging.StreamHandler):
    """A log handler writing to whatever ``sys.stdout`` is when a record comes, not the stream it was made with:
    ``main`` may run several times in one process (a notebook, a test) with stdout redirected in between."""

    @property
    def stream(self):
        return sys.stdout

    @stream.setter
    def stream(self, value):
        pass


def _named_as_given(exc, scene_file, out, overrides: dict):
    """``exc`` naming what the user gave: the scene file's ``[output] dir`` when there was no ``--out``, the
    ``--node-spacing`` option when it replaced the scene's ``[run] node_spacing``."""
    from .common.errors import HazardInputError

    if exc.field == "--out" and out is None and type(exc) is HazardInputError:
        return HazardInputError(scene_file, "[output] dir", exc.problem, exc.fix.replace(
            "give a new or empty folder", "give [output] dir (or --out DIR) a new or empty folder"))
    if exc.field == "[run] node_spacing" and "run_node_spacing" in overrides and type(exc) is HazardInputError:
        return HazardInputError("command line", "--node-spacing", exc.problem,
                                "give a coarser --node-spacing (memory falls with its square), or raise the limit "
                                "with --memory-limit (e.g. --memory-limit 64G, or none)")
    return exc


def _run(scene_file: Path, out, *, progress: bool, label: str = "run", overrides: dict | None = None,
         overwrite: bool = False, memory_limit: str | None = None) -> int:
    import logging

    from .common.errors import HazardInputError
    from .pipeline.outputs import format_table
    from .pipeline.run import run_scene
    from .scene.scene import Scene

    # the "reprojecting ... to the DTM's CRS" lines and other notes of the GIS layer
    handler = _CurrentStdout()
    handler.setFormatter(logging.Formatter("  %(message)s"))
    log = logging.getLogger("hazard")
    if not log.handlers:
        log.addHandler(handler)
    log.setLevel(logging.INFO)
    t0 = time.perf_counter()
    from .pipeline.resources import parse_size

    limit = parse_size(memory_limit) if memory_limit is not None else None
    scene = Scene.from_toml(scene_file)
    if overrides:
        scene = scene.replace(**overrides)
    out_dir = Path(out) if out is not None else Path(scene.output.dir)
    print(f"{label}: {scene.title or scene_file} -> {out_dir}", flush=True)
    try:
        result = run_scene(scene, out_dir=out_dir, progress=progress, overwrite=overwrite, memory_limit=limit)
    except HazardInputError as exc:
        raise _named_as_given(exc, scene_file, out, overrides or {}) from None
    print(format_table(result.summary))
    for note in result.summary.get("notes", []):
        print(f"  note: {note}")
    if "zones" in result.summary:
        from .scene.intensity import format_areas

        print(format_areas(result.summary["zones"]))
    print(f"outputs written to {out_dir.resolve()} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
