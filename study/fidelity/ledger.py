"""The fidelity ledger: every published number of the five source papers that the platform
compares itself with, beside the simulated value a measure recomputes, and what kind of
agreement it is.

The entries are data, one file per paper (``papers/NNN.json`` beside this module), each with
where in the paper the number stands, the number as printed, the measure that recomputes it
(:mod:`study.fidelity.measures`), the *basis* of the comparison and why:

- ``held_out``: the model was not built from the number, so agreement is evidence; the entry's
  kind is then **held-out** when the simulated value agrees (:attr:`Entry.agree`),
  **contradicted** when it does not, and **marginal** when it lies so near the rule's edge
  (within the rule's ``margin``) that the verdict would turn on the value's last digits;
- ``by_construction``: the number is an input of the model, or follows from one through an
  identity, so agreement shows only that the arithmetic is right (kind **by construction**);
- ``not_comparable``: the simulated value and the paper's do not measure the same thing (kind
  **not comparable**; ``why`` says what differs).

Each entry also stores the simulated value the ledger gave when it was last written
(``simulated``), so that a test recomputes the ledger and a model change that moves a figure
shows up (:meth:`LedgerRow.moved`): the stored value is then written anew, on purpose.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass
from importlib import resources
from typing import Any, Callable, Literal, Sequence, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from study.errors import DataError

__all__ = ["Agreement", "Entry", "Paper", "LedgerRow", "KINDS", "papers", "evaluate",
           "format_value", "ledger_markdown", "summary"]

KINDS = ("held-out", "by construction", "contradicted", "marginal", "not comparable")
"""The kinds of an entry, in the order the ledger counts them."""

Value = Union[bool, float]


class Agreement(BaseModel):
    """When a simulated value agrees with the published one.

    A number agrees within a factor of the published one (``within``: ``1/within <=
    simulated/published <= within``) or lies on one side of a threshold (``below``,
    ``above``: the published bound, or a significance level for a p value). A claim (true or
    false) agrees when the simulated claim is the same.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    within: float | None = Field(default=None, gt=1.0)
    """Factor of agreement for a number (e.g. 1.5)."""
    below: float | None = None
    """The simulated value agrees below this."""
    above: float | None = None
    """The simulated value agrees above this."""
    margin: float = Field(default=0.02, ge=0.0, lt=0.5)
    """Relative distance from the rule's edge (the factor, or the threshold) within which a
    number is marginal: neither agreeing nor contradicting (:meth:`marginal`). Claims and
    exact comparisons have no edge."""

    @model_validator(mode="after")
    def _one_rule(self) -> "Agreement":
        if sum(v is not None for v in (self.within, self.below, self.above)) > 1:
            raise ValueError("give one of within, below and above")
        return self

    @property
    def relative(self) -> bool:
        """Whether the rule compares with the published number (a ratio means something)."""
        return self.below is None and self.above is None

    def marginal(self, simulated: Value, published: Value) -> bool:
        """Whether ``simulated`` lies within :attr:`margin` of the rule's edge: a ratio within
        that fraction of ``within`` or ``1 / within``, a value within that fraction of the
        threshold."""
        if isinstance(simulated, bool) or isinstance(published, bool):
            return False
        value = float(simulated)
        if not math.isfinite(value):
            return False
        edge = self.below if self.below is not None else self.above
        if edge is not None:
            return abs(value - edge) <= self.margin * abs(edge)
        if self.within is None or published == 0 or value == 0 or value / published <= 0:
            return False
        distance = abs(abs(math.log(value / published)) - math.log(self.within))
        return distance <= math.log1p(self.margin)

    def holds(self, simulated: Value, published: Value) -> bool:
        """Whether ``simulated`` agrees with ``published`` under this rule."""
        if self.below is not None or self.above is not None:
            value = float(simulated)
            return math.isfinite(value) and (value < self.below if self.below is not None
                                             else value > self.above)
        if isinstance(published, bool):
            return isinstance(simulated, bool) and simulated == published
        value = float(simulated)
        if not math.isfinite(value):
            return False
        if self.within is None or published == 0 or value == 0:
            return value == published
        return 1.0 / self.within <= value / published <= self.within


class Entry(BaseModel):
    """One published number and how the platform recomputes it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(pattern=r"^[0-9]{3}\.[a-z0-9_.]+$")
    """``NNN.name``: the paper's number, then a name for the figure."""
    what: str
    """What the number is, in a line."""
    source: str
    """Where in the paper it stands (table, figure, equation, section)."""
    published: Value
    """The number as printed (a claim of the text as true or false)."""
    published_text: str
    """The number or claim as the paper writes it, for the table."""
    unit: str = ""
    measure: str
    """Name of the measure that recomputes it (:data:`study.fidelity.measures.MEASURES`)."""
    args: dict[str, Any] = Field(default_factory=dict)
    """Keyword arguments of the measure."""
    basis: Literal["held_out", "by_construction", "not_comparable"]
    why: str
    """Why the basis is what it is (what the model was built from; what differs)."""
    agree: Agreement = Field(default_factory=lambda: Agreement(within=1.5))
    simulated: Value | None = None
    """The value the measure gave when the ledger was last written."""
    tolerance: float = Field(default=1e-3, ge=0.0)
    """Relative change of the simulated value beyond which it counts as moved."""


class Paper(BaseModel):
    """One source paper's entries."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    paper: str = Field(pattern=r"^[0-9]{3}_[0-9a-f]+\.txt$")
    """The seed's file name."""
    title: str
    entries: tuple[Entry, ...]

    @model_validator(mode="after")
    def _ids(self) -> "Paper":
        prefix = self.paper[:3] + "."
        ids = [e.id for e in self.entries]
        wrong = [i for i in ids if not i.startswith(prefix)]
        if wrong:
            raise ValueError(f"entries of {self.paper} must start with {prefix}: {wrong}")
        twice = sorted({i for i in ids if ids.count(i) > 1})
        if twice:
            raise ValueError(f"ids given twice: {twice}")
        return self


def papers() -> list[Paper]:
    """The ledger's papers, from the package's ``papers/*.json``, in the papers' order.

    Raises
    ------
    DataError
        If a file is not a valid ledger (names the file and what is wrong).
    """
    folder = resources.files(__package__) / "papers"
    out = []
    for item in sorted(folder.iterdir(), key=lambda p: p.name):
        if not item.name.endswith(".json"):
            continue
        where = f"study/fidelity/papers/{item.name}"
        try:
            out.append(Paper.model_validate(json.loads(item.read_text(encoding="utf-8"))))
        except (ValueError, ValidationError) as exc:
            raise DataError(f"{where}: not a valid ledger: {exc}") from None
    return out


@dataclass(frozen=True)
class LedgerRow:
    """An entry with its value recomputed."""

    entry: Entry
    paper: str
    simulated: Value
    """The value the measure gives now."""

    @property
    def agrees(self) -> bool:
        """Whether the simulated value agrees with the published one (:class:`Agreement`)."""
        return self.entry.agree.holds(self.simulated, self.entry.published)

    @property
    def kind(self) -> str:
        """held-out, by construction, contradicted, marginal or not comparable (module
        docstring)."""
        basis = self.entry.basis
        if basis == "by_construction":
            return "by construction"
        if basis == "not_comparable":
            return "not comparable"
        if self.entry.agree.marginal(self.simulated, self.entry.published):
            return "marginal"
        return "held-out" if self.agrees else "contradicted"

    @property
    def ratio(self) -> float | None:
        """Simulated over published, for a number (None for a claim or a zero)."""
        published = self.entry.published
        if (isinstance(published, bool) or isinstance(self.simulated, bool) or published == 0
                or not self.entry.agree.relative):
            return None
        return float(self.simulated) / float(published)

    def moved(self) -> bool:
        """Whether the value differs from the one stored with the entry beyond its
        tolerance (a stored value missing counts as moved)."""
        stored = self.entry.simulated
        if stored is None:
            return True
        if isinstance(stored, bool) or isinstance(self.simulated, bool):
            return type(stored) is not type(self.simulated) or stored != self.simulated
        a, b = float(self.simulated), float(stored)
        if not (math.isfinite(a) and math.isfinite(b)):
            return not (a == b or (math.isnan(a) and math.isnan(b)))
        return abs(a - b) > self.entry.tolerance * max(abs(b), 1e-12)

    def as_dict(self) -> dict[str, Any]:
        """The row as plain JSON-ready values."""
        e = self.entry
        return {"id": e.id, "paper": self.paper, "what": e.what, "source": e.source,
                "published": e.published, "published_text": e.published_text, "unit": e.unit,
                "simulated": self.simulated, "ratio": self.ratio, "agrees": self.agrees,
                "kind": self.kind, "basis": e.basis, "why": e.why,
                "command": f"study fidelity --only {e.id}"}


def evaluate(selected: Sequence[Paper], value: Callable[[Entry], Value]) -> list[LedgerRow]:
    """Every entry of ``selected`` with the value ``value(entry)`` recomputes."""
    return [LedgerRow(entry, paper.paper, value(entry))
            for paper in selected for entry in paper.entries]


def format_value(value: Value, unit: str = "") -> str:
    """A value for the table: a claim as yes/no, a number with four significant digits."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if not math.isfinite(value):
        return str(value)
    text = f"{value:.4g}"
    return f"{text} {unit}".strip()


def summary(rows: Sequence[LedgerRow]) -> str:
    """How many entries the ledger has of each kind, in a line."""
    counts = Counter(row.kind for row in rows)
    return f"{len(rows)} entries: " + ", ".join(f"{counts[k]} {k}" for k in KINDS)


def ledger_markdown(rows: Sequence[LedgerRow]) -> str:
    """The ledger as a Markdown table and its :func:`summary` (the README quotes both)."""
    lines = ["| entry | what (where) | published | simulated | ratio | kind |",
             "|---|---|---|---|---|---|"]
    for row in rows:
        e = row.entry
        ratio = "" if row.ratio is None else f"{row.ratio:.2f}"
        lines.append(f"| `{e.id}` | {e.what} ({e.source}) | {e.published_text} | "
                     f"{format_value(row.simulated, e.unit)} | {ratio} | {row.kind} |")
    return "\n".join(lines) + f"\n\n{summary(rows)}.\n"
