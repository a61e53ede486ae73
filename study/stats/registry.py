"""The analysis methods a protocol can select (``analysis.methods``).

The built-in methods are registered here: ``rm_anova`` (the default) and ``posthoc``. A lab's
package adds its own through the ``study.analyses`` entry-point group (:mod:`study.plugins`),
each entry point naming an :class:`~study.stats.contract.AnalysisSpec`.
"""

from __future__ import annotations

from study.plugins import Registry
from study.stats.contract import AnalysisSpec, analysis_declaration_problems

__all__ = ["DEFAULT_METHODS", "POSTHOC", "REGISTRY", "RM_ANOVA", "analysis_spec",
           "analysis_specs"]

RM_ANOVA = AnalysisSpec(
    "rm_anova", "study.stats.methods:run_rm_anova", "Repeated-measures ANOVA",
    options="study.stats.options:RmAnovaOptions",
    terminal="study.stats.methods:rm_anova_terminal",
    files="study.reports.tables:anova_files",
    markdown="study.reports.tables:anova_markdown",
    description="repeated-measures ANOVA of every dependent variable: sphericity test, "
                "Greenhouse-Geisser and Huynh-Feldt corrections, partial and generalised eta "
                "squared")
"""The repeated-measures ANOVA (:func:`study.stats.anova_frame.rm_anova`)."""

POSTHOC = AnalysisSpec(
    "posthoc", "study.stats.methods:run_posthoc", "Post-hoc comparisons",
    options="study.stats.options:PosthocOptions",
    terminal="study.stats.methods:posthoc_terminal",
    markdown="study.reports.tables:posthoc_markdown",
    after=("rm_anova",),
    description="paired comparisons of the levels of each significant main effect, simple "
                "effects of each significant two-way interaction (Holm-adjusted by default)")
"""The follow-ups of the ANOVA's significant effects (:func:`study.stats.posthoc.pairwise`)."""

DEFAULT_METHODS: tuple[str, ...] = ("rm_anova",)
"""What a protocol's analysis runs when it lists no ``methods``."""

REGISTRY: Registry[AnalysisSpec] = Registry("study.analyses", AnalysisSpec,
                                            lambda: (RM_ANOVA, POSTHOC), "analysis method",
                                            check=analysis_declaration_problems)
"""The analysis-method registry."""

analysis_specs = REGISTRY.all
"""Every registered analysis method by name: the built-ins, then the plug-ins'."""
analysis_spec = REGISTRY.get
"""The method called ``name`` (:class:`~study.errors.UnknownRecord` naming the registered ones
if there is none)."""
