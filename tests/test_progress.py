"""Progress bars: shown in a terminal only unless forced; one global switch."""

import io
import sys

import pytest

from sedflow._progress import show_progress


class _Stream(io.StringIO):
    def __init__(self, tty):
        super().__init__()
        self._tty = tty

    def isatty(self):
        return self._tty


@pytest.mark.parametrize("tty, arg, env, want", [
    (True, None, None, True), (False, None, None, False),   # the default follows the terminal
    (False, True, None, True), (True, False, None, False),  # an explicit argument wins
    (True, True, "0", False), (False, False, "1", True),    # SEDFLOW_PROGRESS wins over both
])
def test_show_progress(monkeypatch, tty, arg, env, want):
    monkeypatch.setattr(sys, "stderr", _Stream(tty))
    monkeypatch.delitem(sys.modules, "ipykernel", raising=False)
    if env is None:
        monkeypatch.delenv("SEDFLOW_PROGRESS", raising=False)
    else:
        monkeypatch.setenv("SEDFLOW_PROGRESS", env)
    assert show_progress(arg) is want


def test_quiet_flag_sets_the_switch(monkeypatch, tmp_path):
    from sedflow.cli import main

    monkeypatch.delenv("SEDFLOW_PROGRESS", raising=False)
    main(["--quiet", "validate", "configs/quick.yaml"])
    import os

    assert os.environ["SEDFLOW_PROGRESS"] == "0"
    monkeypatch.delenv("SEDFLOW_PROGRESS", raising=False)
