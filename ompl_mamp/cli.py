"""The `ompl-mamp` command. Each subcommand lives in ompl_mamp/commands/<name>.py and
exposes ``register(subparsers)``, which adds its parser and sets ``func(args) -> int``.

Global options: ``--version``, ``-v`` / ``--log-level`` (logging to stderr). Whatever goes
wrong ends in plain lines on stderr, never a traceback: bad input (UserError) one line per
problem and exit 2; a run stopped by its budget outside a planner (loading, checking) or out
of memory one line and exit 1; Ctrl-C exit 130.
"""

from __future__ import annotations

import time


def _process_start() -> float:
    """time.monotonic() of this process's start (Linux /proc; else now): deadlines then count
    the interpreter's start and the imports too."""
    import os

    try:
        with open("/proc/self/stat") as f:
            ticks = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        age = uptime - ticks / os.sysconf("SC_CLK_TCK")
        return time.monotonic() - max(0.0, min(age, 60.0))
    except (OSError, ValueError, IndexError):
        return time.monotonic()


#: When this process's run started (time.monotonic()): deadlines count loading and checking too.
#: The console script's run starts with its process; an in-process main([...]) when called.
START = _process_start()

import argparse  # noqa: E402
import importlib  # noqa: E402
import logging  # noqa: E402
import os  # noqa: E402
import pkgutil  # noqa: E402
import sys  # noqa: E402

from ompl_mamp.errors import UserError  # noqa: E402

LOG_LEVELS = ("debug", "info", "warning", "error")


def build_parser() -> argparse.ArgumentParser:
    from ompl_mamp import __version__

    parser = argparse.ArgumentParser(prog="ompl-mamp", description="Multi-agent motion planning for tractor-trailers.")
    parser.add_argument("--version", action="version", version=f"ompl-mamp {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log lines on stderr (-v info, -vv debug)"
    )
    parser.add_argument("--log-level", choices=LOG_LEVELS, default=None, help="log level (default warning)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    import ompl_mamp.commands as commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):  # helpers shared by the commands
            continue
        importlib.import_module(f"ompl_mamp.commands.{info.name}").register(sub)
    return parser


def setup_logging(args: argparse.Namespace) -> None:
    """Log records as ``time level logger: message`` on stderr (messages carry key=value fields)."""
    level = (
        args.log_level.upper()
        if args.log_level
        else ("DEBUG" if args.verbose > 1 else "INFO" if args.verbose else "WARNING")
    )
    logging.basicConfig(
        level=level, stream=sys.stderr, format="%(asctime)s %(levelname)s %(name)s: %(message)s", datefmt="%H:%M:%S"
    )


def _pictures_without_display() -> None:
    """Matplotlib draws with Agg (files, no display), without importing it here (0.1-0.3 s that
    --help, --version and a bad scenario need not pay): MPLBACKEND is read when a command first
    imports it; one already imported (an in-process main([...])) is switched."""
    if "matplotlib" in sys.modules:
        sys.modules["matplotlib"].use("Agg")
    else:
        os.environ["MPLBACKEND"] = "Agg"


def main(argv: list[str] | None = None) -> int:
    from ompl_mamp.budget import BudgetExceeded

    global START
    if argv is not None:
        START = time.monotonic()
    _pictures_without_display()
    args = build_parser().parse_args(argv)
    setup_logging(args)
    prog = f"ompl-mamp {args.command}"
    try:
        return int(args.func(args) or 0)
    except UserError as err:
        for problem in err.problems:
            print(f"{prog}: error: {str(problem).lstrip(': ')}", file=sys.stderr)
        return 2
    except (BudgetExceeded, MemoryError) as err:
        status = getattr(err, "status", "out_of_memory")
        print(f"{prog}: {status}: {err or 'out of memory'}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("ompl-mamp: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `ompl-mamp ... | head`
        return 1


def console() -> None:
    """The ``ompl-mamp`` command (and ``python -m ompl_mamp.cli``): main(), then exit_now."""
    exit_now(main())


def exit_now(code: int) -> None:
    """Exit with ``code`` skipping the interpreter's teardown, once stdout, stderr and the log are
    flushed. Why: every output file is complete by then (written atomically: flushed, fsynced,
    renamed), and the teardown only frees memory (the planners' tables, numba's and CasADi's
    objects): 0.2-1 s on 2 busy cores, past a deadline counted from the process start. While
    other (non-daemon) threads or multiprocessing children live, or a tracer or profiler runs
    (coverage, cProfile: they write their data at exit), the ordinary exit does."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (`| head`): nothing more can reach it
            pass
    logging.shutdown()
    if _others_alive():
        sys.exit(code)
    os._exit(code)


def _others_alive() -> bool:
    """Non-daemon threads, multiprocessing children or a tracer that the ordinary exit would wait for."""
    import threading

    if sys.gettrace() is not None or sys.getprofile() is not None:
        return True
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        return True
    mp = sys.modules.get("multiprocessing")
    return bool(mp is not None and mp.active_children())


if __name__ == "__main__":
    console()
