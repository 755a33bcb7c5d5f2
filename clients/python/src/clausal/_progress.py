"""Progress bars for the calls that serve a training job.

``tqdm.auto`` draws a widget in Jupyter and text in a terminal. A bar is
drawn by default where someone watches: when stderr is a terminal, or in a
Jupyter (IPython) kernel, whose stderr is not one.
"""

from __future__ import annotations

import sys
from typing import Any

from tqdm.auto import tqdm


def in_kernel() -> bool:
    """Whether this process is an IPython kernel (Jupyter, VS Code, Colab).

    A kernel's shell has a ``kernel``; a terminal IPython's has none (its
    stderr is a terminal). IPython is not imported here: a process that has
    not imported it is no kernel.
    """
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    get_ipython = getattr(ipython, "get_ipython", None)
    shell = get_ipython() if callable(get_ipython) else None
    return getattr(shell, "kernel", None) is not None


def show_progress(progress: bool | None) -> bool:
    """Whether to draw a bar: ``progress`` when given, else whether stderr
    is a terminal or this is a Jupyter kernel."""
    if progress is not None:
        return progress
    isatty = getattr(sys.stderr, "isatty", None)
    return (callable(isatty) and bool(isatty())) or in_kernel()


def progress_bar(progress: bool | None, total: int | None, unit: str,
                 agent_id: str) -> tqdm[Any] | None:
    """A bar of ``total`` ``unit``s for an agent, or ``None`` when none is
    to be drawn (see :func:`show_progress`)."""
    if not show_progress(progress):
        return None
    return tqdm(total=total, unit=unit, desc=f"agent {agent_id}",
                dynamic_ncols=True)
