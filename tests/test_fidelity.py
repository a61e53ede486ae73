"""The fidelity ledger (``study fidelity``): its entries are well formed, its kinds follow
their rules, the README quotes it as stored, and recomputing it moves no value."""

from __future__ import annotations

import inspect
import json
from pathlib import Path

import pytest

from study.cli import main
from study.fidelity import KINDS, LedgerRow, ShippedRuns, compute_ledger, ledger_markdown, papers
from study.fidelity.ledger import Agreement, Entry
from study.fidelity.measures import MEASURES

REPO = Path(__file__).resolve().parents[1]


def _entry(**fields) -> Entry:
    base = {"id": "009.x", "what": "w", "source": "s", "published": 10.0, "published_text": "10",
            "measure": "m", "basis": "held_out", "why": "y"}
    return Entry(**{**base, **fields})


def test_every_paper_is_in_the_ledger_with_valid_entries():
    ledger = papers()
    assert [p.paper[:3] for p in ledger] == ["000", "001", "002", "003", "004"]
    for paper in ledger:
        for e in paper.entries:
            assert e.measure in MEASURES, e.id
            # the stored arguments are the measure's (a typo would fail only when computed)
            inspect.signature(MEASURES[e.measure]).bind(None, **e.args)
            assert e.simulated is not None, f"{e.id}: no stored value (study fidelity --update)"
            assert e.why and e.source


def test_agreement_rules():
    assert Agreement(within=1.5).holds(14.0, 10.0) and not Agreement(within=1.5).holds(16.0, 10.0)
    assert Agreement(within=1.5).holds(6.7, 10.0) and not Agreement(within=1.5).holds(6.6, 10.0)
    assert Agreement(below=0.05).holds(0.049, 0.3) and not Agreement(below=0.05).holds(0.05, 0.3)
    assert Agreement(above=0.5).holds(8.0, True) and not Agreement(above=0.5).holds(0.0, True)
    assert Agreement().holds(False, False) and not Agreement().holds(True, False)
    assert not Agreement().holds(1.0, True)  # a number is no claim
    assert not Agreement(within=2.0).holds(float("nan"), 1.0)
    with pytest.raises(ValueError):
        Agreement(within=1.5, below=1.0)


def test_a_value_at_the_rules_edge_is_marginal():
    """Within 2 % of the factor (either side, either way) or of the threshold: marginal, so
    that no verdict turns on the last digits (004's Y object cell, 1.4997 times, is one)."""
    rule = Agreement(within=1.5)
    assert rule.marginal(14.997, 10.0) and rule.marginal(15.2, 10.0)
    assert rule.marginal(10.0 / 1.5, 10.0) and rule.marginal(-14.99, -10.0)
    assert not rule.marginal(14.5, 10.0) and not rule.marginal(15.5, 10.0)
    assert Agreement(below=0.05).marginal(0.0495, 0.3) and not Agreement(below=0.05).marginal(
        0.044, 0.3)
    assert not Agreement().marginal(True, True) and not rule.marginal(float("nan"), 1.0)
    assert Agreement(within=1.5, margin=0.0).marginal(15.0, 10.0)  # only the edge itself
    assert not Agreement(within=1.5, margin=0.0).marginal(14.99, 10.0)


def test_kinds_follow_the_basis_and_the_agreement():
    def kind(simulated, **fields):
        return LedgerRow(_entry(**fields), "009_0.txt", simulated).kind

    assert kind(12.0) == "held-out" and kind(30.0) == "contradicted"
    assert kind(14.99) == "marginal" and kind(14.99, basis="by_construction") == "by construction"
    assert kind(30.0, basis="by_construction") == "by construction"
    assert kind(12.0, basis="not_comparable") == "not comparable"
    assert set(KINDS) == {"held-out", "by construction", "contradicted", "marginal",
                          "not comparable"}
    assert LedgerRow(_entry(), "p", 15.0).ratio == 1.5
    assert LedgerRow(_entry(agree={"below": 20.0}), "p", 15.0).ratio is None  # a threshold


def test_a_value_counts_as_moved_beyond_its_tolerance():
    stored = _entry(simulated=1.0, tolerance=1e-3)
    assert not LedgerRow(stored, "p", 1.0009).moved() and LedgerRow(stored, "p", 1.0011).moved()
    assert LedgerRow(_entry(), "p", 1.0).moved()  # nothing stored
    assert LedgerRow(_entry(published=True, simulated=True), "p", False).moved()
    assert not LedgerRow(_entry(published=True, simulated=True), "p", True).moved()


def test_the_readme_quotes_the_ledger_as_stored():
    rows = [LedgerRow(e, p.paper, e.simulated) for p in papers() for e in p.entries]
    assert ledger_markdown(rows) in (REPO / "README.md").read_text(encoding="utf-8")


def test_the_cheap_entries_recomputed_have_not_moved(tmp_path):
    """000, 002 and 003's joint limits and elbow: no run needed."""
    cheap = {"wall_passive_000", "coupling_meets_eq12_000", "published_coupling_gamma_000",
             "no_force_gamma_000", "velocity_coupling_gamma_000", "integrator_floor_000",
             "switching_bounded_002", "missed_switches_002",
             "joint_limit_003", "elbow_zwidth_003"}
    selected = [p.model_copy(update={"entries": tuple(e for e in p.entries if e.measure in cheap)})
                for p in papers()]
    runs = ShippedRuns(REPO / "protocols", tmp_path / "runs")
    rows = compute_ledger([p for p in selected if p.entries], runs)
    assert len(rows) == 19 and not list((tmp_path / "runs").glob("*"))  # no protocol was run
    assert [r.entry.id for r in rows if r.moved()] == []
    kinds = {r.entry.id: r.kind for r in rows}
    assert kinds["000.gamma_published"] == "not comparable"
    assert kinds["003.joint_limit.joint4"] == "by construction"
    assert kinds["002.guarded_switches_carried"] == "held-out"


def test_switching_every_100_ms_is_bounded_without_the_guard():
    """The caveat of the ledger's 002.missed_100ms: the check does not discriminate the guard."""
    from study.stability import simulate_switched_environments

    assert simulate_switched_environments("none", "skip", 0.1).max_norm < 100.0
    assert not simulate_switched_environments("none", "skip", None).max_norm < 100.0


@pytest.mark.reproduction
@pytest.mark.xdist_group("shipped_runs")
def test_the_whole_ledger_recomputed_moves_no_value(shipped_runs):
    """Every entry recomputed from the shipped protocols' runs equals its stored value (a
    model change that moves a figure fails here until the ledger is written again with
    ``study fidelity --update``, and the README with it)."""
    rows = compute_ledger(papers(), shipped_runs)
    moved = [(r.entry.id, r.simulated, r.entry.simulated) for r in rows if r.moved()]
    assert moved == []


def test_the_command_prints_json_and_refuses_unknown_names(tmp_path, capsys):
    assert main(["fidelity", "--paper", "002", "--json", "--runs", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [e["id"] for e in out["entries"]] == [e.id for e in papers()[2].entries]
    kinds = {e["id"]: e["kind"] for e in out["entries"]}
    assert out["moved"] == [] and kinds.pop("002.port_switches_carried") == "contradicted"
    assert set(kinds.values()) == {"held-out"}  # 002's storage read as each regime's Lyapunov
    assert main(["fidelity", "--paper", "009"]) == 2
    assert "--paper 009" in capsys.readouterr().err
    assert main(["fidelity", "--only", "003.nothing"]) == 2
    assert main(["fidelity", "--only", "000.gamma_published", "--markdown"]) == 0
    assert "| `000.gamma_published` |" in capsys.readouterr().out


def test_a_kept_folder_holding_something_else_is_refused_not_replaced(tmp_path, capsys):
    kept = tmp_path / "runs"
    (kept / "friction_compensation").mkdir(parents=True)
    (kept / "friction_compensation" / "mine.txt").write_text("a lab's file")
    assert main(["fidelity", "--only", "004.table2.damping_x", "--runs", str(kept)]) == 2
    assert "not a run folder" in capsys.readouterr().err
    assert (kept / "friction_compensation" / "mine.txt").read_text() == "a lab's file"
