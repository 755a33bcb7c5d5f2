"""When a progress bar is drawn: terminals, Jupyter kernels, and the
``progress`` argument (no server)."""

from __future__ import annotations

import io
import sys
import types
from typing import Any

import pytest
from tqdm.auto import tqdm

from clausal._progress import in_kernel, progress_bar, show_progress


class Stderr(io.StringIO):
    """A stderr that is, or is not, a terminal."""

    def __init__(self, tty: bool) -> None:
        super().__init__()
        self.tty = tty

    def isatty(self) -> bool:
        return self.tty


class Shell:
    """An IPython shell: a kernel's has a ``kernel``, a terminal's none."""

    def __init__(self, kernel: Any) -> None:
        if kernel is not None:
            self.kernel = kernel


def fake_ipython(monkeypatch: pytest.MonkeyPatch, shell: Shell | None) -> None:
    module = types.ModuleType("IPython")
    setattr(module, "get_ipython", lambda: shell)
    monkeypatch.setitem(sys.modules, "IPython", module)


@pytest.fixture(autouse=True)
def no_ipython(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test starts outside IPython."""
    monkeypatch.delitem(sys.modules, "IPython", raising=False)


@pytest.mark.parametrize("tty", [True, False])
def test_an_explicit_choice_wins(
    monkeypatch: pytest.MonkeyPatch, tty: bool
) -> None:
    monkeypatch.setattr(sys, "stderr", Stderr(tty))
    fake_ipython(monkeypatch, Shell(kernel=object()))
    assert show_progress(True) is True
    assert show_progress(False) is False


@pytest.mark.parametrize("tty", [True, False])
def test_by_default_a_terminal_shows_it(
    monkeypatch: pytest.MonkeyPatch, tty: bool
) -> None:
    monkeypatch.setattr(sys, "stderr", Stderr(tty))
    assert show_progress(None) is tty


def test_by_default_a_jupyter_kernel_shows_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(sys, "stderr", Stderr(False))  # a kernel's is a pipe
    fake_ipython(monkeypatch, Shell(kernel=object()))
    assert in_kernel() and show_progress(None)


@pytest.mark.parametrize(
    "shell", [None, Shell(kernel=None)], ids=["no shell", "terminal shell"]
)
def test_ipython_without_a_kernel_is_no_notebook(
    monkeypatch: pytest.MonkeyPatch, shell: Shell | None
) -> None:
    """IPython imported by a script, or a terminal IPython whose stderr is
    redirected: no kernel, no bar."""
    monkeypatch.setattr(sys, "stderr", Stderr(False))
    fake_ipython(monkeypatch, shell)
    assert not in_kernel() and not show_progress(None)


def test_no_stderr_at_all(monkeypatch: pytest.MonkeyPatch) -> None:
    """pythonw and some services run with ``sys.stderr`` set to None."""
    monkeypatch.setattr(sys, "stderr", None)
    assert show_progress(None) is False


def test_the_bar_is_tqdm_auto(monkeypatch: pytest.MonkeyPatch) -> None:
    out = Stderr(False)
    monkeypatch.setattr(sys, "stderr", out)
    assert progress_bar(None, 10, "step", "a1") is None
    bar = progress_bar(True, 10, "step", "a1")
    assert isinstance(bar, tqdm)
    bar.update(10)
    bar.close()
    assert "agent a1" in out.getvalue() and "10/10" in out.getvalue()
