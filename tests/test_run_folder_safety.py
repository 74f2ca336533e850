"""Issue 31: run folders that run no code and lose no training.

The lock that cannot jam, faults that are one line, the run folder's safe (code-free) format, and
resumes that never lose work.  Bad-input rows of the same issue are in tests/test_agents.py
(BAD_INPUTS) and tests/test_bad_input.py (BAD)."""

from __future__ import annotations

import errno
import json
import os
import time

import pytest

from prosthesis_agents.runlock import UNREADABLE_GRACE_S, RunLock
from prosthesis_env.errors import UsageError

# ---- the lock ------------------------------------------------------------------------------------


def _full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_while_the_lock_is_written_leaves_no_lock(tmp_path, monkeypatch):
    lock = RunLock(tmp_path / "train.lock")
    with monkeypatch.context() as m:
        m.setattr(os, "fsync", _full_disk)
        with pytest.raises(UsageError, match="cannot write the lock .*No space left on device; nothing was left"):
            lock.acquire("prosthesis train ...")
    assert os.listdir(tmp_path) == [] and not lock.held
    lock.acquire("prosthesis train ...")  # the disk has room again: nothing jams
    assert json.loads(lock.path.read_text())["pid"] == os.getpid()
    lock.release()
    assert os.listdir(tmp_path) == []


def test_an_unreadable_lock_is_stale_after_a_minute(tmp_path, capsys):
    assert UNREADABLE_GRACE_S == 60.0
    path = tmp_path / "train.lock"
    path.write_bytes(b"")  # what a trainer killed between creating and writing an older lock left
    young = time.time() - 30
    os.utime(path, (young, young))
    with pytest.raises(UsageError, match="being written"):
        RunLock(path).acquire()
    old = time.time() - 61
    os.utime(path, (old, old))
    lock = RunLock(path)
    lock.acquire()
    err = capsys.readouterr().err
    assert "taking over the stale lock" in err and "unreadable for 6" in err, err
    assert json.loads(path.read_text())["pid"] == os.getpid()
    lock.release()
    assert not path.exists()
