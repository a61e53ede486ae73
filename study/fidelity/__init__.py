"""The fidelity ledger of the platform against its five source papers: what is reproduced,
what holds by construction, what the papers contradict, and what cannot be compared
(:mod:`study.fidelity.ledger` for the entries and kinds, :mod:`study.fidelity.measures` for
what recomputes each simulated value, ``study fidelity`` to print it)."""

from __future__ import annotations

from typing import Sequence

from study.fidelity.ledger import KINDS, Entry, LedgerRow, Paper, evaluate, ledger_markdown, papers
from study.fidelity.runs import ShippedRuns

__all__ = ["KINDS", "Entry", "LedgerRow", "Paper", "ShippedRuns", "compute_ledger",
           "ledger_markdown", "papers"]


def compute_ledger(selected: Sequence[Paper], runs: ShippedRuns) -> list[LedgerRow]:
    """Recompute every entry of ``selected`` (the shipped protocols run through ``runs`` as
    their measures need them)."""
    from study.fidelity.measures import MEASURES, Context

    context = Context(runs)
    return evaluate(selected, lambda e: MEASURES[e.measure](context, **e.args))
