// One study: Table 1 of its runs, J distribution, convergence, Fig. 8, and the figures of a
// chosen run's gains (Fig. 9 poles, Figs. 10-13 responses). Live while the study runs.

import { canWrite, getAll, getJSON, postJSON, API } from "../api.js";
import {
  TERMINAL, errorText, fill, fixed, h, inertiaLabel, message, num, panel, progressBar, statusBadge, when,
} from "../dom.js";
import {
  drawJDistribution, drawPoles, drawResponseFigures, paperFigures, sweepTable,
} from "../figures.js";
import { followStudy, progressOf } from "../live.js";
import { robustnessView } from "../robustness.js";
import { INERTIA_COLORS, axis, draw, layout, panelAxes, plotBox, runColor } from "../plots.js";

export const NAME = "study";

/** Fig. 8's panels: metric key, axis title. */
const METRIC_PANELS = [
  ["rmse_track", "RMSE of ω2 tracking"],
  ["rmse_tors", "RMSE of ms"],
  ["itae_track", "ITAE of ω2 tracking"],
  ["itae_tors", "ITAE of ms"],
];

/** Decimals of each gain in Table 1 (k4 and k7 are small: the paper prints 7.0 × 10⁻⁵). */
const GAIN_DECIMALS = { kp: 2, ki: 4, k1: 4, k4: 5, k7: 5, td: 4 };

/** "Export controller" choices: the route's format and, for C, its arithmetic. */
const CONTROLLER_FORMATS = [
  ["c:double", "C99, double (zip)"],
  ["c:float", "C99, float (zip)"],
  ["json", "JSON"],
  ["python", "Python"],
  ["fmu", "FMU (FMI 2.0 co-simulation, sources)"],
];

/** The download link of a run's controller (GET /studies/{id}/runs/{run_id}/controller). */
function controllerHref(studyId, runId, choice) {
  const [format, real] = choice.split(":");
  const params = new URLSearchParams({ format });
  if (real) params.set("float", real);
  return `${API}/studies/${studyId}/runs/${runId}/controller?${params}`;
}

const succeeded = (runs) => runs.filter((run) => run.status === "succeeded" && run.J !== null);

function facts(study) {
  const config = Object.entries(study.optimizer_config || {}).map(([k, v]) => `${k}=${v}`).join(", ");
  const summary = study.summary || {};
  const measure = summary.measure === "hypervolume" ? "HV" : "J";
  const item = (key, value) => h("div", {}, h("span", { class: "k" }, key), h("span", { class: "v" }, value));
  return h("div", { class: "facts" },
    item("status", h("span", { class: "study-status" }, statusBadge(study.status))),
    item("structure", String(study.structure)),
    item("optimiser", config ? `${study.optimizer} (${config})` : study.optimizer),
    item("budget", `${study.n_runs} runs × ${study.max_evals} evals`),
    item("seed", String(study.seed)),
    // a multi-objective study is summarised by its runs' hypervolumes (issue 22)
    item(`best ${measure}`, num(summary.best, 6)),
    item(`median ${measure}`, num(summary.median, 6)),
    item(`worst ${measure}`, num(summary.worst, 6)),
    item(`std ${measure}`, num(summary.std, 3)),
    item("preferred run", study.preferred_run_index === null ? "—" : String(study.preferred_run_index + 1)),
    item("selection", `${study.selection.rule}, tol ${study.selection.tolerance}`),
    item("created", when(study.created_at)),
    item("finished", when(study.finished_at)),
    item("problem", h("span", { title: study.problem_hash }, study.problem_hash.slice(0, 12))));
}

async function toolbar(study, onChange) {
  const items = [
    h("a", { class: "button", href: `${API}/studies/${study.id}/export?format=csv` }, "Export CSV"),
    h("a", { class: "button", href: `${API}/studies/${study.id}/export?format=json` }, "Export JSON"),
    h("a", { class: "button", href: `#/compare?studies=${study.id}` }, "Compare with…"),
    study.problem.objectives
      ? h("a", { class: "button", id: "show-front", href: `#/studies/${study.id}/front` }, "Pareto front")
      : null,
  ].filter(Boolean);
  const status = h("span");
  if (!TERMINAL.has(study.status) && (await canWrite())) {
    items.push(h("button", { type: "button", class: "danger", onclick: async () => {
      try {
        await postJSON(`/studies/${study.id}/cancel`, undefined, { write: true });
        onChange();
      } catch (error) {
        status.replaceChildren(message("error", errorText(error)));
      }
    } }, "Cancel study"));
  }
  return h("div", { class: "toolbar" }, items, status);
}

/** Table 1: the gains of every run, J, evaluations, stability; the preferred run starred. */
function runsTable(study, runs, gainNames, onPick) {
  const bestIndex = study.summary ? study.summary.best_run_index : null;
  const rows = runs.map((run) => {
    const preferred = run.index === study.preferred_run_index;
    const stability = run.stability || {};
    const J = h("td", { class: "num J" }, num(run.J, 6));
    const nfev = h("td", { class: "num" }, run.nfev ?? (run.progress.nfev ?? "—"));
    const status = h("td", { class: "text" }, statusBadge(run.status));
    const classes = ["clickable", preferred ? "preferred" : "", run.index === bestIndex ? "best" : ""];
    const row = h("tr", { class: classes.join(" ").trim(), dataset: { runIndex: run.index },
      onclick: () => { if (run.gains) onPick(run.index); } },
      h("td", { class: "text" }, String(run.index + 1),
        preferred ? h("span", { class: "star", title: "preferred run" }, " ★") : null),
      gainNames.map((name) =>
        h("td", { class: "num" }, run.gains ? fixed(run.gains[name], GAIN_DECIMALS[name] ?? 4) : "—")),
      J, nfev,
      h("td", { class: "num" }, run.nit ?? "—"),
      h("td", {}, run.stable === null
        ? "—" : h("span", { class: run.stable ? "good" : "bad" }, run.stable ? "yes" : "no")),
      h("td", { class: "num" }, num(stability.min_damping, 3)),
      status);
    row.live = (event) => {
      status.replaceChildren(statusBadge(event.status));
      J.textContent = num(event.best_J, 6);
      nfev.textContent = event.nfev ?? "—";
    };
    return row;
  });
  const table = h("table", { class: "data", id: "table1" },
    h("thead", {},
      h("tr", {}, h("th", {}),
        h("th", { class: "group", colspan: gainNames.length }, `Structure ${study.structure} gains`),
        h("th", { colspan: 6 })),
      h("tr", {}, h("th", { class: "text" }, "run"), gainNames.map((n) => h("th", {}, n)),
        h("th", {}, "J"), h("th", {}, "evals"), h("th", {}, "iters"), h("th", {}, "stable"),
        h("th", { title: "smallest damping of the full sampled loop over T2n…5·T2n" }, "min ζ"),
        h("th", { class: "text" }, "status"))),
    h("tbody", {}, rows));
  table.rowsByIndex = new Map(runs.map((run, i) => [run.index, rows[i]]));
  return table;
}

function drawConvergence(el, details, preferredIndex) {
  const traces = details.filter((run) => run.history.length).map((run) => ({
    x: run.history.map((p) => p.nfev),
    y: run.history.map((p) => p.best_f),
    mode: "lines",
    line: { shape: "hv", color: runColor(run.index), width: run.index === preferredIndex ? 2.6 : 1.3 },
    name: `run ${run.index + 1}${run.index === preferredIndex ? " ★" : ""}`,
    hovertemplate: `run ${run.index + 1}<br>%{x} evals: J = %{y:.6g}<extra></extra>`,
  }));
  return draw(el, traces, layout({
    height: 340,
    legend: { orientation: "v", x: 1.01, y: 1, font: { size: 10.5 } },
    margin: { l: 62, r: 90, t: 16, b: 46 },
    xaxis: axis("objective evaluations"),
    yaxis: axis("best-so-far J", { type: "log" }),
  }));
}

/** Fig. 8: RMSE and ITAE of every run at each metric inertia, grouped bars. */
function drawMetrics(el, runs, labels) {
  const traces = [];
  METRIC_PANELS.forEach(([key], p) => {
    const { xaxis, yaxis } = panelAxes(p);
    labels.forEach((label, i) => traces.push({
      type: "bar", xaxis, yaxis,
      x: runs.map((run) => `run ${run.index + 1}`),
      y: runs.map((run) => (run.metrics && run.metrics[label] ? run.metrics[label][key] : null)),
      name: label.replace("T2n", "·T2n").replace(/^·/, ""),
      legendgroup: label, showlegend: p === 0,
      marker: { color: INERTIA_COLORS[i % INERTIA_COLORS.length] },
      hovertemplate: `%{x}, ${label}: %{y:.4g}<extra>${key}</extra>`,
    }));
  });
  const axes = {};
  METRIC_PANELS.forEach(([, title], p) => {
    const { layoutX, layoutY } = panelAxes(p);
    axes[layoutX] = axis("", { type: "category", tickfont: { size: 10 }, ...(p ? { matches: "x" } : {}) });
    axes[layoutY] = axis(title);
  });
  return draw(el, traces, layout({
    grid: { rows: 2, columns: 2, pattern: "independent", xgap: 0.1, ygap: 0.16 },
    barmode: "group", bargap: 0.25, height: 460, margin: { l: 62, r: 14, t: 30, b: 40 }, ...axes,
  }));
}

/** The chosen run: its gains, Fig. 9 from its stored stability sweep, Figs. 10-13. */
function selectedRunPanel(study, runs) {
  const done = succeeded(runs);
  const select = h("select", { id: "run-select", "aria-label": "run" },
    done.map((run) => h("option", { value: run.index },
      `run ${run.index + 1}${run.index === study.preferred_run_index ? " ★ preferred" : ""} — J ${num(run.J, 6)}`)));
  const gains = h("div", { class: "chips" });
  const controllerFormat = h("select", { id: "controller-format", "aria-label": "controller format" },
    CONTROLLER_FORMATS.map(([value, label]) => h("option", { value }, label)));
  const exportController = h("a", { class: "button", id: "export-controller", download: true,
    title: "The run's discrete controller and observer for the drive's processor (drivetune export)" },
  "Export controller");
  let shownRun = null;
  const updateExport = () => {
    if (shownRun) exportController.href = controllerHref(study.id, shownRun.id, controllerFormat.value);
  };
  controllerFormat.addEventListener("change", updateExport);
  const verdict = h("div", { class: "legend-line" });
  const poles = plotBox("poles", "");
  const sweep = h("div", { class: "table-scroll" });
  const responses = h("div", { id: "responses" });
  const robustness = robustnessView(study.problem);
  const status = h("div");
  const loop = {  // no observer runs with ideal feedback (the API refuses one given with it)
    observer: study.problem.ideal_feedback ? undefined
      : { xi: study.problem.observer.xi, omega: study.problem.observer.omega },
    delay: study.problem.delay,
    ideal_feedback: study.problem.ideal_feedback,
    Ts: study.problem.scenario.Ts,
  };
  const show = async (index) => {
    const run = done.find((r) => r.index === index);
    select.value = String(index);
    shownRun = run;
    updateExport();
    gains.replaceChildren(...Object.entries(run.gains).map(([name, value]) =>
      h("span", { class: "chip" }, h("b", {}, name), num(value, 6))));
    status.replaceChildren();
    if (run.stability && run.stability.reduced) {
      const s = run.stability;
      const range = `${inertiaLabel(s.t2_scales[0])}…${inertiaLabel(s.t2_scales[s.t2_scales.length - 1])}`;
      verdict.replaceChildren(`Full sampled loop over ${range}: `,
        h("b", { class: s.stable ? "good" : "bad" }, s.stable ? "stable" : "UNSTABLE"),
        `, smallest damping ζ = ${num(s.min_damping, 3)}.`);
      await drawPoles(poles, s);
      sweep.replaceChildren(sweepTable(s));
    }
    if (root.onShown) root.onShown(index);
    const mapped = robustness.show(run.gains);
    const figures = h("div", {}, h("p", { class: "loading" }, "Simulating…"));
    responses.replaceChildren(figures); // a newer pick replaces this container, not its figures
    try {
      await drawResponseFigures(figures, study.structure, run.gains, loop);
    } catch (error) {
      status.replaceChildren(message("error", errorText(error)));
    }
    await mapped;
  };
  select.addEventListener("change", () => show(Number(select.value)));
  const root = h("div", {},
    panel("Chosen run", "Pick a run in Table 1 or here; its gains drive the figures below.",
      h("div", { class: "toolbar" }, h("label", { class: "field" }, "run", select), gains),
      h("div", { class: "toolbar" }, h("label", { class: "field" }, "controller", controllerFormat),
        exportController),
      status),
    h("div", { class: "grid-2" },
      panel("Fig. 9 — poles over the T2 sweep",
        "Reduced closed-loop poles (eqs. 6-7) for T2 from T2n to 5·T2n; colour runs along the sweep.", poles, verdict),
      panel("Stability over the sweep",
        "Reduced model (continuous poles) and the complete linearised sampled loop (discrete eigenvalues z).", sweep)),
    panel("Figs. 10-13 — responses of the chosen gains",
      "ω1, ω2, me and ms against time at each reference speed of the paper, T2 = T2n, 2·T2n, 3·T2n, "
        + "measurement noise as in drivetune figures.",
      responses),
    panel("Robustness map of the chosen gains",
      "J = 0.8·(mean|ωr − ω2| + mean|ω1 − ω2|) + 0.2·mean|me − mL| and every limit at each load inertia × "
        + "shaft Tc factor of the study's problem (drivetune robustness); × marks a plant where the gains "
        + "are unstable or break a limit of the problem.",
      robustness));
  root.show = show;
  return root;
}

async function loadStudy(root, studyId, streams) {
  const [study, runs, setup, structures] = await Promise.all([
    getJSON(`/studies/${studyId}`),
    getAll(`/studies/${studyId}/runs`, { limit: 100 }),
    paperFigures(),
    getJSON("/structures"),
  ]);
  const gainNames = structures.find((s) => s.structure === study.structure).gain_names;
  const done = succeeded(runs);
  const details = await Promise.all(done.map((run) => getJSON(`/runs/${run.id}`)));
  const reload = () => loadStudy(root, studyId, streams);

  const bar = progressBar();
  bar.classList.add("wide");
  bar.update({ ...progressOf(study), done: TERMINAL.has(study.status) });
  const chosen = done.length ? selectedRunPanel(study, runs) : null;
  const table = runsTable(study, runs, gainNames, (index) => chosen && chosen.show(index));
  if (chosen) {
    chosen.onShown = (index) => table.rowsByIndex.forEach((row, i) => row.classList.toggle("selected", i === index));
  }
  const jPlot = plotBox("j-distribution");
  const convergence = plotBox("convergence");
  const metrics = plotBox("fig08", "tall");
  const waiting = message("info", "Figures appear when runs have succeeded.");

  fill(root,
    h("div", { class: "crumbs" }, h("a", { href: "#/" }, "Studies"), " / ", `#${study.id}`),
    h("h1", {}, study.name || "(unnamed study)", " ", h("span", { class: "id" }, `#${study.id}`)),
    h("section", { class: "panel" }, facts(study), h("div", { class: "toolbar" }, bar), await toolbar(study, reload)),
    panel(`Table 1 — optimised gains of every run (${study.optimizer})`,
      "★ preferred run (selection rule above); bold J: lowest J. Click a run to draw its responses and poles.",
      h("div", { class: "table-scroll" }, table)),
    done.length
      ? h("div", { class: "grid-2" },
        panel("J of every run", "Box plot with every run as a point; the star is the preferred run.", jPlot),
        panel("Convergence", "Best-so-far J against objective evaluations, every run.", convergence))
      : waiting,
    done.length ? panel("Fig. 8 — RMSE and ITAE of every run at T2n, 3·T2n, 5·T2n",
      "Tracking of the load speed ω2 and the shaft torque ms after the reference and load steps.", metrics) : null,
    chosen);

  if (!TERMINAL.has(study.status)) {
    streams.push(followStudy(study.id, {
      onProgress: (event) => {
        bar.update(progressOf(event));
        fill(root.querySelector(".study-status"), statusBadge(event.status), " ",
          h("span", { class: "live-dot", title: "live over server-sent events" }));
        for (const run of event.runs) {
          const row = table.rowsByIndex.get(run.index);
          if (row) row.live(run);
        }
      },
      onEnd: () => reload(),
    }));
  }
  if (!done.length) return;
  const group = { name: `#${study.id} ${study.optimizer}`, runs: done, marked: study.preferred_run_index };
  await Promise.all([
    drawJDistribution(jPlot, [group]),
    drawConvergence(convergence, details, study.preferred_run_index),
    drawMetrics(metrics, done, Object.keys(setup.metric_inertias)),
  ]);
  const first = study.preferred_run_index ?? (study.summary ? study.summary.best_run_index : null) ?? done[0].index;
  await chosen.show(done.some((run) => run.index === first) ? first : done[0].index);
}

export async function render(root, { match }) {
  const streams = [];
  await loadStudy(root, Number(match[1]), streams);
  return () => streams.forEach((stop) => stop());
}
