"""What every executor of a study provides (`Executor`), and what a worker runs once before its
first call (`Setup`): the names `studies.executor` (local) and `studies.ray_executor` (ray) both
build on, kept here so that neither imports the other (executor.py imports the Ray one only
when it is chosen)."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

# What a worker runs once before its first call: (module-level function, args).
Setup = tuple[Callable[..., Any], tuple]


class Executor(Protocol):
    name: str
    workers: int  # cores the work runs on (known once entered)
    max_chunk: int  # the most trials a sweep puts in one call (chunk_size's cap)

    def __enter__(self) -> Executor: ...

    def __exit__(self, *exc: object) -> None: ...

    def imap_unordered(
        self, fn: Callable[..., Any], calls: Sequence[tuple]
    ) -> Iterator[tuple[int, Any]]: ...

    def notes(self) -> list[str]: ...
