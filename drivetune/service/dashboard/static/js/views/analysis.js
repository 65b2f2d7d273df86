// Analysis of any gain set, without a study: the observer trade-off (Fig. 6d), one simulation
// (ω1, ω2, me, ms at the chosen inertias) and the poles over the T2 sweep (Fig. 9).

import { getJSON, getOnce, postJSON } from "../api.js";
import { errorText, h, message, num, panel } from "../dom.js";
import { drawPoles, drawResponse, responseMetricsTable, sweepTable } from "../figures.js";
import { axis, draw, layout, plotBox } from "../plots.js";

export const NAME = "analysis";

/** Table 1's run 5 (the paper's gains for Structures 1 and 3); Structure 2 borrows Structure 3's. */
const PAPER_GAINS = {
  1: { kp: 30, ki: 155.1082, k1: 0.1748, k4: 0.00057 },
  2: { kp: 30, ki: 199.5612, k1: -0.0145, k7: 0.0015 },
  3: { kp: 30, ki: 199.5612, k1: -0.0145, k7: 0.0015, td: 0.203 },
};

const field = (label, input) => h("label", { class: "field" }, label, input);
const numberInput = (name, value, step = "any") => h("input", { type: "number", name, value, step });

function drawTradeoff(el, result, designOmega) {
  const points = result.points.filter((p) => p.settling_time !== null && p.rms_error !== null);
  const design = points.reduce((best, p) =>
    (best === null || Math.abs(p.omega - designOmega) < Math.abs(best.omega - designOmega) ? p : best), null);
  return draw(el, [{
    x: points.map((p) => p.rms_error),
    y: points.map((p) => p.settling_time),
    text: points.map((p) => `ωo=${Number(p.omega.toPrecision(4))}`),
    mode: "lines+markers+text",
    textposition: "top right",
    textfont: { size: 10, color: "#52606d" },
    line: { color: "#1b4f8a", width: 1.6 },
    marker: { size: 7, color: "#1b4f8a" },
    name: `ξo = ${result.xi}`,
    hovertemplate: "%{text}<br>RMS error %{x:.4f} p.u.<br>settling %{y:.4f} s<extra></extra>",
  }, {
    x: design ? [design.rms_error] : [],
    y: design ? [design.settling_time] : [],
    mode: "markers",
    name: `the default problem's ωo = ${designOmega} 1/s`,
    marker: { size: 14, symbol: "circle-open", color: "#c53030", line: { width: 2.5 } },
    hoverinfo: "skip",
  }], layout({
    height: 380,
    xaxis: axis(`steady-state RMS error of m̂s (p.u.), σ = ${result.noise_sigma} p.u. noise on ω1`),
    yaxis: axis("2 % settling time of m̂s (s)"),
  }));
}

function observerPanel(designOmega) {
  const xi = numberInput("xi", 1);
  const sigma = numberInput("noise_sigma", 0.02);
  const low = numberInput("omega_min", 30);
  const high = numberInput("omega_max", 300);
  const count = numberInput("points", 10, 1);
  const plot = plotBox("observer-tradeoff");
  const status = h("div");
  const run = async () => {
    status.replaceChildren();
    try {
      const result = await getJSON("/observer-tradeoff", {
        xi: xi.value, noise_sigma: sigma.value, omega_min: low.value, omega_max: high.value, points: count.value,
      });
      await drawTradeoff(plot, result, designOmega);
    } catch (error) {
      status.replaceChildren(message("error", errorText(error)));
    }
  };
  const form = h("form", { class: "inline" }, field("ξo", xi), field("noise σ (p.u.)", sigma),
    field("ωo from (1/s)", low), field("ωo to (1/s)", high), field("points", count),
    h("button", { type: "submit" }, "Recompute"));
  form.addEventListener("submit", (event) => { event.preventDefault(); run(); });
  const root = panel("Fig. 6d — observer bandwidth trade-off",
    "Settling time of the shaft-torque estimate m̂s after a torque step against its steady-state "
      + "RMS error under noise on ω1; a faster observer is noisier.",
    form, status, plot);
  root.ready = run();
  return root;
}

function simulatePanel(structures) {
  const structure = h("select", { name: "structure" },
    structures.map((s) => h("option", { value: s.structure }, `Structure ${s.structure}`)));
  const gainFields = h("div", { class: "fields" });
  const wref = numberInput("wref", 1);
  const load = numberInput("load", 1);
  const loadTime = numberInput("load_time", 1);
  const horizon = numberInput("horizon", 2);
  const scales = h("input", { type: "text", name: "t2_scales", value: "1, 2, 3", class: "wide" });
  const noise = numberInput("noise_sigma", 0);
  const omega = numberInput("observer_omega", structures[0].default_problem.observer.omega);
  const delay = h("select", { name: "delay" },
    ["lag", "transport"].map((kind) => h("option", { value: kind }, kind)));
  const status = h("div");
  const response = plotBox("simulate-response", "tall");
  const metrics = h("div", { class: "table-scroll" });
  const poles = plotBox("simulate-poles");
  const sweep = h("div", { class: "table-scroll" });
  const inputs = new Map();

  const fillGains = (values) => {
    const info = structures.find((s) => s.structure === Number(structure.value));
    inputs.clear();
    gainFields.replaceChildren(...info.gain_names.map((name) => {
      const [lo, hi] = info.default_bounds[name];
      const input = h("input", {
        type: "number", step: "any", name, value: values[name] ?? "", title: `default bounds [${lo}, ${hi}]`,
      });
      inputs.set(name, input);
      return field(name, input);
    }));
  };
  const useBest = async () => {
    const board = await getJSON("/leaderboard", { structure: structure.value, limit: 1 });
    if (board.entries.length) {
      fillGains(board.entries[0].gains);
      const best = board.entries[0];
      status.replaceChildren(message("info",
        `Gains of run ${best.run_index + 1} of study #${best.study_id} (J ${num(best.J, 6)}).`));
    } else {
      status.replaceChildren(message("warn", "No succeeded run of this structure yet."));
    }
  };
  // F(s) is Structure 3's alone: the delay is asked for there only (the API refuses a transport
  // delay on Structures 1 and 2, which would do nothing)
  const onStructure = () => { delay.disabled = structure.value !== "3"; };
  structure.addEventListener("change", () => { fillGains(PAPER_GAINS[structure.value]); onStructure(); });
  onStructure();
  const showError = (error) => status.replaceChildren(message("error", errorText(error)));

  const run = async () => {
    status.replaceChildren();
    const gains = Object.fromEntries([...inputs].map(([name, input]) => [name, Number(input.value)]));
    const t2Scales = scales.value.split(",").map((s) => Number(s.trim())).filter((s) => s > 0);
    const loop = { observer: { xi: 1, omega: Number(omega.value) },
      ...(delay.disabled ? {} : { delay: delay.value }) };
    try {
      const [sim, sweepResult] = await Promise.all([
        postJSON("/simulate", {
          structure: Number(structure.value), gains, t2_scales: t2Scales, max_points: 1500, ...loop,
          scenario: { wref: Number(wref.value), load: Number(load.value), load_time: Number(loadTime.value),
            horizon: Number(horizon.value), noise_sigma: Number(noise.value) },
        }),
        postJSON("/poles", { structure: Number(structure.value), gains, ...loop }),
      ]);
      await Promise.all([drawResponse(response, sim), drawPoles(poles, sweepResult)]);
      metrics.replaceChildren(responseMetricsTable(sim));
      sweep.replaceChildren(sweepTable(sweepResult));
    } catch (error) {
      status.replaceChildren(message("error", errorText(error)));
    }
  };
  const form = h("form", { id: "simulate-form" },
    h("div", { class: "fields" }, field("structure", structure), gainFields,
      h("button", { type: "button", onclick: () => fillGains(PAPER_GAINS[structure.value]) }, "Paper Table 1 gains"),
      h("button", { type: "button", onclick: () => useBest().catch(showError) }, "Best run so far")),
    h("div", { class: "fields", style: { marginTop: "10px" } },
      field("ωr (p.u.)", wref), field("load (p.u.)", load), field("load at (s)", loadTime),
      field("horizon (s)", horizon),
      field("T2 / T2n (comma list)", scales), field("noise σ on ω1", noise), field("observer ωo", omega),
      field("delay (S3)", delay), h("button", { type: "submit", class: "primary" }, "Simulate")));
  form.addEventListener("submit", (event) => { event.preventDefault(); run(); });
  fillGains(PAPER_GAINS[structure.value]);
  const root = h("div", {},
    panel("Simulate any gains",
      "One closed-loop response (POST /simulate) and the poles of the same gains over the T2 sweep (POST /poles).",
      form, status),
    panel("Response", "ω1, ω2, me and ms against time at each requested inertia.", response, metrics),
    h("div", { class: "grid-2" },
      panel("Fig. 9 — poles over the T2 sweep", "Reduced closed-loop poles for T2 from T2n to 5·T2n.", poles),
      panel("Stability over the sweep", "Reduced model and complete sampled loop.", sweep)));
  root.ready = run();
  return root;
}

export async function render(root) {
  const structures = await getOnce("/structures");
  const observer = observerPanel(structures[0].default_problem.observer.omega);
  const simulate = simulatePanel(structures);
  root.replaceChildren(h("h1", {}, "Analysis"), observer, simulate);
  await Promise.all([observer.ready, simulate.ready]);
  return null;
}
