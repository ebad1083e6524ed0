"""The campaign report: the thesis' chapter 5 plots and table as one HTML page with PNGs.

`build_report(engine, campaign_id, data_dir, out_dir)` writes `index.html` beside the PNGs of
`service.campaign_plots` (`profiles.png`, `weights.png`, `apsides.png`, `dispersions.png`: the
same plots the dashboard shows), `definition.json` (the definition flown and its digest), the
per-method table with the thesis' figures beside it (a campaign on the thesis definition), the
verdict sections (service.report_verdicts: verdicts, sensitivity, convergence, failure
attribution) and the failed runs with their reasons.
"""

import html
import json
import math
from pathlib import Path

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from service.campaign_plots import PLOT_NAMES, NoPlotData, load_campaign_data, render
from service.report_verdicts import verdict_sections
from worker import definitions
from worker.analysis.stats import MethodStats, method_stats, thesis_figures
from worker.store.db import Campaign, Run
from worker.store.states import FAILED_RUN_STATUSES

_PLOT_TITLES = {
    "profiles": ("Profiles", "altitude and pitch profiles"),
    "weights": ("Injected weight and propellant fraction", "histograms"),
    "apsides": ("Apsides and the target box", "apsides scatter"),
    "dispersions": ("Dispersions", "dispersion histograms"),
}


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:,.2f}"
    return html.escape(str(v))


def _table(stats: list[MethodStats], figures: dict[str, str]) -> str:
    keys = [
        "method",
        "runs",
        "done",
        "failed",
        "timeout",
        "success_pct",
        "in_box_pct",
        "injected_weight_mean_lb",
        "injected_weight_std_lb",
        "injected_weight_min_lb",
        "injected_weight_max_lb",
        "paired_gap_mean_lb",
        "paired_dv_loss_mean_fps",
        "perigee_error_max_nmi",
        "apogee_error_max_nmi",
        "wall_time_mean_s",
        "domain_guard_handovers",
    ]
    head = "".join(f"<th>{k}</th>" for k in [*keys, *(["thesis"] if figures else [])])
    body = ""
    for s in stats:
        d = s.as_dict()
        cells = "".join(f"<td>{_fmt(d[k])}</td>" for k in keys)
        thesis = f"<td>{html.escape(figures.get(s.method, ''))}</td>" if figures else ""
        body += f"<tr>{cells}{thesis}</tr>"
    return f"<table><tr>{head}</tr>{body}</table>"


def build_report(engine: Engine, campaign_id: int, data_dir: Path, out_dir: Path) -> Path:
    """Write the report of one campaign into out_dir; returns the index.html path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with engine.connect() as conn:
        camp = conn.execute(sa.select(Campaign).where(Campaign.id == campaign_id)).first()
        if camp is None:
            raise KeyError(f"campaign {campaign_id} not found")
        runs = conn.execute(
            sa.select(Run)
            .where(Run.campaign_id == campaign_id)
            .order_by(Run.method, Run.case_index)
        ).all()
    stats = method_stats(engine, campaign_id)
    name, digest = definitions.stored(camp.definition)
    (out_dir / "definition.json").write_text(
        json.dumps(
            {
                "definition_name": name,
                "definition_sha256": digest,
                "definition": camp.definition.get("definition"),
            },
            indent=1,
        )
    )
    data = load_campaign_data(engine, campaign_id, data_dir, camp.definition.get("methods"))
    sections = ""
    for name in PLOT_NAMES:
        title, alt = _PLOT_TITLES[name]
        try:
            (out_dir / f"{name}.png").write_bytes(render(name, data))
            body = f'<img src="{name}.png" alt="{alt}">'
        except NoPlotData as exc:
            body = f"<p>{html.escape(str(exc))}</p>"
        sections += f"<h2>{title}</h2>{body}\n"
    failed = [r for r in runs if r.status in FAILED_RUN_STATUSES]
    fail_rows = "".join(
        f"<tr><td>{r.case_index}</td><td>{_fmt(r.method)}</td><td>{_fmt(r.status)}</td>"
        f"<td>{_fmt(r.failure_reason or '')}</td></tr>"
        for r in failed
    )
    title = f"campaign {camp.id} {html.escape(camp.name or '')}: {camp.kind}, {camp.n_cases} cases"
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>{title}</title>
<style>body{{font-family:sans-serif;margin:2em}}table{{border-collapse:collapse;font-size:12px}}
td,th{{border:1px solid #ccc;padding:3px 6px;text-align:right}}img{{max-width:100%}}</style>
</head><body><h1>{title}</h1><p>seed {camp.seed}, status {html.escape(camp.status)};
definition {html.escape(name)} (SHA-256 <code>{digest}</code>,
<a href="definition.json">definition.json</a>)</p>
<h2>Per-method results</h2>{_table(stats, thesis_figures(digest))}
{verdict_sections(engine, campaign_id, data_dir, out_dir)}
{sections}<h2>Failed runs ({len(failed)})</h2><table><tr><th>case</th><th>method</th><th>status</th>
<th>reason</th></tr>{fail_rows}</table></body></html>"""
    index = out_dir / "index.html"
    index.write_text(page)
    return index
