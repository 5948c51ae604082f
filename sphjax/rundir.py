"""Run folders: where a command writes, checked before anything is computed, and replaced only
when sphjax wrote them.

A folder that sphjax writes holds a marker file (:data:`MARKER`); ``--force`` replaces a folder
only if it holds one, so a user's own folder (or the working folder) is never emptied.  The
output path is checked (not a file, its parent writable) and the run is written into a hidden
sibling first and moved into place at the end, so that a failure leaves no partial folder and
nothing of the previous run is lost before the new one is complete.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

from sphjax.errors import ConfigError

MARKER = ".sphjax-run"            # JSON {"kind": ..., "created": ..., "version": ...}


def check_out(out: str | Path | None, force: bool = False, resume: bool = False, kind: str = "run") -> Path:
    """The output folder ``out``, checked before a run starts.

    Raises ConfigError (naming the path) for an empty path, a path that is a file, a folder
    that exists (without ``force`` or ``resume``), a folder that exists and holds no sphjax
    marker (with ``force``: it is not sphjax's to replace), or a parent that cannot be
    created or written.  Creates nothing: the nearest existing ancestor must be a writable
    folder (the folders below it are made when the run starts, see :meth:`RunFolder.create`).
    """
    if out is None or str(out).strip() == "":
        raise ConfigError("--out: the output folder is an empty path; give a folder name")
    if "\x00" in str(out):
        raise ConfigError(f"--out {str(out)!r}: the path holds a NUL character")
    out = Path(out).expanduser()
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} is a file, not a folder; choose another with --out")
    if out.is_dir():
        if resume:
            if not is_run_dir(out):
                raise ConfigError(f"--resume {str(out)!r}: not a folder sphjax wrote (no {MARKER} in it)")
        elif not force:
            raise ConfigError(f"{kind} folder {str(out)!r} already exists; choose another with --out "
                              "or replace it with --force")
        elif not is_run_dir(out):
            raise ConfigError(f"--force: {str(out)!r} holds files that sphjax did not write (no {MARKER} in it); "
                              "it is not replaced: choose another folder with --out")
    elif resume:
        raise ConfigError(f"--resume {str(out)!r}: no such run folder")
    parent = out.resolve().parent
    base = parent
    while not base.exists():
        base = base.parent
    if not base.is_dir():
        raise ConfigError(f"--out {str(out)!r}: {str(base)!r} is a file, so the folder cannot be made below it")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ConfigError(f"--out {str(out)!r}: the folder {str(base)!r} is not writable")
    return out


def is_run_dir(path: Path) -> bool:
    """Whether ``path`` is a folder that sphjax wrote (it holds the marker)."""
    return (Path(path) / MARKER).is_file()


def mark(folder: Path, kind: str) -> None:
    """Write the marker into ``folder``."""
    from sphjax.version import __version__
    (Path(folder) / MARKER).write_text(json.dumps({"kind": kind, "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
                                                   "version": __version__}) + "\n")


def atomic_savez(path: Path, **arrays) -> None:
    """``np.savez`` into a temporary file next to ``path``, then renamed over it (a kill leaves
    either the old file or the new one, never half of one)."""
    import numpy as np
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


class RunFolder:
    """A run's folder while it runs: its frames streamed chunk by chunk into ``frames/``, and a
    checkpoint of the whole carry (particles, neighbour list, observers' records, the frame
    count, the neighbour head-room) every ``every`` frames and when the run is interrupted, so
    that ``--resume`` continues it to the same result.

    Files: ``MARKER``, ``config.yaml``, ``frames/<first frame>.npz`` (the frame records of one
    chunk), ``checkpoint.npz``; at the end ``result.nc`` (and ``impulse.nc``) are written into a
    temporary file and renamed, and ``frames/`` is removed.
    """

    def __init__(self, path: Path, every: int = 1):
        self.path = Path(path)
        self.every = max(int(every), 1)
        self.frames_dir = self.path / "frames"
        self._since = 0
        self.stored = -1                 # the highest frame count whose frames are stored

    # ------------------------------------------------------------ writing
    def create(self, config_text: str) -> None:
        """Start the folder: marker, the resolved config, an empty frames folder (a previous
        sphjax run in the folder, replaced with --force, is removed first)."""
        if self.path.exists():
            if not is_run_dir(self.path):
                raise ConfigError(f"{str(self.path)!r} holds files that sphjax did not write; it is not replaced")
            shutil.rmtree(self.path)
        self.frames_dir.mkdir(parents=True)
        mark(self.path, "run")
        (self.path / "config.yaml").write_text(config_text)

    def add_frames(self, first: int, frames: dict) -> None:
        """Store the host frame records (leading time axis) of frames ``first``, ``first + 1``, ..."""
        atomic_savez(self.frames_dir / f"{first:08d}.npz", **frames)
        self.stored = first + len(frames["time"]) - 1

    def checkpoint(self, done: int, state, nbrs, records, capacity: float, force: bool = False) -> bool:
        """Save the carry after ``done`` frames, every ``every`` frames (or now with ``force``).
        Returns whether it saved."""
        import jax
        import numpy as np
        self._since += 1
        if not force and self._since < self.every:
            return False
        self._since = 0
        leaves = jax.tree.leaves((state, nbrs, records))
        atomic_savez(self.path / "checkpoint.npz", done=np.asarray(done), capacity=np.asarray(capacity),
                     candidate_capacity=np.asarray(nbrs.candidate_capacity),
                     culled=np.asarray(nbrs.wall_index is not None),
                     **{f"leaf_{k:04d}": np.asarray(a) for k, a in enumerate(leaves)})
        return True

    # ------------------------------------------------------------ reading
    def has_checkpoint(self) -> bool:
        return (self.path / "checkpoint.npz").is_file()

    def load_checkpoint(self, state, nbrs, records):
        """(done, state, nbrs, records, capacity) from the checkpoint, with ``state``, ``nbrs``
        and ``records`` the structure (any shapes) to fill."""
        import jax
        import jax.numpy as jnp
        import numpy as np
        with np.load(self.path / "checkpoint.npz") as z:
            leaves = [z[f"leaf_{k:04d}"] for k in range(len([n for n in z.files if n.startswith("leaf_")]))]
            done, capacity, cap_c = int(z["done"]), float(z["capacity"]), int(z["candidate_capacity"])
            culled = bool(z["culled"]) if "culled" in z.files else False
        # the saved list's wall index (a re-allocation may have made or dropped it): its leaves
        nbrs = nbrs.replace(candidate_capacity=cap_c, wall_index=jnp.zeros(1, jnp.int32) if culled else None,
                            wall_count=jnp.zeros((), jnp.int32) if culled else None)
        treedef = jax.tree.structure((state, nbrs, records))
        state, nbrs, records = jax.tree.unflatten(treedef, [jnp.asarray(a) for a in leaves])
        self.stored = done
        return done, state, nbrs, records, capacity

    def frames(self, upto: int) -> list[dict]:
        """The stored frame chunks of the frames before ``upto`` (a newer chunk, written before a
        kill but after the last checkpoint, is dropped)."""
        import numpy as np
        out = []
        for f in sorted(self.frames_dir.glob("*.npz")):
            first = int(f.stem)
            if first >= upto:
                f.unlink()
                continue
            with np.load(f) as z:
                chunk = {k: z[k] for k in z.files}
            keep = min(len(chunk["time"]), upto - first)
            out.append({k: v[:keep] for k, v in chunk.items()})
        return out

    def clean(self) -> None:
        """Remove the streamed frames (they are in result.nc now) and stray temporary files."""
        if self.frames_dir.exists():
            shutil.rmtree(self.frames_dir)
        for f in self.path.glob(".*.part"):
            f.unlink()


class Staging:
    """A hidden sibling folder of ``out`` that a run is written into, marked, and moved into
    place by :meth:`commit` (replacing ``out`` only then, and only if sphjax wrote it); a run
    that fails removes it (:meth:`discard`), so no partial folder is left behind."""

    def __init__(self, out: Path, kind: str = "run"):
        self.out = Path(out)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.", suffix=".part", dir=self.out.parent))
        mark(self.path, kind)

    def commit(self) -> Path:
        if self.out.exists():
            if not is_run_dir(self.out):            # checked before the run; checked again
                raise ConfigError(f"{str(self.out)!r} holds files that sphjax did not write; the run is kept in "
                                  f"{str(self.path)!r}")
            shutil.rmtree(self.out)
        self.path.rename(self.out)
        return self.out

    def discard(self) -> None:
        if self.path.exists():
            shutil.rmtree(self.path)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.discard()
        return False
