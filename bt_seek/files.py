"""Files written whole or not at all: the one way bt-seek writes what it keeps (records, exports, sweeps, caches).

Below every layer that writes (``run``, ``engines``, ``sweep``, ``cli``), so that none of them imports another
for it; ``bt_seek.write_atomic`` is the public name.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import BtSeekError


def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write ``text`` (or bytes) to ``path`` whole or not at all: a uniquely named temporary file beside
    it, flushed to disk, then renamed into place (two writers never share the temporary file; the last
    one wins)."""
    import tempfile

    data = text.encode("utf-8") if isinstance(text, str) else text
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o666 & ~_UMASK)  # as open() would have made it (mkstemp makes 0600)
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_folder(folder: Path, files: dict[str, str], what: str = "") -> None:
    """Write ``files`` (relative path -> text) as the folder ``folder``, whole or not at all: into a temporary
    folder beside it, then renamed into place; a folder already there (the caller has said it may go) is
    moved aside first and removed after. ``what`` prefixes the error messages (``-o DIR``)."""
    import shutil
    import tempfile

    where = what or str(folder)
    parent = folder.resolve().parent
    if not parent.is_dir():
        raise BtSeekError(f"{where}: its parent folder {parent} does not exist")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=parent))
    except OSError as exc:
        raise BtSeekError(f"{where}: cannot write there ({exc.strerror or exc})") from None
    try:
        for rel, text in files.items():
            path = tmp / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
        os.chmod(tmp, 0o777 & ~_UMASK)  # as mkdir would have made it (mkdtemp makes 0700)
        old = None
        if folder.exists() or folder.is_symlink():
            old = Path(tempfile.mkdtemp(prefix=f".{folder.name}.old.", dir=parent))
            os.replace(folder, old / "previous")
        os.replace(tmp, folder)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise BtSeekError(f"{where}: cannot write there ({exc.strerror or exc})") from None
