"""Tests of the friction-study report (study.studies.friction_compensation.report).

The published constants are checked against the text of Tables 2 and 3 of
004_c3ba82d0c61c859a.txt and against the F(1, 9) distribution; the simulated tables against a
pandas groupby and study.stats.rm_anova (itself pinned to statsmodels AnovaRM) computed here on
the same synthetic run folder.
"""

from __future__ import annotations

import itertools
import json
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rich.console import Console
from scipy import stats

from study.errors import DataError, RunFolderError
from study.recording import SessionWriter
from study.run.analysis import analyze_run
from study.stats import rm_anova
from study.stats.publish import format_f
from study.studies.friction_compensation import report
from study.studies.friction_compensation.figures import figure8, figure9
from study.studies.friction_compensation.published import (AXES, COMPONENTS, DVS, EFFECTS,
                                                          FACTORS, PAPER, PAPER_DF,
                                                          PAPER_SIGNIFICANT, PAPER_TABLE2,
                                                          PAPER_TABLE2_PREDOMINANT, PAPER_TABLE3,
                                                          PAPER_TABLE3_TEXT, published)
from study.studies.friction_compensation.report import (build_report, render_report, report_dict,
                                                       report_markdown, write, write_report)
from study.studies.friction_compensation.tables import significant_effects, table2, table3

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
N_PARTICIPANTS = 10
REPETITIONS = 2
CONDITIONS = {  # Table 1 of 004: friction compensation on axes 1-2-3
    "C1": ("off", "off", "off"), "C2": ("on", "off", "off"), "C3": ("off", "on", "off"),
    "C4": ("off", "off", "on"), "C5": ("on", "on", "off"), "C6": ("on", "off", "on"),
    "C7": ("off", "on", "on"), "C8": ("on", "on", "on"),
}
DIST_COLUMNS = [f"dist_{c}_{a}" for c in COMPONENTS for a in AXES]
FORCE_FIELDS = [f"force_{p}_{a}_n" for p in ("hi", "damping", "inertia", "coupling") for a in AXES]
UNSTABLE = ("sub-03", "C8", 2)  # participant, condition, repetition of the one diverged trial

PROTOCOL = textwrap.dedent("""\
    study: friction-compensation
    description: viscous-friction compensation on the first three axes (test fixture)
    seed: 2017
    participants:
      count: 10
    device:
      model: virtuose_6d_positioning
    environment:
      type: pick_and_place
    task:
      type: pick_and_place
    factors:
      mu1: {path: "controller.chain[0].mu[0]", levels: {"off": 0.0, "on": 3.0}}
      mu2: {path: "controller.chain[0].mu[1]", levels: {"off": 0.0, "on": 3.0}}
      mu3: {path: "controller.chain[0].mu[2]", levels: {"off": 0.0, "on": 3.0}}
    repetitions: 2
    trial:
      questions:
        realism:
          text: Did you find the task close to the real one?
          feature: realism
        perceived_load:
          text: How much effort in virtual compared with real (4 same)?
          feature: load
    analysis:
      dvs: [realism, perceived_load]
      within: [mu1, mu2, mu3]
      aggregate: mean
    """)


def make_trials(seed: int = 4) -> pd.DataFrame:
    """trials.csv of a friction run: 10 participants x 8 conditions x 2 repetitions, each
    virtual trial after a reference trial with the real object."""
    rng = np.random.default_rng(seed)
    rows = []
    for s in range(1, N_PARTICIPANTS + 1):
        participant = f"sub-{s:02d}"
        offset = rng.normal(0, 0.8)
        number = 0
        for rep in range(1, REPETITIONS + 1):
            order = list(CONDITIONS)
            rng.shuffle(order)
            for name in order:
                mu1, mu2, mu3 = CONDITIONS[name]
                on = np.array([mu1, mu2, mu3]) == "on"
                base = {"participant": participant, "session": 1, "block": rep,
                        "repetition": rep, "condition": name}
                number += 1
                # The reference trial: no levels, no ratings, its own (large) distances.
                rows.append({**base, "trial": number, "mu1": "", "mu2": "", "mu3": "",
                             "kind": "real", "seed": int(rng.integers(2**32)), "status": "ok",
                             "duration_s": 3.0, "realism": "", "perceived_load": "",
                             **{c: 100.0 for c in DIST_COLUMNS}})
                number += 1
                realism = 3.5 + offset + 1.0 * on[1] - 0.6 * on[0] * on[1] + rng.normal(0, 0.9)
                load = 4.8 - 0.9 * on[0] + rng.normal(0, 0.7)
                dists = {c: float(rng.gamma(4.0, 0.05 + 0.1 * i))
                         for i, c in enumerate(DIST_COLUMNS)}
                status = "unstable" if (participant, name, rep) == UNSTABLE else "ok"
                if status == "unstable":
                    dists = {c: 1e6 for c in DIST_COLUMNS}
                ratings = {"realism": int(np.clip(round(realism), 1, 7)),
                           "perceived_load": int(np.clip(round(load), 1, 7))}
                if status != "ok":
                    ratings = {"realism": "", "perceived_load": ""}
                rows.append({**base, "trial": number, "mu1": mu1, "mu2": mu2, "mu3": mu3,
                             "kind": "virtual", "seed": int(rng.integers(2**32)),
                             "status": status, "duration_s": 4.0, **ratings, **dists})
    return pd.DataFrame(rows)


def first_c8_trial(trials: pd.DataFrame, participant: str = "sub-01") -> int:
    rows = trials[(trials["participant"] == participant) & (trials["kind"] == "virtual")
                  & (trials["condition"] == "C8") & (trials["status"] == "ok")]
    return int(rows["trial"].min())


def write_recording(folder: Path, trials: pd.DataFrame) -> int:
    """sub-01's recording with /arm/state samples of its first C8 trial and of one other."""
    trial = first_c8_trial(trials)
    path = folder / "sub-01" / "sub-01_ses-01.mcap"
    path.parent.mkdir(parents=True)
    t = np.arange(400) / 100.0
    with SessionWriter(path, metadata={"participant": "sub-01", "session": "1"}) as writer:
        writer.add_state_topic("/arm/state", [(f, "N") for f in FORCE_FIELDS])
        for number, start_ns in ((trial - 1, 0), (trial, 10_000_000_000)):
            columns = {}
            for i, (part, axis) in enumerate(itertools.product(
                    ("damping", "inertia", "coupling"), AXES)):
                columns[f"force_{part}_{axis}_n"] = np.sin(t * (i + 1)) * (number + 1)
            for axis in AXES:
                columns[f"force_hi_{axis}_n"] = sum(columns[f"force_{p}_{axis}_n"]
                                                    for p in ("damping", "inertia", "coupling"))
            writer.write_samples("/arm/state", number, start_ns, 10_000_000, columns)
            writer.end_trial()
    return trial


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("friction") / "run"
    folder.mkdir()
    (folder / "protocol.yaml").write_text(PROTOCOL, encoding="utf-8")
    trials = make_trials()
    trials.to_csv(folder / "trials.csv", index=False)
    write_recording(folder, trials)
    return folder


@pytest.fixture(scope="module")
def built(run_folder: Path) -> report.FrictionReport:
    return build_report(run_folder)


def virtual_ok(run_folder: Path) -> pd.DataFrame:
    """The trials the analysis sees, selected here without the module under test."""
    raw = pd.read_csv(run_folder / "trials.csv", dtype={"participant": str})
    return raw[(raw["kind"] == "virtual") & (raw["status"] == "ok")]


# --------------------------------------------------------------------------- the paper


def test_published_values_are_one_table_with_its_source() -> None:
    # The values are data (published.json), read once; their shape is that of Tables 2 and 3.
    data = published()
    assert "004_c3ba82d0c61c859a.txt" in data["source"] == PAPER
    assert [list(PAPER_TABLE3[dv]) for dv in DVS] == [list(EFFECTS)] * 2
    assert {c: list(PAPER_TABLE2[c]) for c in COMPONENTS} == {c: list(AXES) for c in COMPONENTS}
    assert all(isinstance(f, str) and isinstance(p, str)
               for cells in PAPER_TABLE3_TEXT.values() for f, p in cells.values())


def test_paper_table3_consistent_with_f_1_9() -> None:
    # Every printed p is the F(1, 9) tail of an F that rounds to the printed F, to the printed
    # precision of p, except perceived load / mu2 (F 0.008 gives p 0.929-0.933, not 0.936),
    # as the module notes say.
    assert PAPER_DF == (1, 9)
    for dv, effect in itertools.product(DVS, EFFECTS):
        f_text, p_text = PAPER_TABLE3_TEXT[dv][effect]
        f_half = 0.5 * 10.0 ** -len(f_text.split(".")[1])
        p_half = 0.5 * 10.0 ** -len(p_text.split(".")[1])
        low = stats.f.sf(float(f_text) + f_half, *PAPER_DF)
        high = stats.f.sf(float(f_text) - f_half, *PAPER_DF)
        consistent = high >= float(p_text) - p_half and low <= float(p_text) + p_half
        assert consistent == ((dv, effect) != ("perceived_load", "mu2")), (dv, effect, low, high)
    # the effects Table 3 marks significant are exactly those with a printed p below 0.05
    marked = {dv: tuple(e for e in EFFECTS if PAPER_TABLE3[dv][e][1] < 0.05) for dv in DVS}
    assert marked == PAPER_SIGNIFICANT


def test_paper_table2_bold_cells_are_the_smallest_distances() -> None:
    # 004, Table 2: the bold cell of each axis is its smallest distance (the predominant
    # component), as the text around the table explains.
    smallest = {a: min(COMPONENTS, key=lambda c: PAPER_TABLE2[c][a]) for a in AXES}
    assert smallest == PAPER_TABLE2_PREDOMINANT


# --------------------------------------------------------------------------- Table 2


def test_table2_equals_groupby(run_folder: Path, built: report.FrictionReport) -> None:
    data = virtual_ok(run_folder)
    data = data[data["condition"] == "C8"]
    assert len(data) == N_PARTICIPANTS * REPETITIONS - 1  # the unstable trial is out
    expected = data.groupby("condition")[DIST_COLUMNS].agg(["mean", "std", "count"]).loc["C8"]
    t2 = built.table2
    assert list(t2.index) == list(COMPONENTS)
    assert list(t2.columns.get_level_values(0).unique()) == list(AXES)
    for component, axis in itertools.product(COMPONENTS, AXES):
        column = f"dist_{component}_{axis}"
        assert t2.loc[component, (axis, "simulated")] == pytest.approx(
            expected[(column, "mean")], rel=1e-12)
        assert t2.loc[component, (axis, "sd")] == pytest.approx(
            expected[(column, "std")], rel=1e-12)
        assert t2.loc[component, (axis, "n")] == expected[(column, "count")]
        assert t2.loc[component, (axis, "paper")] == PAPER_TABLE2[component][axis]
    assert t2.attrs["n_trials"] == N_PARTICIPANTS * REPETITIONS - 1
    assert t2.attrs["n_participants"] == N_PARTICIPANTS
    assert t2.attrs["condition"] == "C8"


def test_table2_other_condition_and_unknown(built: report.FrictionReport) -> None:
    c1 = table2(built.trials, "C1")
    assert c1.attrs["n_trials"] == N_PARTICIPANTS * REPETITIONS
    with pytest.raises(DataError, match="no trial of condition 'C9'.*C1, C2"):
        table2(built.trials, "C9")


def test_table2_movement_window(built: report.FrictionReport) -> None:
    """Reference: pandas groupby mean of the movement-only columns. A run recorded before they
    existed reports the whole trial's table alone; one with them reports both windows, in
    every format."""
    assert built.table2_movement is None and len(built.tables2) == 1
    assert list(report_dict(built.tables2, built.table3)["table2_windows"]) == ["trial"]
    trials = built.trials.copy()
    for column in DIST_COLUMNS:
        trials[f"{column}_movement"] = trials[column] * 0.5
    movement = table2(trials, window="movement")
    ok = virtual_ok_rows(trials)
    for component, axis in itertools.product(COMPONENTS, AXES):
        assert movement.loc[component, (axis, "simulated")] == pytest.approx(
            ok[f"dist_{component}_{axis}_movement"].mean(), rel=1e-12)
    assert movement.attrs["window"] == "movement"
    with_both = report.FrictionReport(built.folder, trials, built.results, built.table2,
                                      movement, built.table3)
    assert [t.attrs["window"] for t in with_both.tables2] == ["movement", "trial"]  # 004's first
    payload = report_dict(with_both.tables2, built.table3)
    assert list(payload["table2_windows"]) == ["movement", "trial"]
    assert payload["table2"]["window"] == "movement"
    md = report_markdown(with_both.tables2, built.table3)
    assert "components (N), movement and hold" in md and "components (N), movement only" in md
    assert md.index("movement only") < md.index("movement and hold")
    assert "during the task's movement" in md  # 004's reason for the window
    with pytest.raises(DataError, match="no Table 2 distances over the movement only"):
        table2(built.trials, window="movement")
    with pytest.raises(ValueError, match="window must be one of trial, movement"):
        table2(built.trials, window="hold")


def virtual_ok_rows(trials: pd.DataFrame, condition: str = "C8") -> pd.DataFrame:
    return trials[(trials["kind"] == "virtual") & (trials["status"] == "ok")
                  & (trials["condition"] == condition)]


# --------------------------------------------------------------------------- Table 3


def test_table3_equals_rm_anova(run_folder: Path, built: report.FrictionReport) -> None:
    data = virtual_ok(run_folder)
    t3 = built.table3
    assert list(t3.index) == list(DVS)
    assert list(t3.columns.get_level_values(0).unique()) == list(EFFECTS)
    for dv in DVS:
        reference = rm_anova(data, dv=dv, within=list(FACTORS), subject="participant",
                             aggregate="mean")
        by_name = {e.effect: e for e in reference.effects}
        for effect in EFFECTS:
            assert t3.loc[dv, (effect, "F")] == pytest.approx(by_name[effect].F, rel=1e-12)
            assert t3.loc[dv, (effect, "p")] == pytest.approx(by_name[effect].p, rel=1e-12)
            assert (t3.loc[dv, (effect, "df1")], t3.loc[dv, (effect, "df2")]) == (1, 9)
            assert (t3.loc[dv, (effect, "paper_F")], t3.loc[dv, (effect, "paper_p")]) == \
                PAPER_TABLE3[dv][effect]
    assert t3.attrs["n_subjects"] == {"realism": 10, "perceived_load": 10}


def test_table3_any_factor_order(run_folder: Path, built: report.FrictionReport) -> None:
    data = virtual_ok(run_folder)
    shuffled = [rm_anova(data, dv=dv, within=["mu3", "mu1", "mu2"], subject="participant",
                         aggregate="mean") for dv in reversed(DVS)]
    t3 = table3(shuffled)
    for stat in ("F", "p"):
        pd.testing.assert_series_equal(
            t3.xs(stat, axis=1, level="statistic").stack(),
            built.table3.xs(stat, axis=1, level="statistic").stack(), rtol=1e-10)


def test_table3_needs_both_dvs(built: report.FrictionReport) -> None:
    realism_only = [r for r in built.results if r.dv == "realism"]
    with pytest.raises(DataError, match="no perceived_load"):
        table3(realism_only)


def test_significant_effects(built: report.FrictionReport) -> None:
    found = significant_effects(built.table3)
    assert found["realism"]["paper"] == ["mu2", "mu1:mu2"]
    assert found["perceived_load"]["paper"] == ["mu1"]
    for dv in DVS:
        assert found[dv]["simulated"] == [e for e in EFFECTS
                                          if built.table3.loc[dv, (e, "p")] < 0.05]


# --------------------------------------------------------------------------- rendering


def test_rendered_report_has_both(built: report.FrictionReport) -> None:
    console = Console(width=200, record=True, color_system=None)
    console.print(render_report(built.table2, built.table3))
    text = console.export_text()
    t2, t3 = built.table2, built.table3
    assert "0.2672" in text and "4.5983" in text                   # paper, Table 2
    assert f"{t2.loc['damping', ('x', 'simulated')]:.4f}" in text  # simulated, Table 2
    assert "5.25*" in text and "0.048" in text and "0.936" in text  # paper, Table 3
    assert format_f(t3.loc["realism", ("mu2", "F")]) in text
    assert "Realism: significant" in text and "Perceived Load: significant" in text
    assert "in the paper: μ2, μ1 × μ2" in text and "in the paper: μ1 (" in text


def test_markdown_report(built: report.FrictionReport) -> None:
    md = report_markdown(built.table2, built.table3, figures=["figure8.png"])
    assert "| Damping compensation" in md and "**0.2672**" in md and "4.5355" in md
    assert "| Realism            | paper     |" in md
    assert "**5.25**\\*" in md and "0.936" in md and "**8.86**\\*" in md
    f = format_f(built.table3.loc["perceived_load", ("mu1", "F")])
    assert f in md
    assert "df of every F (1, 9)" in md
    assert "![figure8](figure8.png)" in md
    assert md.endswith("\n")


def test_report_dict_is_json(built: report.FrictionReport) -> None:
    payload = json.loads(json.dumps(report_dict(built.table2, built.table3)))
    rows = {(r["dv"], r["effect"]): r for r in payload["table3"]["rows"]}
    assert rows[("realism", "mu2")]["paper_F"] == 5.25
    assert rows[("realism", "mu2")]["paper_significant"] is True
    assert rows[("realism", "mu2")]["df1"] == 1 and rows[("realism", "mu2")]["df2"] == 9
    assert len(payload["table2"]["rows"]) == 9
    assert payload["significant"]["perceived_load"]["paper"] == ["mu1"]


# --------------------------------------------------------------------------- figures


def test_figures_are_png(run_folder: Path, built: report.FrictionReport, tmp_path: Path) -> None:
    fig8 = figure8(run_folder, path=tmp_path / "f8.png")
    fig9 = figure9(built.trials, built.results, tmp_path / "f9.png")
    for path in (fig8, fig9):
        assert path.read_bytes()[:8] == PNG_SIGNATURE
    import matplotlib.image

    assert matplotlib.image.imread(fig9).shape[1] > matplotlib.image.imread(fig9).shape[0]


def test_figure8_errors(run_folder: Path, tmp_path: Path) -> None:
    with pytest.raises(DataError, match="give the participant"):
        figure8(run_folder, trial=3, path=tmp_path / "x.png")
    with pytest.raises(RunFolderError, match="no recording sub-02"):
        figure8(run_folder, participant="sub-02", path=tmp_path / "x.png")
    trials = make_trials()
    other = int(trials[(trials["participant"] == "sub-01") & (trials["kind"] == "virtual")
                       & (trials["condition"] == "C1")]["trial"].max())
    with pytest.raises(DataError, match=f"no samples of trial {other}"):
        figure8(run_folder, participant="sub-01", trial=other, path=tmp_path / "x.png")


# --------------------------------------------------------------------------- the folder


def test_write_report(run_folder: Path) -> None:
    paths = write_report(run_folder)
    assert [p.name for p in paths] == ["report.md", "figure8.png", "figure9.png"]
    assert all(p.parent == run_folder for p in paths)
    md = paths[0].read_text(encoding="utf-8")
    assert "Table 2" in md and "Table 3" in md and "0.048" in md
    assert "![figure9](figure9.png)" in md
    for path in paths[1:]:
        assert path.read_bytes()[:8] == PNG_SIGNATURE
    # The report's analysis is the run's own.
    results = analyze_run(run_folder)
    assert table3(results).equals(build_report(run_folder).table3)


def test_write_returns_the_report_with_its_files(run_folder: Path) -> None:
    """Reference: build_report and write_report, which it runs: the same tables, and the files
    write_report writes."""
    written = write(run_folder)
    assert isinstance(written, report.FrictionReport)
    assert [p.name for p in written.files] == list(report.REPORT_FILES)
    assert all(p.parent == run_folder and p.stat().st_size > 0 for p in written.files)
    assert written.table3.equals(build_report(run_folder).table3)
    assert written.table2.equals(build_report(run_folder).table2)


def test_not_a_friction_run(tmp_path: Path) -> None:
    folder = tmp_path / "wall"
    folder.mkdir()
    pd.DataFrame({"participant": ["sub-01"], "session": [1], "trial": [1],
                  "condition": ["soft"], "status": ["ok"], "stiffness": [3]}).to_csv(
        folder / "trials.csv", index=False)
    with pytest.raises(DataError) as info:
        write_report(folder)
    message = str(info.value)
    assert "trials.csv: not a run of the friction study" in message
    listed = message.split("missing column(s) ")[1].split(" (the report needs")[0].split(", ")
    assert listed == ["mu1", "mu2", "mu3", "realism", "perceived_load",
                      *(f"dist_{c}_{a}" for c in COMPONENTS for a in AXES)]


def test_no_trials_csv(tmp_path: Path) -> None:
    with pytest.raises(RunFolderError, match="no trials.csv"):
        write_report(tmp_path)
