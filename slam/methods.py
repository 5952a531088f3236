"""The processing methods by name: each turns a Walk into a ProcessResult."""

from __future__ import annotations

from collections.abc import Callable

from slam import paper, smoother
from slam.config import Config
from slam.result import ProcessResult
from slam.walk import Walk

Method = Callable[[Walk, Config], ProcessResult]

METHODS: dict[str, Method] = {
    "paper": paper.run,
    "smoother": smoother.run,
}
DEFAULT_METHOD = "smoother"
