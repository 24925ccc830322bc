"""Building an exported tree's C with the machine's compiler, into a library the host loads.

The library is cached by the hash of its sources, the compiler's identity (its resolved path and its
``--version``) and the flags (``$XDG_CACHE_HOME/bt-seek/c``, or ``~/.cache/bt-seek/c``;
``BT_SEEK_C_CACHE`` overrides it), so a tree is compiled once, not once per run or per episode.

A cached library is code this process will run, so the cache is trusted only as far as it must be:
the folder is created 0700 and refused when it is not the user's own or when others may write to it;
a library is staged in an exclusive temporary file (never through a link planted at a predictable
name) and stored beside its sha256, which is checked before every load. A library that fails the
check, or fails to load, is removed and built again, once.

The compiler is the first of ``$CC``, ``cc``, ``gcc``, ``clang`` on the PATH, then Zig's bundled clang
(the ``ziglang`` wheel, a dependency of bt-seek, run as ``python -m ziglang cc``), which needs nothing from the
system. It
is given :data:`COMPILE_TIMEOUT_S` (``BT_SEEK_CC_TIMEOUT`` overrides it).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shlex
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from ...errors import BtSeekError

#: The flags every host build uses: the C the drone gets must build without a warning here too.
FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion")
#: The precisions a host can build: float is what the Cortex-M4F runs; double is the reference's.
REALS = {"float": (), "double": ("-DBT_SEEK_DOUBLE",)}
NO_COMPILER = ("--engine c needs a C compiler and found none (tried $CC, cc, gcc, clang and python -m ziglang): "
               "install one (Debian: apt install gcc) or pip install ziglang")
#: How long one build may take (s). A tree builds in about a second; Zig's first run fills its own cache.
COMPILE_TIMEOUT_S = 120.0
#: What a cached library must export to be loaded.
REQUIRED_SYMBOLS = ("bt_seek_sizeof",)


def find_compiler() -> list[str] | None:
    """The command that runs a C compiler here, or ``None``."""
    env = os.environ.get("CC")
    if env:
        argv = shlex.split(env)
        if argv and shutil.which(argv[0]):
            return argv
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return [name]
    try:
        import ziglang  # noqa: F401
    except ImportError:
        return None
    return [sys.executable, "-m", "ziglang", "cc"]


@functools.lru_cache(maxsize=8)
def compiler_identity(cc: tuple[str, ...]) -> str:
    """What makes one compiler another: its resolved path and what its ``--version`` prints (a compiler
    replaced or upgraded under the same command line gets new libraries)."""
    path = shutil.which(cc[0]) or cc[0]
    try:
        real = os.path.realpath(path)
        st = os.stat(real)
        where = f"{real}:{st.st_size}:{st.st_mtime_ns}"
    except OSError:
        where = path
    try:
        proc = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30,
                              stdin=subprocess.DEVNULL)
        version = (proc.stdout or proc.stderr).strip()[:2000]
    except (OSError, subprocess.SubprocessError):
        version = "?"
    return f"{where}\n{version}"


def cache_dir() -> Path:
    """Where built libraries are kept (not yet checked: :func:`trusted_cache` checks it).

    Raises:
        BtSeekError: ``BT_SEEK_C_CACHE`` is set to the empty string.
    """
    if "BT_SEEK_C_CACHE" in os.environ:
        value = os.environ["BT_SEEK_C_CACHE"]
        if not value.strip():
            raise BtSeekError("BT_SEEK_C_CACHE is set but empty: give it a folder, or unset it for the default "
                              "(~/.cache/bt-seek/c)")
        return Path(value)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "bt-seek" / "c"


def _where() -> str:
    return "BT_SEEK_C_CACHE" if os.environ.get("BT_SEEK_C_CACHE") else "the C library cache"


def trusted_cache() -> Path:
    """The cache folder, created 0700 if need be, and checked: a folder (not a link), the user's own and
    writable by nobody else, since bt-seek runs the code it finds there.

    Raises:
        BtSeekError: it cannot be made, or it is not to be trusted (the message names the variable).
    """
    folder = cache_dir()
    name = f"{_where()} {folder}"
    try:
        if not folder.is_symlink() and not folder.exists():
            folder.parent.mkdir(parents=True, exist_ok=True)
            try:
                folder.mkdir(mode=0o700)
            except FileExistsError:
                pass
        st = os.lstat(folder)
    except OSError as exc:
        raise BtSeekError(f"{name}: cannot make the folder: {exc.strerror or exc}") from None
    if stat.S_ISLNK(st.st_mode):
        raise BtSeekError(f"{name}: is a symbolic link; bt-seek loads code from this folder, so it must be a real "
                          "folder of yours")
    if not stat.S_ISDIR(st.st_mode):
        raise BtSeekError(f"{name}: is not a folder")
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise BtSeekError(f"{name}: is owned by uid {st.st_uid}, not by you (uid {os.getuid()}); bt-seek loads code "
                          "from this folder, so it must be yours: choose another")
    if st.st_mode & 0o022:
        raise BtSeekError(f"{name}: others may write to it (mode {stat.S_IMODE(st.st_mode):04o}); bt-seek loads "
                          f"code from this folder: chmod 700 {folder}, or choose another")
    return folder


def _own_bytes(path: Path, most: int) -> bytes | None:
    """At most ``most`` bytes of ``path`` when it is a regular file (not a link) of the user's own that nobody
    else may write, else ``None``."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        if (not stat.S_ISREG(st.st_mode) or st.st_mode & 0o022
                or (hasattr(os, "getuid") and st.st_uid != os.getuid()) or st.st_size > most):
            return None
        with os.fdopen(os.dup(fd), "rb") as fh:
            return fh.read(most)
    finally:
        os.close(fd)


#: The largest library the cache takes (a tree's is tens of kilobytes).
MAX_LIBRARY_BYTES = 256 << 20


def _stored(target: Path) -> bool:
    """A library at ``target`` whose content is the one whose sha256 is stored beside it."""
    data = _own_bytes(target, MAX_LIBRARY_BYTES)
    recorded = _own_bytes(target.with_name(target.name + ".sha256"), 200)
    return (data is not None and recorded is not None
            and recorded.decode("ascii", "replace").strip() == hashlib.sha256(data).hexdigest())


def _remove(target: Path) -> None:
    for p in (target, target.with_name(target.name + ".sha256")):
        try:
            os.unlink(p)
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise BtSeekError(f"{_where()} {p.parent}: cannot remove a bad library {p.name}: {exc.strerror}") from None


def _stage(folder: Path, data: bytes, final: Path | None) -> str:
    """Write ``data`` to ``final`` through an exclusive temporary file (0600) renamed into place; with no ``final``,
    the temporary file is left for the caller to rename (its path is returned)."""
    fd, tmp = tempfile.mkstemp(prefix=".stage-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if final is not None:
            os.replace(tmp, final)
        return tmp
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def library_path(sources: dict[str, str], real: str, cc: list[str]) -> Path:
    """Where the library of ``sources`` built by ``cc`` in precision ``real`` is kept."""
    flags = (*FLAGS, *REALS[real])
    digest = hashlib.sha256()
    for part in (*cc, compiler_identity(tuple(cc)), *flags, *(f"{k}\0{v}" for k, v in sorted(sources.items()))):
        digest.update(part.encode("utf-8") + b"\0")
    suffix = ".dll" if sys.platform == "win32" else ".so"
    return trusted_cache() / f"bt_seek_{digest.hexdigest()[:24]}_{real}{suffix}"


def _timeout() -> float:
    raw = os.environ.get("BT_SEEK_CC_TIMEOUT", "")
    try:
        value = float(raw) if raw else COMPILE_TIMEOUT_S
    except ValueError:
        raise BtSeekError(f"BT_SEEK_CC_TIMEOUT={raw!r} is not a number of seconds") from None
    if not 0 < value <= 3600:
        raise BtSeekError(f"BT_SEEK_CC_TIMEOUT={raw!r}: give a number of seconds from 0 to 3600")
    return value


def _compile(sources: dict[str, str], real: str, cc: list[str], target: Path) -> None:
    flags = (*FLAGS, *REALS[real])
    shown = " ".join(cc)
    with tempfile.TemporaryDirectory(prefix="bt-seek-c-") as tmp:
        folder = Path(tmp)
        for name, text in sources.items():
            (folder / name).write_text(text, encoding="utf-8")
        out = folder / ("lib" + target.suffix)
        argv = [*cc, *flags, "-o", str(out), *(str(folder / n) for n in sorted(sources) if n.endswith(".c")), "-lm"]
        limit = _timeout()
        try:
            proc = subprocess.run(argv, capture_output=True, text=True, timeout=limit, stdin=subprocess.DEVNULL,
                                  cwd=folder)
        except subprocess.TimeoutExpired:
            raise BtSeekError(f"the C compiler ({shown}) did not finish in {limit:g} s; it was stopped "
                              "(BT_SEEK_CC_TIMEOUT sets the limit)") from None
        except OSError as exc:
            raise BtSeekError(f"the C compiler ({shown}) could not run: {exc.strerror or exc}") from None
        if proc.returncode != 0:
            text = (proc.stderr or proc.stdout).replace(str(folder) + os.sep, "")
            first = next((line for line in text.splitlines() if "error" in line), text.strip()[:300])
            first = " ".join(first.split())
            if not first:
                first = f"it exited with status {proc.returncode} and printed nothing"
            raise BtSeekError(f"the tree's C does not build with {shown}: {first}")
        try:
            data = out.read_bytes()
        except OSError:
            raise BtSeekError(f"the C compiler ({shown}) exited with status 0 but wrote no library; is $CC a C "
                              "compiler?") from None
        if not data:
            raise BtSeekError(f"the C compiler ({shown}) wrote an empty library; is $CC a C compiler?")
    # the digest staged first under a name of this process's own, the library renamed into place, then the digest:
    # two processes building the same library at once (test workers, two sweeps) never share a temporary file
    digest = _stage(target.parent, hashlib.sha256(data).hexdigest().encode("ascii") + b"\n", None)
    try:
        _stage(target.parent, data, target)
        os.replace(digest, target.with_name(target.name + ".sha256"))
    except BaseException:
        Path(digest).unlink(missing_ok=True)
        raise


def build_library(sources: dict[str, str], real: str = "float", compiler: list[str] | None = None) -> Path:
    """The shared library of an export's ``sources`` (file name -> text), built once and cached, its content
    checked against its stored sha256.

    Raises:
        BtSeekError: no compiler (the message says what to install), an untrusted cache folder, or the C does not
            build (the compiler's first error, which names the C form at fault).
    """
    cc = compiler or find_compiler()
    if cc is None:
        raise BtSeekError(NO_COMPILER)
    target = library_path(sources, real, cc)
    if _stored(target):
        return target
    _remove(target)
    _compile(sources, real, cc, target)
    return target


def load_library(sources: dict[str, str], real: str = "float", compiler: list[str] | None = None) -> tuple[Any, Path]:
    """The loaded library (ctypes) of ``sources`` and its path: built or taken from the cache, checked, loaded; a cached one
    that will not load, or lacks a symbol, is removed and built again once.

    Raises:
        BtSeekError: as :func:`build_library`, or a library that still fails to load once rebuilt.
    """
    last = ""
    for attempt in range(2):
        path = build_library(sources, real, compiler)
        try:
            lib = ctypes.CDLL(str(path))
            for symbol in REQUIRED_SYMBOLS:
                getattr(lib, symbol)
            return lib, path
        except (OSError, AttributeError) as exc:
            last = " ".join(str(exc).split())[:200]
            if attempt == 0:
                _remove(path)
    raise BtSeekError(f"the tree's C library {path.name} does not load once rebuilt: {last}")
