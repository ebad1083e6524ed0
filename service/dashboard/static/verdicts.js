// The verdict panels of a campaign page: the requirements' verdicts (green met, red not met,
// grey undecided, with the Clopper-Pearson bound and the cases that would decide it), the
// sensitivity heat map and the convergence plot (PNG drawn on the server), and the failure
// attribution with links to the worst runs' MCAP logs. campaign.js calls refreshVerdicts.
"use strict";

const SENSITIVITY_MIN_INTERVAL_MS = 30000; // while running: the analysis is a few seconds
const VERDICT_PLOTS = ["sensitivity", "convergence"];
const vstate = { finished: -1, sensAt: 0, sensFinished: -1 };

function pct(x, digits = 2) {
  return isNum(x) ? `${(100 * x).toFixed(digits)} %` : "–";
}

function verdictCell(v) {
  const cls = { met: "v-met", "not met": "v-notmet", undecided: "v-undecided" }[v.verdict];
  return el("td", {}, el("span", { class: `badge ${cls}` }, v.verdict));
}

function decideText(v) {
  if (v.verdict !== "undecided") return "decided";
  if (v.more_cases_to_decide === null) return "never at the observed rate";
  return `${fmtInt(v.more_cases_to_decide)} more cases would decide it`;
}

function renderVerdicts(out) {
  const head = el("tr", {}, th("requirement"), th("method"), th("required", "", "num"),
    th("pass", "", "num"), th("fail", "", "num"), th("not run", "", "num"), th("estimate", "", "num"),
    th("lower bound", "", "num"), th("verdict"), th("to decide"));
  const rows = out.verdicts.map((v) => el("tr", { "data-verdict": v.verdict, "data-method": v.method },
    el("td", {}, v.requirement), el("td", {}, el("b", {}, v.method)),
    el("td", { class: "num" }, pct(v.required_probability)),
    el("td", { class: "num" }, fmtInt(v.passes)), el("td", { class: "num" }, fmtInt(v.failures)),
    el("td", { class: "num" }, fmtInt(v.not_run)), el("td", { class: "num" }, pct(v.success_estimate)),
    el("td", { class: "num", title: `upper bound ${pct(v.upper_bound, 3)}` },
      `${pct(v.lower_bound, 3)} @ ${pct(v.confidence, 0)}`),
    verdictCell(v), el("td", { class: "small" }, decideText(v))));
  replace(document.getElementById("v-table"), el("thead", {}, head),
    el("tbody", {}, rows.length ? rows : el("tr", {}, el("td", { colspan: 10, class: "muted" }, "no requirement applies"))));
  replace(document.getElementById("v-notes"), out.method_notes.map((n) => el("div", {}, n)));
}

function loadVerdictPlots(base, finished) {
  for (const name of VERDICT_PLOTS) {
    const fig = document.querySelector(`figure[data-vplot="${name}"]`);
    const img = fig.querySelector("img");
    const holder = fig.querySelector(".placeholder");
    if (img.hidden) holder.textContent = "drawing…";
    const url = `${base}/plots/${name}.png?finished=${finished}`;
    const next = new Image();
    next.onload = () => {
      img.src = next.src;
      img.parentElement.href = next.src;
      img.hidden = false;
      holder.textContent = "";
      fig.dataset.finished = finished; // the finished runs the shown image was drawn for
    };
    next.onerror = () => { if (img.hidden) holder.textContent = "not available yet"; };
    next.src = url;
  }
}

function renderDrivers(s) {
  const rows = s.outcomes.filter((o) => o.indices.length).map((o) => el("tr", {},
    el("td", {}, el("b", {}, o.method)), el("td", {}, o.outcome), el("td", { class: "num" }, fmtInt(o.cases)),
    el("td", {}, o.indices.slice(0, 3).map((i) => el("div", {},
      `${i.variable}: δ ${fmt(i.delta, 2)} ± ${fmt(i.delta_conf, 2)}, ρ ${fmt(i.spearman_rho, 2)}`)))));
  replace(document.getElementById("d-table"),
    el("thead", {}, el("tr", {}, th("method"), th("outcome"), th("cases", "", "num"), th("top three drivers (SALib δ ± 95 % half-width; Spearman ρ)"))),
    el("tbody", {}, rows.length ? rows : el("tr", {}, el("td", { colspan: 4, class: "muted" }, "not enough finished runs yet"))));
  replace(document.getElementById("d-assumptions"), s.assumptions.map((a) => el("li", {}, a)));
}

function renderAttribution(s) {
  const blocks = s.attribution.map((a) => {
    const vars = a.variables.slice(0, 5).map((t) => el("tr", {}, el("td", {}, t.variable),
      el("td", { class: "num" }, fmt(t.ks_statistic, 2)), el("td", { class: "num" }, t.ks_p_value.toPrecision(2)),
      el("td", { class: "num" }, fmt(t.bad_mean_percentile, 0)), el("td", { class: "num" }, pct(t.bad_tail_share, 0))));
    const worst = a.worst_cases.map((w) => el("li", { "data-case": w.case_index },
      el("b", {}, `case ${w.case_index}`), `: ${w.reason}. `, el("span", { class: "muted" }, w.extreme_draws.join(", ")), " ",
      w.trajectory_url ? el("a", { href: w.trajectory_url, class: "mcap", download: `case${w.case_index}_${a.method}.mcap` }, "MCAP") : null,
      " ", el("code", {}, w.rerun_command)));
    return el("div", { class: "attribution", "data-method": a.method },
      el("h3", {}, a.method, el("span", { class: "muted small" }, ` — ${a.note}`)),
      vars.length ? el("table", { class: "compact" }, el("thead", {}, el("tr", {}, th("variable"), th("KS", "", "num"),
        th("p", "", "num"), th("mean percentile", "", "num"), th("in 5 % tails", "", "num"))), el("tbody", {}, vars)) : null,
      worst.length ? el("ul", { class: "worst" }, worst) : null);
  });
  replace(document.getElementById("a-body"), blocks);
}

async function refreshVerdicts(base, finished, active) {
  if (finished !== vstate.finished) {
    renderVerdicts(await api(`${base}/verdicts`));
    vstate.finished = finished;
  }
  const due = Date.now() - vstate.sensAt >= SENSITIVITY_MIN_INTERVAL_MS;
  if (finished > 0 && finished !== vstate.sensFinished && (due || !active)) {
    vstate.sensAt = Date.now();
    const s = await api(`${base}/sensitivity`);
    vstate.sensFinished = finished;
    renderDrivers(s);
    renderAttribution(s);
    loadVerdictPlots(base, finished);
  }
}
