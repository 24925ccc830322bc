"""The ``bt-seek`` command line.

Errors a person made (a bad tree file, an unknown plugin, a wrong parameter)
print one line naming the file, the line and the valid choices, and exit with
status 2; ``--debug`` adds the traceback.
"""

from __future__ import annotations

import json
import os
import sys
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from .. import __version__
from ..errors import BtSeekError

EXIT_USAGE = 2
EXIT_FAULT = 3  # a world stopped the run for safety (link lost, low battery, ...)
EXIT_INTERRUPTED = 130
EXIT_BUG = 1  # an exception bt-seek or a plugin did not expect
EXIT_PIPE = 141  # standard output was closed by the reader (| head): 128 + SIGPIPE, as a shell reports it


class _Flags:
    debug = False  # set by any command's --debug, read by the error boundary
    terminated = False  # a SIGTERM came (the error boundary then takes what it unwinds as the interrupt)


def _set_debug(ctx: click.Context, param: click.Parameter, value: bool) -> bool:
    _Flags.debug = _Flags.debug or value
    return value


debug_option = click.option("--debug", is_flag=True, expose_value=False, is_eager=True, callback=_set_debug,
                            help="Show tracebacks for errors.")


def _one_line(text: str) -> str:
    """A message on one line, whatever a file name or an exception put in it."""
    return " ".join(str(text).split())


def exit_status(exc: BaseException) -> int:
    """The exit status for an exception that ends a command: the CLI's whole error policy in one place.

    2: a mistake in the input (a :class:`BtSeekError`, a usage error) or a file that cannot be read or
    written (an :class:`OSError`: a full disk, a read-only folder); 3: a world stopped the run for
    safety (:class:`~bt_seek.WorldFault`); 130: Ctrl-C or SIGTERM; 141: standard output was closed;
    1: anything else (a bug).
    """
    from ..errors import WorldFault

    if isinstance(exc, BrokenPipeError):
        return EXIT_PIPE
    if isinstance(exc, (BtSeekError, click.UsageError, click.BadParameter, OSError)):
        return EXIT_USAGE
    if isinstance(exc, click.ClickException):
        return exc.exit_code
    if isinstance(exc, WorldFault):
        return EXIT_FAULT
    if isinstance(exc, (KeyboardInterrupt, click.Abort)):
        return EXIT_INTERRUPTED
    return EXIT_BUG


def _report(exc: BaseException) -> None:
    """Say what ended the command, on one line on standard error."""
    from ..errors import WorldFault

    from ..errors import PluginError

    if isinstance(exc, PluginError):  # a plugin's bug: its traceback is what its author needs next
        hint = "" if _Flags.debug else " (--debug for the traceback)"
        click.echo(f"bt-seek: error: {_one_line(str(exc))}{hint}", err=True)
    elif isinstance(exc, BtSeekError):
        click.echo(f"bt-seek: error: {_one_line(str(exc))}", err=True)
    elif isinstance(exc, click.ClickException):
        where = f"{exc.ctx.command_path}: " if getattr(exc, "ctx", None) is not None else ""
        click.echo(f"bt-seek: error: {where}{_one_line(exc.format_message())} (see --help)", err=True)
    elif isinstance(exc, WorldFault):
        result = getattr(exc, "result", None)
        if result is not None:
            click.echo(_summary_line(result.summary, result.record_dir))
        click.echo(f"bt-seek: stopped: {_one_line(str(exc))}", err=True)
    elif isinstance(exc, (KeyboardInterrupt, click.Abort)):
        click.echo("bt-seek: interrupted", err=True)
    elif isinstance(exc, BrokenPipeError):
        pass  # the reader has gone: nothing to say, and nowhere to say it
    elif isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        click.echo(f"bt-seek: error: {_one_line(where + (exc.strerror or str(exc)))}", err=True)
    else:
        click.echo(f"bt-seek: internal error: {type(exc).__name__}: {_one_line(str(exc))} "
                   "(run with --debug for the traceback)", err=True)


def _term_is_an_interrupt() -> None:
    """SIGTERM, in any phase of any command, is taken as Ctrl-C is: what is being written is finished or cleaned
    up (temporary files removed) and the command exits 130 with one line, never 143 with none. A run's loop and
    a sweep's pool install their own handlers for their phases and put this one back."""
    import signal
    import threading

    def interrupt(signum: int, frame: Any) -> None:
        _Flags.terminated = True
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, interrupt)


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` is the interrupt, or what an interrupt became on its way out: a Ctrl-C or SIGTERM that lands
    inside a C extension's import comes out as ``ImportError: initialization failed``, its cause the interrupt."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__  # type: ignore[assignment]
    return False


def _term_is_ignored() -> None:
    """The command's work is done (its output written, or its error being said): a SIGTERM from now on is ignored,
    so it can neither cut the last message short nor, once Python's exit restores the default handler, kill the
    finished process with status 143."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _show_deprecations() -> None:
    """Show bt-seek's own deprecation warnings (Python hides DeprecationWarning outside ``__main__``), each on one
    line of standard error, once per place."""
    import warnings

    from ..errors import BtSeekDeprecationWarning

    warnings.filterwarnings("default", category=BtSeekDeprecationWarning)
    shown = warnings.showwarning

    def one_line(message: Any, category: Any, filename: str, lineno: int, file: Any = None, line: Any = None) -> None:
        if not issubclass(category, BtSeekDeprecationWarning):
            return shown(message, category, filename, lineno, file, line)
        from ..contracts.sensor import shown_path

        click.echo(f"bt-seek: deprecated: {shown_path(filename)}:{lineno}: {_one_line(str(message))}", err=True)
        return None

    warnings.showwarning = one_line


def main(args: list[str] | None = None) -> None:
    """The ``bt-seek`` program: the one error boundary, for built-in commands and plugin commands alike."""
    argv = list(sys.argv[1:] if args is None else args)
    _Flags.debug = "--debug" in argv  # also for plugin commands, whose own --debug the core cannot see
    _show_deprecations()
    _term_is_an_interrupt()
    try:
        status = cli.main(args=argv, prog_name="bt-seek", standalone_mode=False)
    except click.exceptions.Exit as exc:
        _term_is_ignored()
        status = exc.exit_code
    except BaseException as exc:  # noqa: BLE001 - this is where every error becomes a message and a status
        _term_is_ignored()
        if not isinstance(exc, (SystemExit, KeyboardInterrupt)) and (_Flags.terminated or _interrupted(exc)):
            _report(KeyboardInterrupt())  # an import the signal cut short: the interpreter's state is not to be
            sys.stdout.flush()  # trusted to finalise, so the interrupted command ends here, its output flushed
            sys.stderr.flush()
            os._exit(EXIT_INTERRUPTED)
        if isinstance(exc, SystemExit):
            if exc.code == 1 and type(sys.stdout).__name__ == "_PacifyFlushWrapper":  # click met a closed stdout
                sys.exit(EXIT_PIPE)
            raise
        if isinstance(exc, BrokenPipeError):
            _silence_stdout()
        if _Flags.debug:
            traceback.print_exception(exc)
        _report(exc)
        sys.exit(exit_status(exc))
    _term_is_ignored()
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        _silence_stdout()
        sys.exit(EXIT_PIPE)
    sys.exit(status if isinstance(status, int) else 0)


def _silence_stdout() -> None:
    """Point standard output at /dev/null, so that Python's own flush at exit does not fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _entry_points(group: str) -> dict[str, str] | None:
    """Entry-point ``group``'s names and targets (``module:attr``), read from the ``*.dist-info`` and ``*.egg-info``
    folders on ``sys.path`` in its order, the first of a name winning, as importlib.metadata finds them, without
    importing it (its import is a third of ``bt-seek --help``'s CPU); None where a path entry is not a plain folder
    (a zip), and importlib.metadata is asked instead."""
    names: dict[str, str] = {}
    for entry in sys.path:
        folder = entry or "."
        if not os.path.isdir(folder):
            if os.path.exists(folder):
                return None  # a zip or another importer's: importlib.metadata knows how to read it
            continue
        try:
            children = [e.path for e in os.scandir(folder) if e.name.endswith((".dist-info", ".egg-info"))]
        except OSError:
            continue
        for child in children:
            try:
                with open(os.path.join(child, "entry_points.txt"), encoding="utf-8") as f:
                    text = f.read(1 << 20)
            except OSError:
                continue
            section = None
            for line in text.splitlines():
                line = line.strip()
                if line.startswith("[") and line.endswith("]"):
                    section = line[1:-1].strip()
                elif section == group and "=" in line and not line.startswith(("#", ";")):
                    name, _, target = line.partition("=")
                    names.setdefault(name.strip(), target.strip())
    return names


def _plain_command(name: str) -> click.Command | None:
    """A plugin command found by :func:`_entry_points` and imported without importlib.metadata, when it imports and is
    a click command; None otherwise (the registry then loads it, and says what is wrong with it)."""
    import importlib

    target = (_entry_points("bt_seek.commands") or {}).get(name)
    if target is None or ":" not in target:
        return None
    module, _, attr = target.partition(":")
    try:
        obj = importlib.import_module(module.strip())
        for part in attr.strip().split("."):
            obj = getattr(obj, part)
    except Exception:  # noqa: BLE001 - the registry's load reports it, with the plugin's name
        return None
    return obj if isinstance(obj, click.Command) else None


class _Commands(click.Group):
    """The built-in commands plus those that plugins register in ``bt_seek.commands`` (checked on load)."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        found = _entry_points("bt_seek.commands")
        if found is None:
            from ..contracts.registry import registry

            return sorted(set(super().list_commands(ctx)) | set(registry().names("command")))
        return sorted(set(super().list_commands(ctx)) | set(found))

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        cmd = super().get_command(ctx, name)
        if cmd is None:
            cmd = _plain_command(name)
        if cmd is None:
            from ..contracts.registry import registry

            if name in registry().names("command"):
                cmd = registry().load("command", name)  # checked, and a broken one said on one line
        return cmd


class TreePath(click.ParamType):
    """A tree file argument: a path, or the name of a built-in tree (``heat``); see :mod:`bt_seek.library`.

    ``strict`` refuses a name that is neither, listing the built-in ones; otherwise (``validate``,
    which reports every file's problems) the path is passed on as given. The shell completes both."""

    name = "tree"

    def __init__(self, strict: bool = True, what: str = "tree") -> None:
        self.strict = strict
        self.what = what

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Path:
        """The path the argument names (:func:`bt_seek.library.resolve_tree`)."""
        from ..library import resolve_tree

        if isinstance(value, Path) and value.exists():
            return value
        try:
            return resolve_tree(value, self.what)
        except BtSeekError:
            if self.strict:
                raise
            return Path(value)

    def shell_complete(self, ctx: click.Context, param: click.Parameter, incomplete: str) -> list[Any]:
        """The built-in names that start with what was typed, then the shell's own file completion."""
        from click.shell_completion import CompletionItem

        from ..library import params_files, tree_files

        names = tree_files() if self.what == "tree" else params_files()
        return [CompletionItem(n) for n in names if n.startswith(incomplete)] + [CompletionItem(incomplete, type="file")]


@click.group(cls=_Commands, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="bt-seek")
def cli() -> None:
    """Behaviour trees for source-seeking robots."""


@cli.command()
@click.argument("tree", type=TreePath())
@click.option("--seed", type=int, default=None, help="Seed of the run (default: the tree file's run.seed).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Record folder (default: a new folder under runs/).")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override a parameter (fwd_velocity=0.15) or a dotted setting (scenario.success_radius=0.3).")
@click.option("--params", "params_files", multiple=True, type=TreePath(what="params"),
              metavar="FILE", help="A YAML file of key: value overrides, as --set takes them (before any --set).")
@click.option("--world", default=None, help="World plugin to run in (default: the tree file's world).")
@click.option("--uri", "uris", multiple=True, metavar="URI", help="Where the robot is, for worlds that connect to "
              "one (--world crazyflie --uri radio://0/80/2M/E7E7E7E7E7); the same as --set world.uri=URI. Repeated, "
              "a swarm: one drone per URI (docs/swarms.md).")
@click.option("--log", "log_dir", type=click.Path(path_type=Path), default=None,
              help="A recorded flight to feed through the tree (--world replay --log DIR); "
              "the same as --set world.log=DIR.")
@click.option("--scenario", default=None, help="A scenario file, or the name of one in scenarios/, replacing the "
              "tree file's scenario.")
@click.option("--max-time", type=float, default=None, help="End the run after this many (simulated) seconds.")
@click.option("--no-record", is_flag=True, help="Write no run record.")
@click.option("--rrd", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Save the Rerun recording here (default: recording.rrd in the record).")
@click.option("--rerun", "live", is_flag=True, help="Open the Rerun viewer live (where there is a display).")
@click.option("--no-rrd", is_flag=True, help="Keep no Rerun recording in the record (faster).")
@click.option("--force", is_flag=True, help="Replace the record in an existing --out folder.")
@click.option("--groot2", "groot2", type=click.IntRange(1, 65534), default=None, is_flag=False, flag_value=1667,
              metavar="[PORT]", help="Serve the run to Groot2 / btview (Groot2 protocol: PORT, 1667 by default, "
              "and PORT+1), on 127.0.0.1 unless --groot2-bind says otherwise.")
@click.option("--groot2-bind", default="127.0.0.1", show_default=True, help="Address the Groot2 server listens on.")
@click.option("--groot2-wait", type=click.FloatRange(0, 3600), default=0.0, metavar="S",
              help="Hold the first tick up to S seconds (wall clock) until a client has fetched the tree.")
@click.option("--btview-log", is_flag=True, help="Also write tree.btv.jsonl in the record: every node's status "
              "over the run, which btview replays (btview play FILE).")
@click.option("--engine", type=click.Choice(["reference", "c", "c-double"]), default="reference", show_default=True,
              help="What ticks the tree: py_trees (reference), or the tree's C built with this machine's compiler, in "
              "float as on the drone (c) or in double, the reference's precision (c-double). docs/onboard.md.")
@click.option("-q", "--quiet", is_flag=True, help="No progress line, only the summary.")
@debug_option
def run(tree: Path, seed: int | None, out: Path | None, overrides: tuple[str, ...], params_files: tuple[Path, ...],
        world: str | None,
        uris: tuple[str, ...], log_dir: Path | None, scenario: str | None, max_time: float | None, no_record: bool,
        rrd: Path | None, live: bool, no_rrd: bool, force: bool,
        groot2: int | None, groot2_bind: str, groot2_wait: float, btview_log: bool, engine: str, quiet: bool) -> None:
    """Run TREE (a YAML or XML tree file, or a built-in tree's name: bt-seek trees) until the source is
    declared, the drone lands or time runs out."""
    from ..run.record import check_writable, choose_record_dir, release_record_dir
    from ..tree.treefile import load_tree_file, read_params_file

    sets = [item for f in params_files for item in read_params_file(f)] + list(overrides)
    # a path or an address is text, never YAML to interpret (`--log inf` is the folder "inf"): given as a quoted string
    if uris:
        sets.append(f"world.uri={json.dumps(','.join(uris))}")
    if log_dir is not None:
        sets.append(f"world.log={json.dumps(str(log_dir))}")
    if max_time is not None:
        sets.append(f"run.max_time={max_time}")
    tf = load_tree_file(tree, overrides=sets, world=world, seed=seed, scenario=scenario)
    if rrd is not None:
        check_writable(rrd, "--rrd")
    observers = []
    if groot2 is not None:
        from ..run.groot2 import Groot2Server

        observers.append(Groot2Server(groot2, bind=groot2_bind, wait=groot2_wait))  # a port in use fails here
        if not quiet:
            click.echo(f"bt-seek: serving the tree to Groot2 clients on {groot2_bind}:{groot2} (and {groot2 + 1})",
                       err=True)
    if btview_log and no_record:
        raise BtSeekError("--btview-log writes into the run record: drop --no-record")
    record_dir = None if no_record else choose_record_dir(out, tree.stem, tf.run["seed"], force)
    if btview_log:
        from ..run.groot2 import StatusLog

        observers.append(StatusLog(record_dir / "tree.btv.jsonl"))
    try:
        _run(tf, tree, record_dir, rrd, live, no_rrd, force, quiet, observers, engine)
    except BaseException:
        if out is None:
            release_record_dir(record_dir)  # the folder this run claimed, if it never wrote into it
        raise


def _run(tf: Any, tree: Path, record_dir: Path | None, rrd: Path | None, live: bool, no_rrd: bool, force: bool,
         quiet: bool, observers: list[Any], engine: str = "reference") -> None:
    from ..run.runner import Runner

    runner = Runner(tf, record_dir=record_dir, progress=None if quiet else _progress_printer(), force=force,
                    observers=observers, engine=engine)
    early = runner.built.early_end(str(tree))
    if early is not None:
        click.echo(f"bt-seek: {_one_line(early)}", err=True)
    spawn = live and has_display()
    if live and not spawn:
        click.echo("bt-seek: no display here (DISPLAY/WAYLAND_DISPLAY unset): saving the recording instead; "
                   "open it later with: bt-seek view <record>", err=True)
    target = rrd
    if target is None and record_dir is not None and not no_rrd:
        target = record_dir / "recording.rrd"
    if target is None and live and not spawn:
        target = Path(f"{tree.stem}-seed{tf.run['seed']}.rrd")
    if target is not None and target.exists() and not force and target.parent != record_dir:
        raise BtSeekError(f"--rrd {target}: exists; choose another name or pass --force")
    if target is not None or spawn:
        runner.record_rerun(target, spawn=spawn)
    runner.picture = record_dir is not None
    result = runner.run()
    if not quiet and sys.stderr.isatty():
        click.echo("", err=True)
    click.echo(_summary_line(result.summary, record_dir))


def has_display() -> bool:
    """True where a window can be opened (X11 or Wayland)."""
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rerun_executable() -> str:
    """The ``rerun`` viewer of the rerun-sdk this interpreter has (the version bt-seek pins and records
    with), before any other ``rerun`` on PATH."""
    import shutil

    beside = Path(sys.executable).with_name("rerun")
    return str(beside) if beside.exists() else (shutil.which("rerun") or str(beside))


def _serve_until_stopped(args: list[str]) -> None:
    """Run the Rerun server in the foreground; Ctrl-C or SIGTERM to ``bt-seek view`` stops it too.

    ``rerun`` on a pip install is a Python wrapper that runs the viewer binary as its own child, so the
    server gets a process group of its own and the whole group is stopped."""
    import os
    import signal
    import subprocess

    proc = subprocess.Popen(args, start_new_session=True)

    def kill_group(sig: int) -> None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        proc.wait()
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        kill_group(signal.SIGTERM)  # the wrapper and the binary, even when the wrapper has gone already
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            kill_group(signal.SIGKILL)
            proc.wait()


@cli.command()
@click.argument("record", type=click.Path(exists=False, path_type=Path))
@click.option("--web", is_flag=True, help="Serve Rerun's web viewer instead (for a machine without a display).")
@click.option("--bind", default="127.0.0.1", show_default=True,
              help="With --web: the address to listen on (0.0.0.0 or :: for every interface).")
@click.option("--web-port", type=click.IntRange(0, 65535), default=9090, show_default=True,
              help="With --web: the web viewer's HTTP port (0: any free port).")
@click.option("--port", type=click.IntRange(1, 65535), default=9876, show_default=True,
              help="With --web: the port of the gRPC server the web viewer reads the recording from.")
@debug_option
def view(record: Path, web: bool, bind: str, web_port: int, port: int) -> None:
    """Open a run record's Rerun recording (RECORD: a record folder or an .rrd file) in the viewer."""
    import subprocess

    rrd = _recording_of(record)
    exe = rerun_executable()
    if web:
        click.echo(f"serving {rrd} in Rerun's web viewer: open {web_page(bind, web_port, port)} (Ctrl-C to stop)",
                   err=True)
        _serve_until_stopped([exe, "--serve-web", "--bind", bind, "--web-viewer-port", str(web_port),
                              "--port", str(port), str(rrd)])
        return
    if not has_display():
        raise BtSeekError(f"no display here to open {rrd}; use --web, or copy it to a machine with one and run "
                          f"'rerun {rrd.name}'")
    subprocess.Popen([exe, str(rrd)])


def web_page(bind: str, web_port: int, port: int) -> str:
    """The page of Rerun's web viewer that shows the recording: the viewer at ``web_port`` told (``?url=``) to read
    the recording from the gRPC server at ``port``. Its root alone is Rerun's empty welcome page. A server bound to
    every interface is named by this machine's host name."""
    import socket
    from urllib.parse import quote

    host = socket.gethostname() if bind in ("0.0.0.0", "::") else bind or "127.0.0.1"
    host = f"[{host}]" if ":" in host else host
    if web_port == 0:
        return "the 'connect at' page Rerun prints below (--web-port 0: Rerun picks the port)"
    return f"http://{host}:{web_port}/?url={quote(f'rerun+http://{host}:{port}/proxy', safe='')}"


def _is_tree_file(name: str) -> bool:
    """Whether a NAME argument is a tree file (a path that exists, or one ending .yaml, .yml or .xml)."""
    return name.endswith((".yaml", ".yml", ".xml")) or Path(name).is_file()


def _recording_of(record: Path) -> Path:
    """The Rerun recording of ``record``: the file itself, the folder's recording.rrd, or where the folder's
    summary.json says the run saved it (``--rrd FILE``)."""
    import json

    if not record.is_dir():
        if not record.exists():
            raise BtSeekError(f"{record}: no such recording or record folder")
        return record
    rrd = record / "recording.rrd"
    if rrd.exists():
        return rrd
    try:
        saved = json.loads((record / "summary.json").read_text()).get("recording")
    except (OSError, ValueError, AttributeError):
        saved = None
    if isinstance(saved, str) and saved:
        found = Path(saved) if Path(saved).is_absolute() else record / saved
        if found.exists():
            return found
        raise BtSeekError(f"{record}: its run saved the recording to {saved}, which is no longer there")
    raise BtSeekError(f"{record}: no Rerun recording here (runs record one unless --no-rrd)")


def _eta_line(done: int, total: int, elapsed: float, ticks: float | None) -> str | None:
    """A sweep's progress line: from the share of the ticks stepped where the batch engine says it (its episodes
    finish together, a chunk at a time), else from the episodes done; None before there is anything to say."""
    if ticks is not None and 0.0 < ticks < 1.0 and done < total:
        return (f"{done}/{total} episodes, {100 * ticks:.0f}% of the ticks, "
                f"ETA {elapsed / ticks * (1.0 - ticks):.0f} s")
    if done == 0 or elapsed <= 0:
        return None
    return f"{done}/{total} episodes, {done / elapsed:.1f}/s, ETA {elapsed / done * (total - done):.0f} s"


def _progress_printer() -> Callable[[Any], None] | None:
    """The run's progress line, rewritten in place on a terminal; none when standard error is not one (a log or a
    pipe gets the summary line only, not a line per update)."""
    if not sys.stderr.isatty():
        return None

    def show(p: Any) -> None:
        dist = f"{p.distance:6.2f} m from source" if p.distance is not None else ""
        battery = f", battery {100 * p.battery:3.0f}%" if p.battery is not None else ""
        line = f"t {p.t:7.1f}/{p.max_time:.0f} s{battery}  {dist}  {p.action or '-':<8}"
        click.echo("\r" + line, nl=False, err=True)

    return show


def _summary_line(s: dict[str, Any], record_dir: Path | None) -> str:
    where = f" -> {record_dir}" if record_dir is not None else ""
    judged = s["final_distance_m"] is not None  # a world with ground truth (a simulation)
    how = "simulated" if judged else ("replayed" if s.get("world") == "replay" else "flown")
    stats = f"{s['sim_time_s']:.1f} s {how}, {s['ticks']} ticks, "
    stats += f"path {s['path_length_m']:.2f} m"
    if judged:
        stats += f", {s['collisions']} collisions, final distance {s['final_distance_m']:.2f} m"
    if s["found"]:
        head = f"found the source at {s['declared_distance_m']:.2f} m after {s['declared_time_s']:.1f} s"
    elif s["false_declaration"]:
        head = (f"FALSE declaration {s['declared_distance_m']:.2f} m from the source "
                f"(success radius {s['success_radius_m']:.2f} m)")
    elif s["outcome"] == "declared":
        head = f"declared the source after {s['declared_time_s']:.1f} s (no ground truth here to judge it)"
    elif s["outcome"] == "fault":
        head = f"stopped and landed: {s['fault']}"
    elif s.get("root_ended_in_air") and s["outcome"] in ("tree_success", "tree_failure"):
        n = sum(s.get("decisions", {}).values())
        after = "its first decision" if n <= 1 else f"{n} decisions"
        head = (f"source not found ({s['outcome']}: the tree ended after {after}, with the drone in the air; "
                "see docs/tree-files.md, \"The lifecycle\")")
    else:
        head = f"source not found ({s['outcome']})"
    return f"{head}: {stats}{where}"


def _write_output(text: str, output: Path | None, force: bool) -> None:
    if output is None:
        click.echo(text, nl=False)
        return
    from ..run.record import check_writable, write_atomic

    if output.exists() and not force:
        raise BtSeekError(f"{output}: exists; choose another name or pass --force")
    check_writable(output, "")
    try:
        write_atomic(output, text)
    except OSError as exc:
        raise BtSeekError(f"cannot write {output}: {exc.strerror or exc}") from None
    click.echo(f"wrote {output}", err=True)


@cli.command()
@click.argument("tree", type=TreePath())
@click.option("--format", "fmt", required=True, metavar="xml|yaml|c|FORMAT",
              help="What to write: BT.CPP XML, canonical YAML, the tree as portable C99 (a folder), or a folder "
                   "format a plugin adds (crazyflie-app: a Crazyflie app-layer folder, docs/onboard.md).")
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None,
              help="Output file (default: standard output); for c and crazyflie-app, the folder to create.")
@click.option("--force", is_flag=True, help="Replace an existing output file (or an earlier export's folder).")
@click.option("--config", "config", type=click.Choice(["inline", "beside"]), default="inline", show_default=True,
              help="XML only: the run configuration in <BtSeekConfig>, or in NAME.bt-seek.yaml beside -o NAME.xml "
                   "(a file BT.CPP's XSD accepts).")
@debug_option
def export(tree: Path, fmt: str, output: Path | None, force: bool, config: str) -> None:
    """Write TREE (YAML or XML) as BehaviorTree.CPP v4 XML, as canonical YAML, or as C for the drone."""
    from ..tree.export import config_yaml, to_xml, to_yaml
    from ..contracts.registry import registry
    from ..tree.builder import build_tree
    from ..tree.treefile import load_tree_file, read_document
    from ..tree.xmlfile import config_file_beside

    if fmt not in ("xml", "yaml"):
        from ..engines.c.export import export_files, folder_formats, write_folder

        if fmt not in folder_formats(registry()):
            raise BtSeekError(f"--format {fmt}: no such format", choices=["xml", "yaml", *folder_formats(registry())],
                              wrong=fmt)
        if output is None:
            raise BtSeekError(f"--format {fmt} writes a folder: give it with -o DIR")
        if config != "inline":
            raise BtSeekError("--config is for --format xml")
        if output.exists() and not force:  # before the tree is built: a refusal costs nothing
            raise BtSeekError(f"-o {output}: exists; choose another folder or pass --force to replace an earlier export")
        files = export_files(load_tree_file(tree), registry(), fmt)
        write_folder(files, output, force)
        click.echo(f"wrote {output}/ ({len(files)} files)", err=True)
        return
    if output is not None and output.is_dir():
        raise BtSeekError(f"-o {output}: is a folder; --format {fmt} writes a file")

    beside = None
    if config == "beside":
        if fmt != "xml" or output is None:
            raise BtSeekError("--config beside writes two files: it needs --format xml and -o FILE.xml")
        beside = config_file_beside(output)
        if beside.exists() and not force:
            raise BtSeekError(f"{beside}: exists; pass --force to replace it")
    if output is not None:
        from ..run.record import check_writable

        check_writable(output, "-o")
    build_tree(load_tree_file(tree), registry())  # only valid trees are exported
    doc = read_document(tree)
    text = to_xml(doc, registry(), config=config) if fmt == "xml" else to_yaml(doc)
    if beside is not None:
        if output.exists() and not force:  # checked before either file is written
            raise BtSeekError(f"{output}: exists; pass --force to replace it")
        _write_output(config_yaml(doc), beside, force)
    _write_output(text, output, force)


@cli.command()
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Output file (default: standard output).")
@click.option("--force", is_flag=True, help="Replace an existing output file.")
@debug_option
def models(output: Path | None, force: bool) -> None:
    """Write the TreeNodesModel of every installed bt-seek node (load it in Groot2)."""
    from ..tree.export import models_xml
    from ..contracts.registry import registry

    _write_output(models_xml(registry()), output, force)


def _c_notes(path: Path) -> list[str]:
    """Which behaviours of a valid tree have no C (none named, none derived from their Python), with the file, line
    and rule of the first construct outside the subset: they run on the PC only (a note, not a problem)."""
    from ..contracts.behaviour import SeekBehaviour
    from ..contracts.registry import registry
    from ..engines.c.derive import derived_form
    from ..errors import NotCompilable
    from ..tree.builder import build_tree
    from ..tree.treefile import load_tree_file

    try:
        built = build_tree(load_tree_file(path), registry())
    except BtSeekError:
        return []
    notes, seen = [], set()
    for node in built.root.iterate():
        cls = type(node)
        if not isinstance(node, SeekBehaviour) or cls in seen or not cls.runs_per_episode or node.c() is not None:
            continue
        seen.add(cls)
        try:
            derived_form(cls)
        except NotCompilable as exc:
            notes.append(f"{path}: note: node '{node.name}' ({cls.__name__}) has no C, so the tree runs on the PC only "
                         f"(not --engine c, not on board): {exc}")
    return notes


@cli.command()
@click.argument("trees", nargs=-1, required=True, type=TreePath(strict=False))
@debug_option
def validate(trees: tuple[Path, ...]) -> None:
    """Check tree files without running them; report every problem (exit 2 if any)."""
    from ..contracts.registry import registry
    from ..tree.validate import validate_file

    total = 0
    for path in trees:
        warnings: list[str] = []
        problems = validate_file(path, registry(), warnings)
        total += len(problems)
        for p in problems:
            click.echo(_one_line(str(p)))
        for w in warnings:
            click.echo(_one_line(w))
        if not problems:
            click.echo(_one_line(f"{path}: ok" + (f" ({len(warnings)} warning)" if warnings else "")))
            for note in _c_notes(path):
                click.echo(_one_line(note))
    if total:
        raise BtSeekError(f"{total} problem(s) in {len(trees)} file(s)")


@cli.command()
@click.argument("tree", type=TreePath())
@click.option("--dot", "dot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also write the tree as Graphviz DOT to this file.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="As for run.")
@click.option("--force", is_flag=True, help="Replace an existing --dot file.")
@debug_option
def show(tree: Path, dot: Path | None, overrides: tuple[str, ...], force: bool) -> None:
    """Draw TREE in the terminal: node names, types, memory flags and resolved parameters."""
    from ..contracts.registry import registry
    from ..tree.show import dot_tree, text_tree
    from ..tree.builder import build_tree
    from ..tree.treefile import load_tree_file

    if dot is not None:
        from ..run.record import check_writable

        if (dot.exists() or dot.is_symlink()) and not force:
            raise BtSeekError(f"--dot {dot}: exists; choose another name or pass --force")
        check_writable(dot, "--dot")
    tf = load_tree_file(tree, overrides=list(overrides))
    built = build_tree(tf, registry())
    click.echo(f"{tf.name}: sensor {tf.sensor.name}, world {tf.world.name}, "
               f"{tf.run['tick_hz']:g} Hz, window {built.core['window']}")
    click.echo(text_tree(built.root), nl=False)
    if dot is not None:
        _write_output(dot_tree(built.root, tf.name), dot, True)


def workers_options(f: Any) -> Any:
    """``--workers``, ``--backend`` and ``--address``: where sweeps and tunes run their episodes."""
    f = click.option("--address", default=None,
                     help="With --backend ray: the cluster (auto, host:port, ray://host:port); default: start a local "
                          "Ray on 127.0.0.1.")(f)
    f = click.option("--backend", type=click.Choice(["local", "ray"]), default="local", show_default=True,
                     help="local: a process pool here; ray: Ray tasks (pip install 'bt-seek[ray]').")(f)
    return click.option("--workers", type=click.IntRange(1, 256), default=None,
                        help="Processes, or a local Ray's CPUs (default: one per core).")(f)


@cli.command()
@click.argument("tree", type=TreePath())
@click.option("--episodes", type=click.IntRange(1, 1_000_000), default=30, show_default=True,
              help="Episodes per grid cell.")
@click.option("--grid", multiple=True, metavar="KEY=V1,V2,...",
              help="Sweep a parameter or dotted setting over these values (repeat for a product).")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="A fixed override, as for run.")
@click.option("--scenario", default=None, help="A scenario file, or the name of one in scenarios/.")
@workers_options
@click.option("--engine", type=click.Choice(["auto", "batch", "batch-c", "reference"]), default="auto",
              show_default=True,
              help="reference: py_trees and the world, an episode at a time; batch: the tree's C ticking a batch "
                   "of episodes per worker in one call a tick, many times faster (a tree with a node that has no C "
                   "falls back, with a warning); batch-c: the same as batch (the name of 0.3); auto: batch where it "
                   "applies and pays (50 or more episodes a worker), else reference (docs/sweeps.md).")
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True, help="Sweep seed.")
@click.option("--first-seed", type=click.IntRange(0), default=None,
              help="Run episode k of every cell with seed N+k instead of seeds drawn from --seed "
                   "(held-out evaluation: --first-seed 10000 --episodes 200 runs seeds 10000-10199).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Sweep folder; an interrupted sweep resumes from it.")
@click.option("-q", "--quiet", is_flag=True, help="No progress line.")
@debug_option
def sweep(tree: Path, episodes: int, grid: tuple[str, ...], overrides: tuple[str, ...], scenario: str | None,
          workers: int | None, backend: str, address: str | None, engine: str, seed: int, first_seed: int | None,
          out: Path, quiet: bool) -> None:
    """Run TREE for many seeded episodes over a grid of settings; then see `bt-seek report`."""
    from ..sweep import check_cells, default_workers, parse_grid, run_sweep, write_report

    from ..tree.treefile import resolve_scenario

    if address is not None and backend != "ray":
        raise BtSeekError("--address needs --backend ray", choices=["--backend ray"])
    cells = parse_grid(list(grid))
    scen = str(resolve_scenario(scenario, tree).resolve()) if scenario else None
    check_cells(str(tree), cells, list(overrides), scen, seed, first_seed)
    from ..sweep.execution import choose_engine, warn

    choice = choose_engine(engine, str(tree), out, cells, episodes, workers or default_workers(),
                           list(overrides), scen, seed, first_seed)
    engine = choice.engine
    if choice.warning is not None:
        warn(choice.warning)
    tty = sys.stderr.isatty()
    started = []

    def progress(done: int, total: int, elapsed: float, ticks: float | None = None) -> None:
        if quiet:
            return
        if not started:  # the sweep has begun (its folder and backend are good): say on what, and why
            started.append(True)
            click.echo(f"bt-seek: {choice.line(episodes * len(cells))}", err=True)
        line = _eta_line(done, total, elapsed, ticks)
        if line is None:
            return
        if tty:
            click.echo("\r" + line, nl=False, err=True)
        elif done == total:  # not a terminal: one line, at the end
            click.echo(line, err=True)

    from ..run.record import check_writable

    check_writable(out, "--out", folder=True)
    try:
        rows = run_sweep(str(tree), out, cells, episodes, workers or default_workers(), seed, list(overrides),
                         progress, scen, backend=backend, address=address, first_seed=first_seed, engine=engine)
    except KeyboardInterrupt:
        # Every finished episode is on disk and the workers are killed. Python's own exit would now join
        # the process pool's manager thread, which can hang after its workers were killed (CPython 3.11),
        # so the interrupted sweep ends here, its output flushed.
        import os

        _report(KeyboardInterrupt())
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)
    if tty and not quiet:
        click.echo("", err=True)
    click.echo(write_report(out))
    click.echo(f"{len(rows)} episodes -> {out}/report.md")


@cli.command()
@click.argument("tree", type=TreePath())
@click.option("--space", "space", multiple=True, metavar="KEY=LOW..HIGH[:int][:log]",
              help="A parameter to search and its bounds (repeat); a bare KEY takes the bounds it declares.")
@click.option("--space-file", type=click.Path(dir_okay=False, exists=True, path_type=Path), default=None,
              help="A YAML file of the space: key: [low, high], key: {low, high, int, log}, or key: (declared bounds).")
@click.option("--objective", default="success", show_default=True,
              help="success, spl, time (median time to the declaration, a failure counted as the battery), or a mix "
                   "such as success=1,spl=0.5.")
@click.option("--trials", type=click.IntRange(1, 100_000), default=40, show_default=True,
              help="Run until the study holds this many finished trials (a resumed study counts its own).")
@click.option("--episodes", type=click.IntRange(1, 100_000), default=200, show_default=True,
              help="Tuning episodes per trial: seeds FIRST-SEED to FIRST-SEED + N - 1, the same for every trial.")
@click.option("--first-seed", type=click.IntRange(0), default=0, show_default=True, help="The first tuning seed.")
@click.option("--holdout-episodes", type=click.IntRange(0, 100_000), default=200, show_default=True,
              help="Held-out episodes the best values (and the tree as written) are scored on at the end; 0: none.")
@click.option("--holdout-first-seed", type=click.IntRange(0), default=10000, show_default=True,
              help="The first held-out seed (it must not overlap the tuning seeds).")
@click.option("--sampler", type=click.Choice(["tpe", "cmaes", "random"]), default="tpe", show_default=True,
              help="Optuna's sampler.")
@click.option("--pruner", type=click.Choice(["median", "halving", "none"]), default="median", show_default=True,
              help="Optuna's pruner: stop a trial whose first rungs of episodes score clearly worse.")
@click.option("--rungs", type=click.IntRange(1, 100), default=4, show_default=True,
              help="A trial runs its episodes in this many rungs, reporting each to the pruner.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="A fixed override, as for run.")
@click.option("--vary", multiple=True, metavar="KEY=V1,V2,...|KEY=LOW..HIGH:N",
              help="Robust tuning: spread every trial's episodes over these worlds (repeat for a product), such as "
                   "sensor.length=0.3..0.68:3; the score is over all of them.")
@click.option("--study", "study_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="The study's SQLite file (default: tune/<tree>.db); give the same file to resume.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Where the best values go, as a --params file (default: beside the study, <study>-best.yaml).")
@workers_options
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True, help="The sampler's seed.")
@click.option("--engine", "engine_name", type=click.Choice(["batch", "batch-c"]), default="batch", show_default=True,
              help="What runs the trials' episodes: the batch engine (the tree's C; batch-c is the same, the name "
                   "of 0.3).")
@click.option("-q", "--quiet", is_flag=True, help="No line per trial.")
@debug_option
def tune(tree: Path, space: tuple[str, ...], space_file: Path | None, objective: str, trials: int, episodes: int,
         first_seed: int, holdout_episodes: int, holdout_first_seed: int, sampler: str, pruner: str, rungs: int,
         overrides: tuple[str, ...], vary: tuple[str, ...], study_path: Path | None, out: Path | None,
         workers: int | None, backend: str, address: str | None, seed: int, engine_name: str, quiet: bool) -> None:
    """Tune TREE's parameters with Optuna on seeded episodes, then score the best on held-out seeds (docs/tuning.md)."""
    from ..sweep import default_workers
    from ..sweep.grid import Cell
    from ..sweep import tune as t

    try:
        import optuna  # noqa: F401 - checked before anything runs
    except ImportError:
        raise BtSeekError("bt-seek tune needs Optuna: pip install 'bt-seek[tune]'") from None
    extra = list(overrides)
    if address is not None and backend != "ray":
        raise BtSeekError("--address needs --backend ray", choices=["--backend ray"])
    from ..sweep import check_cells

    check_cells(str(tree), [Cell(0, ())], extra, what=None)  # the tree, its plugins and the fixed overrides, before anything runs
    items = list(space) + (t.read_space_file(space_file) if space_file is not None else [])
    dims = t.parse_space(items, str(tree), extra)
    goal = t.parse_objective(objective)
    if holdout_episodes and not (holdout_first_seed >= first_seed + episodes
                                 or holdout_first_seed + holdout_episodes <= first_seed):
        raise BtSeekError(f"--holdout-first-seed {holdout_first_seed}: the held-out seeds overlap the tuning seeds "
                          f"{first_seed}-{first_seed + episodes - 1}")
    worlds = t.parse_worlds(list(vary), str(tree), extra)
    study = t.Study(str(tree), dims, goal, episodes, first_seed, extra, rungs, worlds)
    study_path = study_path or Path("tune") / f"{tree.stem}.db"
    out = out or study_path.with_name(study_path.stem + "-best.yaml")
    from ..run.record import check_writable

    check_writable(study_path.parent, "--study", folder=True)
    check_writable(out.parent, "--out", folder=True)
    engine = _tune_engine(tree, extra, first_seed, engine_name)
    t.lock_study(study_path)  # held until the process ends
    opt = t.open_study(study_path, study, sampler, pruner, seed)
    _said_of_study(opt, study, study_path, engine, workers or default_workers(), quiet)
    done_before = len(t.finished(opt))
    if done_before and not quiet:
        click.echo(f"resuming {study_path}: {done_before} finished trials", err=True)
    if not done_before and not opt.trials:  # trial 0 is the tree as written, where the space holds its values
        params = t.tree_parameters(str(tree), extra)
        given = {d.key: params[d.key][1] for d in dims if d.key in params}
        if len(given) == len(dims) and all(d.low <= v <= d.high for d, v in zip(dims, given.values())):
            opt.enqueue_trial(given, user_attrs={"as_written": True})

    def on_done(trial: Any) -> None:
        if not quiet:
            click.echo(t.trial_line(trial, opt, study, trials), err=True)

    try:
        with t.Evaluator(str(tree), extra, workers or default_workers(), engine, backend, address) as evaluator:
            t.run_trials(opt, study, evaluator, trials, on_done)
            for line in t.finish(opt, study, evaluator, out, holdout_episodes, holdout_first_seed):
                click.echo(line)
    except KeyboardInterrupt:
        import os

        click.echo(f"bt-seek: interrupted; {len(t.finished(opt))} finished trials are kept in {study_path}: run the "
                   "same command to resume", err=True)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)


def _tune_engine(tree: Path, extra: list[str], first_seed: int, asked: str) -> str:
    """The engine a study's trials run on (``batch`` or ``reference``), with a warning where it is not the one asked
    for (``batch-c`` is ``batch``)."""
    from ..sweep.execution import batch_problem, warn
    from ..sweep.grid import Cell

    why = batch_problem(str(tree), [Cell(0, ())], extra, None, 0, first_seed)
    if why is not None:
        warn(f"tune: the batch engine cannot run {tree} ({why}); trials run on the reference engine, many times "
             "slower")
        return "reference"
    return "batch"


def _said_of_study(opt: Any, study: Any, path: Path, engine: str, workers: int, quiet: bool) -> None:
    """Before the trials: each trial of the study file that is left out, and the engine the trials run on."""
    from ..sweep import tune as t
    from ..sweep.execution import warn

    for trial in opt.trials:
        problem = t.trial_problem(trial, study)
        if problem is not None:
            warn(f"--study {path}: trial {trial.number} is left out: {problem}")
    if not quiet:
        shown = f"{engine} engine ({workers} workers)" if engine in ("batch", "batch-c") else "reference engine"
        click.echo(f"tune: trials of {study.episodes} episodes on the {shown}", err=True)


@cli.command()
@click.argument("folder", type=click.Path(file_okay=False, exists=True, path_type=Path))
@debug_option
def report(folder: Path) -> None:
    """Summarise a sweep folder: the table here, report.md and report.png there."""
    from ..sweep import write_report

    if not (folder / "sweep.json").exists():
        raise BtSeekError(f"{folder}: not a sweep folder (no sweep.json)")
    click.echo(write_report(folder))


@cli.command("new")
@click.argument("kind", type=click.Choice(["sensor", "behaviour", "world"]))
@click.argument("name")
@click.argument("folder", required=False, type=click.Path(path_type=Path))
@click.option("--units", default="a.u.", show_default=True,
              help="A sensor's units (ppm, degC, lux); a.u. is arbitrary units.")
@click.option("--kind", "behaviour_kind", type=click.Choice(["condition", "action"]), default="condition",
              show_default=True, help="A behaviour's kind: a condition (a check that takes one tick) or an action "
                                      "(a motion that lasts).")
@click.option("--into", type=click.Path(file_okay=False, exists=True, path_type=Path), default=None,
              help="Add it to a package bt-seek new wrote (one package holds a sensor and several behaviours).")
@debug_option
def new(kind: str, name: str, folder: Path | None, units: str, behaviour_kind: str, into: Path | None) -> None:
    """Write a working KIND plugin package NAME into FOLDER (default: ./bt-seek-NAME), ready to pip install; or,
    with --into, add the plugin to a package written before."""
    from .scaffold import add_to_package, write_package

    if into is not None:
        if folder is not None:
            raise BtSeekError("new: give FOLDER or --into, not both", choices=["FOLDER", "--into"])
        written = add_to_package(kind, name, into, units, behaviour_kind)
        click.echo(f"added a {kind} plugin '{name}' to {into} ({len(written)} files written)")
        click.echo(f"next: python3 -m pip install -e {into} && python3 -m pytest {into} && "
                   f"bt-seek run {into}/trees/{name}.yaml")
        return
    target = folder or Path(f"bt-seek-{name.lower().replace('_', '-')}")
    written = write_package(kind, name, target, units, behaviour_kind)
    click.echo(f"wrote a {kind} plugin '{name}' in {target} ({len(written)} files)")
    click.echo(f"next: python3 -m pip install -e {target} && python3 -m pytest {target} && "
               f"bt-seek run {target}/trees/{name}.yaml")


@cli.command("check-sensor")
@click.argument("name")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="An option of the sensor.")
@click.option("--seed", type=click.IntRange(0), default=0, help="Seed of the determinism check.")
@debug_option
def check_sensor_cmd(name: str, overrides: tuple[str, ...], seed: int) -> None:
    """Check the installed sensor plugin NAME against the Sensor contract; or, when NAME is a tree file, the tree's
    sensor with the tree's options (--set then sets its options, as sensor.KEY=VALUE does for run)."""
    from ..contracts.sensor_check import check_sensor
    from ..contracts.registry import registry
    from ..tree.treefile import parse_override

    from ..section import Section

    if _is_tree_file(name):
        from ..tree.treefile import load_tree_file

        tf = load_tree_file(name, overrides=[f"sensor.{o}" for o in overrides])
        cls = registry().load("sensor", tf.sensor.name)
        options = tf.sensor.options.read(tuple(cls.params))
        name = tf.sensor.name
    else:
        cls = registry().load("sensor", name)
        given = dict(parse_override(o) for o in overrides)
        checked = Section(given, file=None, where="").read(tuple(cls.params))  # unknown keys, types, ranges
        options = {k: checked[k] for k in given}
    report = check_sensor(cls, options, seed=seed, name=name)
    for problem in report.problems:
        click.echo(f"  problem: {problem}")
    if report.problems:
        raise BtSeekError(f"sensor '{name}' failed {len(report.problems)} check(s)")
    click.echo(f"sensor '{name}' conforms ({', '.join(report.checked)})")


@cli.command("check-behaviour")
@click.argument("name")
@click.argument("tree", type=TreePath(), required=False)
@debug_option
def check_behaviour_cmd(name: str, tree: Path | None) -> None:
    """Check the installed behaviour NAME: its batch and C forms against its py_trees reference, tick by tick, on
    scripted and random perception (pre-emption, missing and NaN readings, long runs), in TREE or a tree made for
    it; bt_seek.check_behaviour is the same from Python."""
    from ..run.behaviour_check import check_behaviour

    report = check_behaviour(name, tree)
    for problem in report.problems:
        click.echo(f"  problem: {problem}")
    if report.problems:
        raise BtSeekError(f"behaviour '{name}' failed {len(report.problems)} check(s)")
    others = [f for f in report.forms if f != "reference"]
    said = (f"its {' and '.join(others)} form{'s agree' if len(others) > 1 else ' agrees'} with the reference" if others
            else "it has its reference form only: nothing to compare")
    click.echo(f"{name}: {said}")
    for line in report.checked:
        click.echo(f"  checked: {line}")


@cli.command("trees")
@debug_option
def trees_() -> None:
    """List the built-in trees, parameter files and scenarios (bt-seek run NAME, --params NAME, --scenario NAME)."""
    from ..library import SHIPPED, listing

    titles = {"tree": "Trees (bt-seek run NAME; NAME.xml is its XML twin where there is one):",
              "params": "Parameter files (--params NAME):", "scenario": "Scenarios (--scenario NAME):"}
    shown = None
    for section, name, desc in listing():
        if section != shown:
            click.echo(titles[section])
            shown = section
        click.echo(f"  {name:<26} {desc}")
    click.echo(f"(in {SHIPPED}; bt-seek init DIR copies one to edit)")


@cli.command("init")
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
@click.option("--from", "source", default="heat", show_default=True, type=TreePath(),
              help="The built-in tree (or a tree file) to start from.")
@click.option("--force", is_flag=True, help="Replace a tree file of that name in FOLDER/trees.")
@debug_option
def init(folder: Path, source: Path, force: bool) -> None:
    """Start a folder of your own trees: copy a built-in tree to FOLDER/trees/ for editing."""
    from ..files import write_atomic

    target = folder / "trees" / source.name
    if target.exists() and not force:
        raise BtSeekError(f"{target}: exists; choose another folder or pass --force")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(target, source.read_bytes())
    except OSError as exc:
        raise BtSeekError(f"cannot write {target}: {exc.strerror or exc}") from None
    click.echo(f"wrote {target} (a copy of {source})")
    click.echo(f"next: cd {folder} && bt-seek validate trees/{source.name} && bt-seek run trees/{source.name}")


@cli.command("list")
@click.option("--params", "show_params", is_flag=True, help="Show each plugin's parameters.")
@debug_option
def list_(show_params: bool) -> None:
    """List the worlds, sensors and behaviours found through entry points, and the control nodes."""
    from ..tree.nodes import ALIASES, CONTROL_NODES
    from ..contracts.registry import registry
    from ..tree.treefile import CORE_PARAMS, RUN_PARAMS

    reg = registry()
    for kind, title in (("world", "Worlds"), ("sensor", "Sensors"), ("behaviour", "Behaviours")):
        click.echo(f"{title} (entry points {'bt_seek.' + kind + 's'}):")
        for info in reg.info(kind):
            try:
                obj = reg.load(kind, info.name)
                desc = obj.description or (obj.__doc__ or "").strip().splitlines()[0]
                extra = f" [{obj.units}, {obj.rate_hz:g} Hz]" if kind == "sensor" else ""
            except BtSeekError as exc:
                obj, desc, extra = None, f"BROKEN: {exc}", ""
            click.echo(f"  {info.name:<16} {desc}{extra}  ({info.distribution})")
            if show_params and obj is not None:
                for p in obj.params:
                    click.echo(f"      {p.describe()}")
                for p in getattr(obj, "scenario_params", ()):
                    click.echo(f"      scenario.{p.describe()}")
    click.echo("Control nodes (py_trees composites and decorators):")
    for node in CONTROL_NODES.values():
        alias = [a for a, t in ALIASES.items() if t == node.type]
        names = node.type + (f" (= {', '.join(alias)})" if alias else "")
        click.echo(f"  {names:<16} {node.kind}: {node.description}")
        if show_params:
            for p in node.params:
                click.echo(f"      {p.describe()}")
    if show_params:
        click.echo("Run settings (run:):")
        for p in RUN_PARAMS:
            click.echo(f"      {p.describe()}")
        click.echo("Core parameters (parameters:):")
        for p in CORE_PARAMS:
            click.echo(f"      {p.describe()}")


if __name__ == "__main__":  # pragma: no cover
    main()
