"""What ``mission reproduce`` hands an example and what it gets back."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class ExampleContext:
    """What an example gets: where to write its plots, and how to report progress."""

    name: str
    out_dir: Path
    progress: Callable[[str], None]


@dataclass
class ExampleResult:
    """What an example returns: figures for results.json and a section of report.md."""

    figures: dict
    how: dict[str, str]
    report_md: str
    plots: list[Path] = field(default_factory=list)
