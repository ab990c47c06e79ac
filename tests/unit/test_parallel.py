"""Pieces of work on local processes: results, failures and cancels that leave nothing behind."""

from __future__ import annotations

import multiprocessing
import os
import time

import pytest

from lagesh.analysis.parallel import check_workers, run_pieces
from lagesh.errors import LageshInputError


def square_with_pid(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


def sleepy(x: float) -> float:
    time.sleep(x)
    return x


def failing(x: int) -> int:
    if x == 3:
        raise ValueError("piece 3 failed")
    return x


def test_every_piece_once_in_completion_order_on_other_processes():
    out = dict(run_pieces(square_with_pid, [(k,) for k in range(12)], workers=2))
    assert sorted(out) == list(range(12))
    assert all(v[0] == k * k for k, v in out.items())
    assert os.getpid() not in {pid for _, pid in out.values()}


def test_one_worker_runs_here():
    out = dict(run_pieces(square_with_pid, [(2,), (3,)], workers=1))
    assert {pid for _, pid in out.values()} == {os.getpid()}


def test_a_failing_piece_raises_here():
    with pytest.raises(ValueError, match="piece 3 failed"):
        list(run_pieces(failing, [(k,) for k in range(6)], workers=2))
    assert not multiprocessing.active_children()


def test_closing_early_terminates_the_workers_at_once():
    gen = run_pieces(sleepy, [(0.05,)] + [(30.0,)] * 3, workers=2)
    next(gen)
    t0 = time.perf_counter()
    gen.close()
    assert time.perf_counter() - t0 < 5.0  # not the 30 s the running pieces would take
    assert not multiprocessing.active_children()


@pytest.mark.parametrize("bad", [0, 65, 1.5, True, "2"])
def test_worker_counts_are_checked(bad):
    with pytest.raises(LageshInputError, match="from 1 to 64"):
        check_workers(bad)
