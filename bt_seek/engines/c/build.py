"""Building an exported tree's C with the machine's compiler, into a library the host loads.

The library is cached by the hash of its sources, the compiler and the flags
(``$XDG_CACHE_HOME/bt-seek/c``, or ``~/.cache/bt-seek/c``; ``BT_SEEK_C_CACHE`` overrides it), so a
tree is compiled once, not once per run or per episode.

The compiler is the first of ``$CC``, ``cc``, ``gcc``, ``clang`` on the PATH, then Zig's bundled clang
(``pip install ziglang``, run as ``python -m ziglang cc``), which needs nothing from the system.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from ...errors import BtSeekError

#: The flags every host build uses: the C the drone gets must build without a warning here too.
FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion")
#: The precisions a host can build: float is what the Cortex-M4F runs; double is the reference's.
REALS = {"float": (), "double": ("-DBT_SEEK_DOUBLE",)}
NO_COMPILER = ("--engine c needs a C compiler and found none (tried $CC, cc, gcc, clang and python -m ziglang): "
               "install one (Debian: apt install gcc) or pip install ziglang")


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


def cache_dir() -> Path:
    """Where built libraries are kept."""
    if os.environ.get("BT_SEEK_C_CACHE"):
        return Path(os.environ["BT_SEEK_C_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "bt-seek" / "c"


def build_library(sources: dict[str, str], real: str = "float", compiler: list[str] | None = None) -> Path:
    """The shared library of an export's ``sources`` (file name -> text), built once and cached.

    Raises:
        BtSeekError: no compiler (the message says what to install), or the C does not build (the
            compiler's first error, which names the C form at fault).
    """
    cc = compiler or find_compiler()
    if cc is None:
        raise BtSeekError(NO_COMPILER)
    flags = (*FLAGS, *REALS[real])
    digest = hashlib.sha256()
    for part in (*cc, *flags, *(f"{k}\0{v}" for k, v in sorted(sources.items()))):
        digest.update(part.encode("utf-8") + b"\0")
    suffix = ".dll" if sys.platform == "win32" else ".so"
    target = cache_dir() / f"bt_seek_{digest.hexdigest()[:24]}_{real}{suffix}"
    if target.exists():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="bt-seek-c-") as tmp:
        folder = Path(tmp)
        for name, text in sources.items():
            (folder / name).write_text(text, encoding="utf-8")
        out = folder / f"lib{suffix}"
        argv = [*cc, *flags, "-o", str(out), *(str(folder / n) for n in sorted(sources) if n.endswith(".c")), "-lm"]
        try:
            proc = subprocess.run(argv, capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise BtSeekError(f"the C compiler ({' '.join(cc)}) could not run: {exc}") from None
        if proc.returncode != 0:
            first = next((line for line in proc.stderr.splitlines() if "error" in line), proc.stderr.strip()[:300])
            raise BtSeekError(f"the tree's C does not build with {' '.join(cc)}: "
                              f"{first.replace(str(folder) + os.sep, '')}")
        staged = target.with_name(target.name + f".{os.getpid()}.tmp")
        shutil.copyfile(out, staged)
        os.replace(staged, target)  # whole or not at all, if two processes build it at once
    return target
