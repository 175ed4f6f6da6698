"""Paths a command will write: checked before any work, so that a bad one is bad input (exit 2)."""

from __future__ import annotations

from pathlib import Path

from ..errors import PipelineError


def writable_new_file(path: Path, option: str) -> None:
    """Refuse an existing file, or a path where no file can be made (a missing or read-only folder, a
    path under a file, a kernel pseudo-filesystem): bad input, exit 2. The check creates the file
    exclusively and removes it again, so it answers for the file system, not for the permissions alone."""
    if path.exists():
        raise PipelineError(f"{option} {path} exists; refusing to overwrite it")
    try:
        with open(path, "xb"):
            pass
        path.unlink()
    except OSError as exc:
        raise PipelineError(f"{option} {path}: cannot write a file there ({exc.strerror})") from None


def out_taken(out: Path) -> PipelineError:
    """The error for an ``--out`` that already holds something."""
    return PipelineError(f"--out {out} exists and is not an empty directory; refusing to touch it")


def check_out_free(out: Path) -> None:
    """Refuse at once an ``--out`` that already holds something (a file, or a folder with anything in
    it), before any process starts; the run's own claim on it (creating it) is still the atomic test."""
    if out.exists() and not (out.is_dir() and not any(out.iterdir())):
        raise out_taken(out)
