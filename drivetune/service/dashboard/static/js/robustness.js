// The robustness map of one gain set (POST /robustness, as `drivetune robustness`): J or any
// limit over load inertia × shaft Tc factor as a heat map, and every grid point in a table.
// Points where the gains are unstable or break a limit of the problem are marked ×.

import { postJSON } from "./api.js";
import { errorText, fill, h, inertiaLabel, message, num } from "./dom.js";
import { axis, draw, layout, plotBox } from "./plots.js";

/** The grid `drivetune robustness` uses by default. */
// the Tc factors are the route's default: 0.5, 1, 2 (1 alone with ideal feedback)
export const DEFAULT_GRID = { inertia: [1, 3, 6, 10] };

/** Column title of a quantity: J, or a limit with its unit. */
function title(map, name) {
  if (name === "J") return "J";
  const unit = map.units[name];
  return unit ? `${name} (${unit})` : name;
}

function drawMap(el, map, name) {
  const z = name === "J" ? map.J : map.limits[name];
  const x = map.tc_factor.map((f) => `${Number(f.toPrecision(3))}× Tc`);
  const y = map.inertia.map(inertiaLabel);
  const failed = { x: [], y: [], text: [] };
  map.inertia.forEach((_, i) => map.tc_factor.forEach((_, j) => {
    if (!map.feasible[i][j]) {
      failed.x.push(x[j]);
      failed.y.push(y[i]);
      failed.text.push(map.stable[i][j] ? "breaks a limit" : "unstable");
    }
  }));
  const traces = [
    {
      type: "heatmap", x, y, z, colorscale: "Viridis", reversescale: name === "min_damping",
      colorbar: { title: { text: title(map, name), side: "right" }, thickness: 14 },
      hovertemplate: `T2 = %{y}, %{x}<br>${title(map, name)} = %{z:.4g}<extra></extra>`,
    },
    {
      type: "scatter", mode: "markers", x: failed.x, y: failed.y, text: failed.text,
      name: "unstable or breaks a limit", showlegend: failed.x.length > 0,
      marker: { symbol: "x-thin", size: 14, line: { width: 2.5, color: "#e53e3e" } },
      hovertemplate: "T2 = %{y}, %{x}: %{text}<extra></extra>",
    },
  ];
  return draw(el, traces, layout({
    height: 320, margin: { l: 70, r: 20, t: 30, b: 46 },
    xaxis: axis("shaft Tc factor", { type: "category" }),
    yaxis: axis("load inertia T2", { type: "category" }),
  }));
}

function mapTable(map) {
  const names = Object.keys(map.limits);
  const yesNo = (value) => h("span", { class: value ? "good" : "bad" }, value ? "yes" : "no");
  const rows = [];
  map.inertia.forEach((inertia, i) => map.tc_factor.forEach((factor, j) => {
    rows.push(h("tr", { dataset: { feasible: String(map.feasible[i][j]) } },
      h("td", { class: "text" }, inertiaLabel(inertia)),
      h("td", { class: "num" }, num(factor, 3)),
      h("td", { class: "num" }, num(map.J[i][j], 5)),
      h("td", {}, yesNo(map.stable[i][j])),
      h("td", {}, yesNo(map.feasible[i][j])),
      names.map((name) => {
        const margin = map.margins[name] ? map.margins[name][i][j] : null;
        const broken = margin !== null && margin !== undefined && !(margin >= 0);
        return h("td", { class: `num${broken ? " bad" : ""}`,
          title: margin === null || margin === undefined ? "" : `margin ${num(margin, 4)}` },
        num(map.limits[name][i][j], 4), broken ? " !" : "");
      })));
  }));
  return h("table", { class: "data", id: "robustness-table" },
    h("thead", {}, h("tr", {},
      h("th", { class: "text" }, "T2"), h("th", {}, "Tc factor"), h("th", {}, "J"),
      h("th", {}, "stable"), h("th", {}, "feasible"),
      names.map((name) => h("th", { title: name in map.bounds ? `limit ${map.bounds[name]}` : "" },
        title(map, name))))),
    h("tbody", {}, rows));
}

/**
 * A panel body that maps the gains given to show(gains) on `problem` (a study's problem
 * object): a quantity picker, the heat map and the table.
 */
export function robustnessView(problem, grid = DEFAULT_GRID) {
  const quantity = h("select", { id: "robustness-quantity", "aria-label": "quantity" });
  const plot = plotBox("robustness");
  const verdict = h("div", { class: "legend-line" });
  const table = h("div", { class: "table-scroll" });
  const status = h("div");
  let current = null;
  quantity.addEventListener("change", () => { if (current) drawMap(plot, current, quantity.value); });
  const root = h("div", {},
    h("div", { class: "toolbar" }, h("label", { class: "field" }, "heat map of", quantity)),
    status, plot, verdict, table);
  let request = 0;
  root.show = async (gains) => {
    const mine = ++request;
    status.replaceChildren(h("p", { class: "loading" }, "Mapping…"));
    let map;
    try {
      map = await postJSON("/robustness", { problem, gains, ...grid });
    } catch (error) {
      if (mine === request) status.replaceChildren(message("error", errorText(error)));
      return;
    }
    if (mine !== request) return; // a newer pick is on its way
    current = map;
    status.replaceChildren();
    const chosen = quantity.value || "J";
    fill(quantity, ["J", ...Object.keys(map.limits)].map((name) =>
      h("option", { value: name }, title(map, name))));
    quantity.value = chosen;
    const total = map.inertia.length * map.tc_factor.length;
    const good = map.feasible.flat().filter(Boolean).length;
    const bounds = Object.entries(map.bounds).map(([name, bound]) => `${name} ${bound}`).join(", ");
    verdict.replaceChildren(
      h("b", { class: good === total ? "good" : "bad" }, `${good} of ${total}`),
      ` plants stable${bounds ? ` and within the problem's limits (${bounds})` : ""}.`);
    table.replaceChildren(mapTable(map));
    await drawMap(plot, map, quantity.value);
  };
  return root;
}
