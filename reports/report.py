"""``debond report DIR``: every figure of a sweep as PNG and PDF, and one ``report.html``.

    debond report results/quick            # writes results/quick/report/

The figures (:data:`FIGURES`) and tables (the study's findings, preparation bonds,
Mohr-Coulomb check, the fault answer of :mod:`reports.fault`, also as CSV) are drawn from
:func:`demcore.results.store.open_study`; each has a caption that says what it shows and
which cases it draws. The theory section (:mod:`reports.theory`: the DEM against the
two-phase theory measured on each case's packing, for the cases run with theory = "on")
gathers its figures and tables under one heading after the others. A figure with no case to
draw is not drawn: its caption stands in the page in its place and says which cases are
missing.
Figures take the style of :mod:`reports.style` (200 dpi PNG, vector PDF, sized for a journal
page). Matplotlib draws off screen (Figure objects, Agg for PNG); no window is opened and no
pyplot state is touched.
"""
import collections
import csv
import html
import json
import os
from pathlib import Path

import numpy as np

from demcore.results.files import atomic_write, check_writable
from demcore.results.store import open_study
from demcore.study.sweep import STATUS_FILE
from reports.bonds import preparation_table, rupture_modes
from reports.cases import BOUNDARY_TEXT, describe, field, label, load_runs, state
from reports.curves import delta_k0, k0_models, k0_surface, k0_variants, k0_xi, micro_xi
from reports.fabric_plots import force_extremes, force_polar
from reports.fault import DIP, FRICTION, check_fault, fault_table, k0_window, strength_xi
from reports.size import bias_table, k0_size, size_table
from reports.findings import findings_table
from reports.style import context, save
from reports.stress import check_phi, failure_table, friction_angle, mohr
from reports.theory import NAMES as THEORY_NAMES
from reports.theory import k0_theory, summary_line, summary_table, theory_scatter, theory_table

FIGURES = (k0_xi, k0_models, k0_variants, micro_xi, k0_surface, delta_k0, force_polar,
           force_extremes, rupture_modes, mohr, k0_window, strength_xi, k0_size, k0_theory,
           theory_scatter)
"""The figure functions, in the report's order (``mohr`` also takes the friction angle,
``k0_window`` the fault friction; the last two are the theory section's)."""

_STYLE = ("body{font-family:sans-serif;max-width:75em;margin:auto;padding:1em;color:#222}"
          "figure{margin:2em 0}img{max-width:100%;border:1px solid #ddd}"
          "figcaption{font-size:.95em}table{border-collapse:collapse;font-size:.85em}"
          "td,th{border:1px solid #ccc;padding:.2em .5em}th{background:#eee}"
          "caption{caption-side:top;text-align:left;padding:.3em 0}"
          ".missing{font-size:.95em;color:#555;border-left:3px solid #ccc;padding-left:.6em}")


def build_report(directory, out=None, *, phi_deg=None, fault_dip=DIP, fault_friction=FRICTION):
    """Draw every figure and table of a sweep's folder and write ``report.html``.

    Parameters
    ----------
    directory : str or Path
        The sweep's output folder (its ``*.nc`` results; ``sweep_status.json`` if there).
    out : str or Path, optional
        Folder of the report (default ``DIRECTORY/report``).
    phi_deg : float, optional
        Friction angle of the Mohr-Coulomb envelope [deg] (default atan(mu) of the cases).
    fault_dip : float
        Dip of the pre-existing fault of the fault table [deg], in [0, 90] (default 60: a
        normal fault).
    fault_friction : sequence of float
        Friction coefficients mu_f of the fault [-], each >= 0 (default Byerlee's 0.6 and
        0.85).

    Returns
    -------
    Path
        The ``report.html`` written.
    """
    check_phi(phi_deg)
    fault_dip, fault_friction = check_fault(fault_dip, fault_friction)
    study = open_study(directory, lazy=False)
    phi = friction_angle(study, phi_deg)
    runs = load_runs(study)
    out = check_writable(out or Path(directory) / "report")
    plots = []
    for draw in FIGURES:
        with context():
            extra = {mohr: (phi,), k0_window: (fault_friction,)}.get(draw, ())
            plot = draw(runs, *extra)
        if plot.figure is not None:
            save(plot.figure, out / plot.name)
        plots.append(plot)
    failures, stopped, sweep = _outcomes(Path(directory) / STATUS_FILE)
    tables = [findings_table(runs, stopped), preparation_table(runs), failure_table(runs, phi),
              fault_table(runs, phi, fault_dip, fault_friction), size_table(runs),
              bias_table(runs), theory_table(runs), summary_table(runs)]
    for table in tables:
        with open(out / f"{table.name}.csv", "w", newline="") as fh:
            csv.writer(fh).writerows([table.header, *table.rows])
    page = _page(study, runs, plots, tables, failures, stopped, sweep)
    target = out / "report.html"
    atomic_write(target, lambda tmp: tmp.write_text(page, encoding="utf-8"))
    return target


def _outcomes(path):
    """({case: error} of the failed cases, {case: record} of the physically stopped ones,
    the line that says how far the sweep got) of sweep_status.json; empty where there is
    none."""
    try:
        cases = json.loads(path.read_text()).get("cases", {})
    except (OSError, ValueError):
        return {}, {}, ""
    failed = {name: entry.get("error", "") for name, entry in cases.items()
              if entry.get("state") == "failed"}
    stopped = {name: entry for name, entry in cases.items() if entry.get("state") == "stopped"}
    counts = collections.Counter(entry.get("state", "pending") for entry in cases.values())
    ended = counts["complete"] + counts["stopped"] + counts["failed"]
    sweep = (f"{len(cases)} cases: {counts['complete']} complete, {counts['stopped']} stopped "
             f"(a physical outcome), {counts['failed']} failed, {len(cases) - ended} not run to "
             "the end" + ("" if ended == len(cases) else
                          " (the sweep is not over: this report is partial)"))
    return failed, stopped, sweep


def _page(study, runs, plots, tables, failures, stopped, sweep):
    e = html.escape
    attrs = study.attrs
    states = [str(run.data["status"].item()) for run in runs]
    facts = [("study folder", attrs.get("study_directory", "")),
             ("cases", f"{len(runs)} ({states.count('complete')} complete, "
                       f"{len(runs) - states.count('complete')} not finished)"),
             *([("sweep", sweep)] if sweep else []),
             ("grid", describe(runs)),
             ("preset", attrs.get("preset", "varies")),
             ("boundary", ", ".join(sorted({BOUNDARY_TEXT.get(field(run, "boundary"),
                                                              field(run, "boundary"))
                                            for run in runs})) or "-"),
             ("grains", attrs.get("grains", "varies")),
             ("debond", attrs.get("debond_version", "varies"))]
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>debond report: {e(str(attrs.get('study_directory', '')))}</title>",
             f"<style>{_STYLE}</style></head><body>", "<h1>debond report</h1>",
             "<ul>" + "".join(f"<li><b>{e(k)}</b>: {e(str(v))}</li>" for k, v in facts)
             + "</ul>"]
    if stopped:
        parts.append(f"<h2>Stopped cases ({len(stopped)}): a physical outcome</h2><ul>" + "".join(
            f"<li><code>{e(n)}</code>: {e(entry.get('message', entry.get('stopped', '')))}</li>"
            for n, entry in stopped.items()) + "</ul>")
    if failures:
        parts.append(f"<h2>Failed cases ({len(failures)})</h2><ul>" + "".join(
            f"<li><code>{e(n)}</code>: {e(err)}</li>" for n, err in failures.items()) + "</ul>")
    parts.append("<h2>Contents</h2><ol>" + "".join(
        f'<li><a href="#{p.name}">{e(p.name)}</a></li>' for p in plots) + "".join(
        f'<li><a href="#{t.name}">{e(t.name)}</a> (table)</li>' for t in tables) + "</ol>")
    figures = list(enumerate(plots, 1))
    numbered = list(enumerate(tables, 1))
    parts.append("<h2>Figures</h2>")
    parts += [_figure(plot, n) for n, plot in figures if plot.name not in THEORY_NAMES]
    parts.append("<h2>Tables</h2>")
    parts += [_table(table, n) for n, table in numbered if table.name not in THEORY_NAMES]
    parts.append('<h2 id="theory-section">The DEM against the two-phase theory</h2>'
                 f"<p>{e(summary_line(runs))}</p>")
    parts += [_figure(plot, n) for n, plot in figures if plot.name in THEORY_NAMES]
    parts += [_table(table, n) for n, table in numbered if table.name in THEORY_NAMES]
    parts.append(_case_list(runs))
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _figure(plot, n):
    e = html.escape
    if plot.figure is None:
        return (f'<p id="{plot.name}" class="missing"><b>Figure {n} ({e(plot.name)}), '
                f'not drawn.</b> {e(plot.caption)}</p>')
    return (f'<figure id="{plot.name}"><a href="{plot.name}.pdf"><img src="{plot.name}.png" '
            f'alt="{e(plot.name)}"></a><figcaption><b>Figure {n} ({e(plot.name)}).</b> '
            f'{e(plot.caption)} [<a href="{plot.name}.png">PNG</a>, '
            f'<a href="{plot.name}.pdf">PDF</a>]</figcaption></figure>')


def _table(table, n):
    e = html.escape
    head = "".join(f"<th>{e(h)}</th>" for h in table.header)
    body = "".join("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>"
                   for row in table.rows)
    return (f'<table id="{table.name}"><caption><b>Table {n} ({e(table.name)}).</b> '
            f'{e(table.caption)} [<a href="{table.name}.csv">CSV</a>]</caption>'
            f"<tr>{head}</tr>{body}</table>")


def _case_list(runs):
    e = html.escape
    rows = []
    for run in runs:
        k0 = run.data["k0"].values
        end = f"{k0[-1]:.3f}" if k0.size and np.isfinite(k0[-1]) else "-"
        boundary = BOUNDARY_TEXT.get(field(run, "boundary"), field(run, "boundary"))
        rows.append(f"<tr><td>{e(label(run))}</td><td>{e(boundary)}</td><td>{e(state(run))}</td>"
                    f"<td>{run.data.sizes['step']}</td><td>{end}</td>"
                    f"<td><code>{e(os.path.basename(str(run.data['case_file'].item())))}"
                    "</code></td></tr>")
    return ('<h2>Cases</h2><table id="cases"><tr><th>case</th><th>boundary</th><th>status</th>'
            "<th>snapshots</th><th>final k0</th><th>file</th></tr>" + "".join(rows)
            + "</table>")
