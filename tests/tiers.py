"""How much of each grid or fuzz test a run does: every case in the whole suite, a sample of them
in the fast tier (``-m "not slow"``), so that the edit-test loop keeps a few hundred hostile inputs
and a spread of every grid without the thousands (``tests/conftest.py`` sets ``FULL`` from the
``-m`` expression). The cases come from the same generators and seeds."""

from __future__ import annotations

from collections.abc import Sequence

FULL = True

FAST_SHARE = 20  # the fast tier runs 1/20 of the cases


def cases(full: int, fast: int | None = None) -> int:
    """How many cases to run: ``full`` in the whole suite, ``fast`` (default 1/20, at least 25)
    in the fast tier."""
    if FULL:
        return full
    return min(full, fast if fast is not None else max(full // FAST_SHARE, 25))


def _evenly(total: int, k: int) -> list[int]:
    """``k`` indices into ``total`` items, evenly spaced from the first to the last."""
    return [round(i * (total - 1) / max(k - 1, 1)) for i in range(k)]


def spread(seq: Sequence, fast: int | None = None) -> list:
    """All of ``seq`` in the whole suite; in the fast tier, ``cases(len(seq), fast)`` of its items
    spread evenly over it (so a sample of cuts still spans the whole file)."""
    seq = list(seq)
    n = cases(len(seq), fast)
    if n >= len(seq):
        return seq
    return [seq[i] for i in _evenly(len(seq), n)]


def tiered(values: Sequence, fast: int) -> list:
    """``values`` as ``pytest.param``s for ``parametrize``: ``fast`` of them, spread over the list,
    in the fast tier, the others marked ``slow`` (``-m slow`` runs just those). A tuple is one
    case of several arguments."""
    import pytest

    chosen = set(_evenly(len(values), fast))
    return [pytest.param(*(v if isinstance(v, tuple) else (v,)),
                         marks=() if k in chosen else pytest.mark.slow)
            for k, v in enumerate(values)]


def grid(*axes: Sequence, fast: int) -> list:
    """The product of ``axes``, tiered as ``tiered`` does (``fast`` cases spread over it)."""
    import itertools

    return tiered(list(itertools.product(*axes)), fast)
