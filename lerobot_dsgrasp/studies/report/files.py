"""Report files written whole or not at all: each goes to a hidden sibling first and is moved
over the report only once complete, so a Ctrl-C while reports are written never leaves a
half-written table or PNG in a results folder (the rerun writes them all again)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


@contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """A temporary path to write `path`'s new content to (same suffix, so a figure's format
    is still inferred from it); it replaces `path` when the block ends without an error."""
    tmp = path.with_name(f".{path.stem}.part{path.suffix}")
    try:
        yield tmp
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text(path: Path, text: str) -> Path:
    with replacing(path) as tmp:
        tmp.write_text(text)
    return path


def save_figure(fig: Any, path: Path, dpi: int) -> Path:
    """fig.savefig(path) whole or not at all; the figure is closed either way."""
    import matplotlib.pyplot as plt

    try:
        with replacing(path) as tmp:
            fig.savefig(tmp, dpi=dpi)
    finally:
        plt.close(fig)
    return path
