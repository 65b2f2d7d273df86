// The studies list: status and live progress of every study, a submit form, compare selection.

import { canWrite, getJSON, getOnce, postJSON } from "../api.js";
import { TERMINAL, errorText, fill, h, message, num, progressBar, statusBadge, when } from "../dom.js";
import { MAX_STREAMS, followStudy, progressOf } from "../live.js";

export const NAME = "studies";
const REFRESH_MS = 5000;

/** The best of a study: its J, or a multi-objective study's hypervolume marked "HV". */
function bestText(measure, value) {
  return measure === "hypervolume" && value !== null ? `HV ${num(value, 6)}` : num(value, 6);
}

function studyRow(study, selected, onSelect) {
  const bar = progressBar();
  const status = h("td", { class: "text status" });
  const best = h("td", { class: "num J" });
  const check = h("input", { type: "checkbox", "aria-label": `select study ${study.id}`,
    onchange: (event) => onSelect(study.id, event.target.checked) });
  check.checked = selected.has(study.id);
  const link = `#/studies/${study.id}`;
  const row = h("tr", { dataset: { studyId: study.id, events: "0" } },
    h("td", { class: "text" }, check),
    h("td", { class: "num" }, h("a", { href: link }, `#${study.id}`)),
    h("td", { class: "text" }, h("a", { href: link }, study.name || "(unnamed)")),
    h("td", {}, String(study.structure)),
    h("td", { class: "text" }, study.optimizer),
    h("td", { class: "num" }, `${study.n_runs} × ${study.max_evals}`),
    status,
    h("td", { class: "text" }, bar),
    best,
    h("td", { class: "text muted" }, when(study.created_at)));
  row.update = (fresh) => {
    row.dataset.status = fresh.status;
    status.replaceChildren(statusBadge(fresh.status));
    bar.update({ ...progressOf(fresh), done: TERMINAL.has(fresh.status) });
    const summary = fresh.summary;
    best.textContent = bestText(summary ? summary.measure : "J", summary ? summary.best : null);
  };
  row.live = (event) => {
    row.dataset.events = String(Number(row.dataset.events) + 1);
    row.dataset.status = event.status;
    status.replaceChildren(statusBadge(event.status), " ", h("span", { class: "live-dot", title: "live" }));
    bar.update(progressOf(event));
    // a multi-objective study's runs are measured by their fronts' hypervolume (larger is better)
    const byVolume = event.measure === "hypervolume";
    const bests = event.runs.map((run) => (byVolume ? run.hypervolume : run.best_J))
      .filter((value) => value !== null && value !== undefined);
    if (bests.length) {
      best.textContent = bestText(event.measure, byVolume ? Math.max(...bests) : Math.min(...bests));
    }
  };
  row.update(study);
  return row;
}

const RECOMMENDED = "auto";

async function submitForm(onSubmitted) {
  const optimizers = await getOnce("/optimizers");
  const field = (label, input) => h("label", { class: "field" }, label, input);
  const structure = h("select", { name: "structure" },
    [1, 2, 3].map((s) => h("option", { value: s }, `Structure ${s}`)));
  // The recommended tuner is offered first (and chosen); the others follow in registry order.
  const offered = [...optimizers].sort((a, b) => (b.name === RECOMMENDED) - (a.name === RECOMMENDED));
  const optimizer = h("select", { name: "optimizer" },
    offered.map((o) => h("option", { value: o.name, title: o.description },
      o.name === RECOMMENDED ? `${o.name} (recommended: best gains)` : o.name)));
  optimizer.value = offered[0].name;
  const maxEvals = h("input", { type: "number", name: "max_evals", min: 1, value: 600 });
  const runs = h("input", { type: "number", name: "runs", min: 1, value: 12 });
  const seed = h("input", { type: "number", name: "seed", min: 0, value: 2026 });
  const name = h("input", { type: "text", name: "name", class: "wide", placeholder: "optional" });
  const status = h("div");
  const form = h("form", { class: "inline" },
    field("structure", structure), field("optimiser", optimizer), field("evaluations per run", maxEvals),
    field("runs", runs), field("seed", seed), field("name", name),
    h("button", { type: "submit", class: "primary" }, "Submit study"));
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    status.replaceChildren();
    try {
      const study = await postJSON("/studies", {
        problem: { structure: Number(structure.value) },
        optimizer: { name: optimizer.value },
        budget: { max_evals: Number(maxEvals.value) },
        runs: Number(runs.value),
        seed: Number(seed.value),
        name: name.value.trim() || null,
      }, { write: true });
      status.replaceChildren(message("info", `Study #${study.id} queued.`));
      onSubmitted(study);
    } catch (error) {
      status.replaceChildren(message("error", errorText(error)));
    }
  });
  return h("details", { class: "panel form-panel" }, h("summary", {}, "New study"), form, status);
}

export async function render(root) {
  const selected = new Set();
  const rows = new Map();
  const streams = new Map();
  const tbody = h("tbody");
  const compareButton = h("button", { type: "button", disabled: true,
    onclick: () => { window.location.hash = `#/compare?studies=${[...selected].join(",")}`; } },
  "Compare selected");
  const onSelect = (id, on) => {
    if (on) selected.add(id); else selected.delete(id);
    compareButton.disabled = selected.size < 2;
    compareButton.textContent = `Compare selected (${selected.size})`;
  };

  const follow = () => {
    for (const [id, row] of rows) {
      if (streams.size >= MAX_STREAMS) break;
      if (streams.has(id) || TERMINAL.has(row.dataset.status)) continue;
      streams.set(id, followStudy(id, {
        onProgress: (event) => row.live(event),
        onEnd: async () => {
          streams.delete(id);
          row.update(await getJSON(`/studies/${id}`));
          follow();
        },
      }));
    }
  };
  const upsert = (study, { atTop = false } = {}) => {
    let row = rows.get(study.id);
    if (!row) {
      row = studyRow(study, selected, onSelect);
      rows.set(study.id, row);
      if (atTop) tbody.prepend(row); else tbody.append(row);
    } else if (!streams.has(study.id)) {
      row.update(study);
    }
  };
  const refresh = async () => {
    const page = await getJSON("/studies", { limit: 100 });
    const newest = [...page.items].reverse();
    const first = rows.size === 0;
    for (const study of first ? page.items : newest) upsert(study, { atTop: !first });
    empty.hidden = rows.size > 0;
    follow();
  };

  const stale = h("div");
  const empty = h("p", { class: "empty" }, "No studies yet. Submit one below, or with ",
    h("code", {}, "drivetune study submit"), ".");
  const writable = await canWrite();
  const form = writable
    ? await submitForm((study) => { upsert(study, { atTop: true }); empty.hidden = true; follow(); })
    : message("info", "Read-only: paste the API token in the top bar to submit or cancel studies.");
  fill(root,
    h("h1", {}, "Studies"),
    form,
    h("section", { class: "panel" },
      h("div", { class: "toolbar" },
        h("span", { class: "hint" }, `Live progress over server-sent events (up to ${MAX_STREAMS} studies `
          + `at once; the rest refresh every ${REFRESH_MS / 1000} s).`),
        h("span", { class: "spacer" }),
        compareButton),
      h("div", { class: "table-scroll" },
        h("table", { class: "data", id: "studies" },
          h("thead", {}, h("tr", {},
            h("th", {}), h("th", {}, "id"), h("th", { class: "text" }, "name"), h("th", {}, "structure"),
            h("th", { class: "text" }, "optimiser"), h("th", {}, "runs × evals"),
            h("th", { class: "text" }, "status"), h("th", { class: "text" }, "progress"),
            h("th", { title: "multi-objective studies: the best run's front hypervolume (HV)" },
              "best J (or HV)"), h("th", { class: "text" }, "created"))),
          tbody)),
      empty,
      stale));
  await refresh();
  const timer = window.setInterval(() => {
    if (document.visibilityState !== "visible") return;
    refresh()
      .then(() => stale.replaceChildren())
      .catch((error) => stale.replaceChildren(message("warn", `Could not refresh the list: ${errorText(error)}`)));
  }, REFRESH_MS);
  return () => {
    window.clearInterval(timer);
    for (const stop of streams.values()) stop();
  };
}
