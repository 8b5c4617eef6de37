// The disasm browser UI: sign-in, assemblies and jobs with live progress, upload, the
// assembly in 3D with label editing, and the plan viewer (Gantt in step with 3D playback).
import "./style.css";
import { api, ApiError, session } from "./api.js";
import { Viewer } from "./viewer.js";
import { Gantt, describe } from "./gantt.js";
import { paretoPlot } from "./pareto.js";

const $ = (id) => document.getElementById(id);
const OPEN = new Set(["queued", "running"]);
const state = { assemblies: [], jobs: [], cleanup: [] };

// ----------------------------------------------------------------------------- helpers
function h(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === false || v === null || v === undefined) continue;
    if (k === "class") node.className = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else if (k === "text") node.textContent = v;
    else node.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children.flat()) if (c !== null && c !== undefined) node.append(c);
  return node;
}

export function message(text, kind = "error") {
  const box = h(
    "div",
    { class: `message ${kind}` },
    h("span", { text }),
    h("button", { type: "button", class: "close", "aria-label": "Dismiss message", onclick: () => box.remove() }, "×"),
  );
  $("messages").append(box);
  if (kind !== "error") setTimeout(() => box.remove(), 6000);
}

function report(err) {
  if (err && err.name === "AbortError") return;
  if (err instanceof ApiError && err.status === 401) {
    session.key = null;
    showSignIn("Your API key was not accepted: " + err.message);
    return;
  }
  message(err instanceof ApiError ? err.message : `Unexpected error: ${err && err.message}`);
}

async function busy(button, label, work) {
  const old = button.textContent;
  button.disabled = true;
  button.setAttribute("aria-busy", "true");
  button.textContent = label;
  try {
    return await work();
  } finally {
    button.disabled = false;
    button.removeAttribute("aria-busy");
    button.textContent = old;
  }
}

function fmtTime(iso) {
  return iso ? new Date(iso).toLocaleString() : "";
}

function cleanup() {
  for (const fn of state.cleanup.splice(0)) fn();
}

// ----------------------------------------------------------------------------- sign-in
function showSignIn(note) {
  cleanup();
  poller.stop();
  $("app").hidden = true;
  $("session").hidden = true;
  $("signin").hidden = false;
  if (note) message(note);
  $("api-key").focus();
}

async function showApp() {
  $("signin").hidden = true;
  $("app").hidden = false;
  $("session").hidden = false;
  await refreshAssemblies();
  poller.start();
  route();
}

$("signin-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const key = $("api-key").value.trim();
  await busy($("signin-button"), "Signing in…", async () => {
    session.key = key;
    try {
      await api("/v1/assemblies?limit=1");
    } catch (err) {
      session.key = null;
      message(err instanceof ApiError ? err.message : String(err));
      $("api-key").select(); // typing replaces the refused key
      return;
    }
    $("api-key").value = "";
    await showApp();
  });
});

$("sign-out").addEventListener("click", () => {
  session.key = null;
  location.hash = "#/";
  showSignIn();
});

// ----------------------------------------------------------------------------- lists
async function refreshAssemblies() {
  try {
    state.assemblies = (await api("/v1/assemblies?limit=100")).items;
  } catch (err) {
    report(err);
    return;
  }
  const list = $("assembly-list");
  list.replaceChildren(
    ...state.assemblies.map((a) =>
      h("li", {}, h("a", { href: `#/assembly/${a.id}`, "data-id": a.id }, a.name), h("span", { class: "muted" }, ` ${Array.isArray(a.parts) ? a.parts.length : a.parts} parts`)),
    ),
  );
  if (!state.assemblies.length) list.append(h("li", { class: "muted" }, "No assemblies yet: upload one."));
}

function renderJobs() {
  const names = new Map(state.assemblies.map((a) => [a.id, a.name]));
  const list = $("job-list");
  list.replaceChildren(
    ...state.jobs.map((j) =>
      h(
        "li",
        { class: `job status-${j.status}`, "data-id": j.id },
        h("a", { href: `#/job/${j.id}` }, names.get(j.assembly_id) || j.assembly_id),
        h("span", { class: `badge ${j.status}` }, j.status),
        h("progress", { max: 100, value: j.percent, "aria-label": `progress of job ${j.id}` }),
        h("span", { class: "muted small" }, OPEN.has(j.status) ? `${j.level || "waiting"} ${Math.round(j.percent)} %` : `${j.cell_id} · ${fmtTime(j.finished_at)}`),
        OPEN.has(j.status)
          ? h("button", { type: "button", class: "small", "aria-label": `Cancel job ${j.id}`, onclick: () => cancelJob(j.id) }, "Cancel")
          : null,
      ),
    ),
  );
  if (!state.jobs.length) list.append(h("li", { class: "muted" }, "No jobs yet."));
}

async function cancelJob(id) {
  try {
    await api(`/v1/jobs/${id}`, { method: "DELETE" });
    message("Cancel requested.", "info");
    poller.kick();
  } catch (err) {
    report(err);
  }
}

// Polling with back-off: every second while a job is open, slower (up to 15 s) while nothing
// is running, and up to 30 s after errors; any action of the user polls again at once.
const poller = {
  timer: null,
  delay: 1000,
  listeners: new Set(),
  start() {
    this.stop();
    this.delay = 1000;
    this.tick();
  },
  stop() {
    clearTimeout(this.timer);
    this.timer = null;
  },
  kick() {
    this.delay = 1000;
    this.stop();
    this.tick();
  },
  async tick() {
    let next;
    try {
      const page = await api("/v1/jobs?limit=50");
      state.jobs = page.items;
      renderJobs();
      for (const fn of this.listeners) fn(state.jobs);
      next = state.jobs.some((j) => OPEN.has(j.status)) ? 1000 : Math.min(this.delay * 2, 15000);
    } catch (err) {
      if (err instanceof ApiError && err.status === 401) return report(err);
      next = Math.min(this.delay * 2, 30000);
      $("jobs-poll").textContent = "(connection lost, retrying)";
    }
    if (next <= 1000) $("jobs-poll").textContent = "";
    this.delay = next;
    if (session.key) this.timer = setTimeout(() => this.tick(), next);
  },
};

// ----------------------------------------------------------------------------- upload
$("upload-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const file = $("upload-file").files[0];
  if (!file) return message("Choose a CAD file first.");
  const form = new FormData();
  form.append("file", file);
  const manifest = $("upload-manifest").value.trim();
  if (manifest) form.append("manifest", manifest);
  const name = $("upload-name").value.trim();
  if (name) form.append("name", name);
  await busy($("upload-button"), "Uploading and reading…", async () => {
    try {
      const asm = await api("/v1/assemblies", { method: "POST", form });
      message(`Uploaded ${asm.name}: ${asm.parts.length} parts.`, "info");
      $("upload-form").reset();
      await refreshAssemblies();
      location.hash = `#/assembly/${asm.id}`;
    } catch (err) {
      report(err);
    }
  });
});

// ----------------------------------------------------------------------------- routing
function route() {
  if (!session.key) return;
  cleanup();
  $("messages").replaceChildren(); // messages belong to the view they were shown in
  const [, kind, id] = location.hash.split("/");
  const main = $("main");
  main.replaceChildren();
  if (kind === "assembly" && id) showAssembly(main, id).catch(report);
  else if (kind === "job" && id) showJob(main, id).catch(report);
  else if (kind === "compare" && id) showCompare(main, id, location.hash.split("/")[3]).catch(report);
  else showHome(main);
}
window.addEventListener("hashchange", route);

function showHome(main) {
  main.append(
    h(
      "section",
      { class: "home card" },
      h("h2", {}, "Disassembly planning"),
      h("p", {}, "Upload a CAD assembly on the left, check its parts and labels in 3D, then plan it. A finished job shows its schedule as a Gantt chart in step with a 3D playback of the disassembly."),
    ),
  );
}

function viewerBox(label) {
  const loading = h("div", { class: "loading", role: "status" }, h("span", { class: "spinner", "aria-hidden": "true" }), label);
  const box = h("div", { class: "view3d", id: "viewer" }, loading);
  return { box, loading };
}

// ----------------------------------------------------------------------------- assembly
async function showAssembly(main, id) {
  const { box, loading } = viewerBox("Loading 3D model…");
  const details = h("div", { id: "part-details" }, h("p", { class: "muted" }, "Click a part in the 3D view or choose it below."));
  const title = h("h2", {}, "Assembly");
  const partSelect = h("select", { id: "part-select" });
  const panel = h(
    "aside",
    { class: "panel", "aria-label": "Part details and planning" },
    h("label", { for: "part-select" }, "Part"),
    partSelect,
    details,
    h("hr"),
    planForm(id),
  );
  main.append(h("div", { class: "view-head" }, title, h("span", { class: "muted", id: "assembly-meta" })), h("div", { class: "split" }, box, panel));
  const viewer = new Viewer(box, { onPick: (u) => choose(u.name) });
  state.cleanup.push(() => viewer.dispose());
  let asm;
  const choose = (name) => {
    const part = asm && asm.parts.find((p) => p.name === name);
    if (!part) return;
    viewer.select(name);
    partSelect.value = name;
    showPart(details, asm, part, viewer.parts.get(name)?.userData || {}, async (patch) => {
      asm = await api(`/v1/assemblies/${id}`, { method: "PATCH", json: patch });
      message(`Saved ${name}.`, "info");
      renderAsm();
      await loadModel();
      choose(name);
    });
  };
  const loadModel = async () => {
    loading.hidden = false;
    try {
      await viewer.load(await api(`/v1/assemblies/${id}/model.glb`, { binary: true }));
    } finally {
      loading.hidden = true;
    }
  };
  const renderAsm = () => {
    title.textContent = asm.name;
    $("assembly-meta").textContent = ` ${asm.parts.length} parts · base ${asm.base} · ${asm.targets.length ? "targets " + asm.targets.join(", ") : "full disassembly"}`;
    const chosen = partSelect.value;
    partSelect.replaceChildren(
      h("option", { value: "" }, "— choose a part —"),
      ...asm.parts.map((p) => h("option", { value: p.name }, `${p.name} (${p.label.kind})`)),
    );
    partSelect.value = chosen;
  };
  asm = await api(`/v1/assemblies/${id}`);
  renderAsm();
  partSelect.addEventListener("change", () => choose(partSelect.value));
  await loadModel();
}

function showPart(details, asm, part, rel, save) {
  const isTarget = asm.targets.includes(part.name);
  const kind = h("select", { id: "edit-kind" }, ...["regular", "fastener", "base"].map((k) => h("option", { value: k, selected: k === part.label.kind }, k)));
  const tool = h("select", { id: "edit-tool" }, ...["gripper", "suction", "driver"].map((k) => h("option", { value: k, selected: k === part.label.tool }, k)));
  const target = h("input", { id: "edit-target", type: "checkbox", checked: isTarget });
  const button = h("button", { type: "submit", id: "edit-save" }, "Save label");
  const form = h(
    "form",
    { class: "edit" },
    h("label", { for: "edit-kind" }, "Kind"),
    kind,
    h("label", { for: "edit-tool" }, "Tool"),
    tool,
    h("label", { class: "check" }, target, " recover this part (target)"),
    button,
  );
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const patch = { labels: { [part.name]: { kind: kind.value, tool: tool.value } } };
    if (kind.value === "base" && asm.base !== part.name) patch.base = part.name;
    const targets = new Set(asm.targets);
    if (target.checked) targets.add(part.name);
    else targets.delete(part.name);
    if (target.checked !== isTarget) patch.targets = [...targets];
    await busy(button, "Saving…", () => save(patch).catch(report));
  });
  const [lo, hi] = part.bounds_m;
  const size = hi.map((v, i) => ((v - lo[i]) * 1000).toFixed(1)).join(" × ");
  details.replaceChildren(
    h("h3", { id: "part-name" }, part.name),
    h(
      "dl",
      { class: "facts" },
      h("dt", {}, "Kind"), h("dd", { id: "part-kind" }, part.label.kind + (part.label.fastener_type ? ` (${part.label.fastener_type})` : "")),
      h("dt", {}, "Tool"), h("dd", {}, part.label.tool),
      h("dt", {}, "Sub-assembly"), h("dd", {}, part.subassembly || "(top level)"),
      h("dt", {}, "Label"), h("dd", {}, `${part.label.source}: ${part.label.reason}`),
      h("dt", {}, "Size"), h("dd", {}, `${size} mm, ${part.faces} triangles`),
      h("dt", {}, "Fastened by"), h("dd", { id: "part-fastened-by" }, (rel.fastened_by || []).join(", ") || "nothing"),
      h("dt", {}, "Fastens"), h("dd", { id: "part-fastens" }, (rel.fastens || []).join(", ") || "nothing"),
      h("dt", {}, "Contacts"), h("dd", { id: "part-contacts" }, (rel.contacts || []).join(", ") || rel.relations || "none"),
    ),
    form,
  );
}

function planForm(assemblyId) {
  const field = (id, label, input) => [h("label", { for: id }, label), input];
  const cell = h("select", { id: "plan-cell" }, ...["default", "default-no-stage", "paper", "paper-no-stage"].map((c) => h("option", { value: c }, c)));
  const seed = h("input", { id: "plan-seed", type: "number", min: 0, value: 0 });
  const pop = h("input", { id: "plan-population", type: "number", min: 4, max: 500, value: 40 });
  const gens = h("input", { id: "plan-generations", type: "number", min: 1, max: 2000, value: 30 });
  const refix = h("input", { id: "plan-refixture", type: "checkbox", checked: true });
  const extra = h("textarea", { id: "plan-options", rows: 3, placeholder: '{"motion": {"rrt_time_s": 0.5}}' });
  const button = h("button", { type: "submit", id: "plan-submit" }, "Plan this assembly");
  const form = h(
    "form",
    { class: "plan", "aria-labelledby": "plan-title" },
    h("h3", { id: "plan-title" }, "Plan"),
    ...field("plan-cell", "Cell", cell),
    ...field("plan-seed", "Seed", seed),
    ...field("plan-population", "GA population", pop),
    ...field("plan-generations", "GA generations", gens),
    h("label", { class: "check" }, refix, " re-fixture when stuck"),
    ...field("plan-options", "More options (JSON, merged in)", extra),
    button,
  );
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const options = {
      seed: Number(seed.value),
      sequence: { population: Number(pop.value), generations: Number(gens.value) },
      task: { population: Math.max(4, Math.round(Number(pop.value) / 2)), generations: Number(gens.value) },
      fixture: refix.checked ? {} : { refixture: false },
    };
    if (extra.value.trim()) {
      let more;
      try {
        more = JSON.parse(extra.value);
      } catch (err) {
        return message(`More options: not valid JSON (${err.message}).`);
      }
      for (const [k, v] of Object.entries(more)) {
        options[k] = v && typeof v === "object" && !Array.isArray(v) ? { ...(options[k] || {}), ...v } : v;
      }
    }
    await busy(button, "Submitting…", async () => {
      try {
        const job = await api("/v1/jobs", { method: "POST", json: { assembly_id: assemblyId, cell_id: cell.value, options } });
        poller.kick();
        location.hash = `#/job/${job.id}`;
      } catch (err) {
        report(err);
      }
    });
  });
  return form;
}

// ----------------------------------------------------------------------------- job
async function showJob(main, id) {
  const head = h("div", { class: "view-head" }, h("h2", {}, `Job ${id}`), h("span", { id: "job-status", class: "muted" }));
  const body = h("div", { id: "job-body" });
  main.append(head, body);
  let shown = null;
  const update = async (job) => {
    $("job-status").replaceChildren(
      h("span", { class: `badge ${job.status}` }, job.status),
      ` ${job.level || ""} ${Math.round(job.percent)} %`,
      job.message ? ` · ${job.message}` : "",
    );
    if (shown === job.status) return;
    shown = job.status;
    if (OPEN.has(job.status)) {
      body.replaceChildren(
        h("div", { class: "card progress-card", role: "status" },
          h("span", { class: "spinner", "aria-hidden": "true" }),
          h("span", {}, `Planning: ${job.level || "waiting for a worker"}`),
          h("progress", { max: 100, value: job.percent, id: "job-progress", "aria-label": "job progress" }),
          h("button", { type: "button", onclick: () => cancelJob(id) }, "Cancel job")),
      );
      const bar = $("job-progress");
      const listener = (jobs) => {
        const j = jobs.find((x) => x.id === id);
        if (j) {
          if (bar) bar.value = j.percent;
          update(j).catch(report);
        }
      };
      poller.listeners.add(listener);
      state.cleanup.push(() => poller.listeners.delete(listener));
      return;
    }
    if (job.status === "cancelled") {
      body.replaceChildren(h("p", { class: "card" }, "This job was cancelled."));
      return;
    }
    if (job.status === "failed") {
      message(`Job ${id} failed: ${(job.error && job.error.message) || "no reason given"}`);
    }
    await showPlan(body, job);
  };
  await update(await api(`/v1/jobs/${id}`));
}

function notPlannedOf(plan) {
  if (plan.coverage) return plan.coverage.not_planned;
  return (plan.left_in_place || []).filter((x) => x.name !== plan.assembly.base.name);
}

function allSteps(plan) {
  const steps = [...(plan.sequence || [])];
  const motions = [...(plan.motions || [])];
  for (const ph of plan.fixture_phases || []) {
    steps.push(...ph.sequence);
    motions.push(...ph.motions);
  }
  const byStep = new Map(motions.map((m) => [m.step, m]));
  return { steps: new Map(steps.map((s) => [s.step, s])), motions: byStep };
}

async function showPlan(body, job) {
  const { box, loading } = viewerBox("Loading the planned disassembly…");
  body.replaceChildren(box);
  let plan;
  try {
    plan = await api(`/v1/jobs/${job.id}/plan`);
  } catch (err) {
    loading.remove();
    body.replaceChildren(h("p", { class: "card" }, err.message));
    return;
  }
  const sched = plan.schedule;
  if (!sched) {
    body.replaceChildren(h("p", { class: "card" }, `No schedule: ${plan.failure ? plan.failure.reason : "the plan stopped early"}.`));
    return;
  }
  const { steps, motions } = allSteps(plan);
  const notPlanned = notPlannedOf(plan);
  const selection = h("div", { id: "selection" }, h("p", { class: "muted" }, "Click a bar of the Gantt chart or a part."));
  const npList = h(
    "ul",
    { id: "not-planned", class: "list reasons" },
    ...notPlanned.map((x) =>
      h("li", {}, h("button", { type: "button", class: "link", "data-part": x.name, onclick: () => pickPart(x.name) }, x.name), h("span", { class: "reason" }, x.reason)),
    ),
  );
  const cov = plan.coverage;
  const summary = h(
    "dl",
    { class: "facts", id: "plan-summary" },
    h("dt", {}, "Makespan"), h("dd", { id: "makespan" }, `${sched.makespan_s.toFixed(1)} s`),
    h("dt", {}, "Planned"), h("dd", {}, cov ? `${cov.planned} of ${cov.parts} parts (${Math.round(cov.fraction * 100)} %), ${cov.refixtures} re-fixtures` : `${steps.size} steps`),
    h("dt", {}, "Changes"), h("dd", {}, `${sched.tool_changes} tool changes, ${sched.pose_adjustments} stage turns`),
    h("dt", {}, "Cell"), h("dd", {}, `${plan.cell.name} (${plan.cell.rotary_stage ? "with" : "without"} rotary stage)`),
  );
  const download = h("button", { type: "button", id: "download-animation" }, "Download animated glTF");
  let whole = false;
  const framing = h("button", { type: "button", id: "frame-toggle", class: "secondary" }, "Show the whole cell");
  const panel = h(
    "aside",
    { class: "panel", "aria-label": "Plan details" },
    summary,
    download,
    h("h3", {}, "Selection"),
    selection,
    h("h3", {}, `Not planned (${notPlanned.length})`),
    notPlanned.length ? npList : h("p", { class: "muted" }, "Every part was planned."),
    h("h3", {}, "Sequence Pareto front"),
    paretoPlot(plan.pareto_front || [], plan.objectives),
    compareBox(plan, job),
  );
  const play = h("button", { type: "button", id: "play", "aria-pressed": "false" }, "Play");
  const scrub = h("input", { type: "range", id: "scrub", min: 0, max: sched.makespan_s, step: "any", value: 0, "aria-label": "Schedule time (s)" });
  const speed = h("select", { id: "speed" }, ...[0.5, 1, 2, 4, 8, 16, 32, 64, 128].map((s) => h("option", { value: s, selected: s === 8 }, `${s}×`)));
  const time = h("output", { id: "time", for: "scrub", "aria-live": "off" }, "0.0 s");
  const controls = h(
    "div",
    { class: "controls", role: "toolbar", "aria-label": "Playback" },
    play,
    framing,
    h("label", { for: "scrub", class: "sr-only" }, "Schedule time"),
    scrub,
    time,
    h("label", { for: "speed" }, "Speed"),
    speed,
  );
  const ganttBox = h("div", { class: "gantt-box", id: "gantt", "aria-label": "Gantt chart" });
  body.replaceChildren(h("div", { class: "split" }, box, panel), controls, ganttBox);
  box.append(loading);

  const viewer = new Viewer(box, { onPick: (u) => pickPart(u.name) });
  state.cleanup.push(() => viewer.dispose());
  const gantt = new Gantt(ganttBox, { onSelect: (t) => pickTask(t), onSeek: (t) => setTime(t) });
  state.cleanup.push(() => gantt.dispose());
  gantt.render(sched);

  let t = 0;
  let playing = false;
  let last = null;
  let raf = null;
  const setTime = (value) => {
    t = Math.min(Math.max(value, 0), sched.makespan_s);
    scrub.value = t;
    time.textContent = `${t.toFixed(1)} s / ${sched.makespan_s.toFixed(1)} s`;
    time.dataset.time = String(t);
    viewer.setTime(t);
    gantt.setTime(t);
  };
  const frame = (now) => {
    if (!playing) return;
    if (last !== null) setTime(t + ((now - last) / 1000) * Number(speed.value));
    last = now;
    if (t >= sched.makespan_s) return pause();
    raf = requestAnimationFrame(frame);
  };
  const pause = () => {
    playing = false;
    last = null;
    cancelAnimationFrame(raf);
    play.textContent = "Play";
    play.setAttribute("aria-pressed", "false");
  };
  play.addEventListener("click", () => {
    if (playing) return pause();
    if (t >= sched.makespan_s) setTime(0);
    playing = true;
    play.textContent = "Pause";
    play.setAttribute("aria-pressed", "true");
    raf = requestAnimationFrame(frame);
  });
  scrub.addEventListener("input", () => setTime(Number(scrub.value)));
  framing.addEventListener("click", () => {
    whole = !whole;
    viewer.frame(whole);
    framing.textContent = whole ? "Show the product" : "Show the whole cell";
  });
  state.cleanup.push(pause);

  function showStep(task) {
    const st = steps.get(task.job);
    const m = motions.get(task.job);
    const rows = [
      ["Task", describe(task)],
      ["Step", `${task.job} (${st ? st.kind : task.kind})`],
    ];
    if (m) {
      rows.push(["Arm", `${plan.cell.arms[m.arm] || m.arm}`]);
      rows.push(["Tool", m.tool_detail || m.tool_name || m.tool]);
      rows.push(["Stage", `${((m.stage_angle_rad * 180) / Math.PI).toFixed(0)}°${m.camera ? `, camera ${m.camera}` : ""}`]);
    }
    if (st) rows.push(["Leaves along", `(${st.direction.map((v) => v.toFixed(2)).join(", ")})`]);
    selection.replaceChildren(h("h4", { id: "selected-part" }, task.name), h("dl", { class: "facts" }, ...rows.flatMap(([k, v]) => [h("dt", {}, k), h("dd", {}, v)])));
  }
  function pickTask(task) {
    gantt.select(task.id);
    viewer.select(task.name);
    setTime(task.start_s);
    showStep(task);
  }
  function pickPart(name) {
    viewer.select(name);
    const np = notPlanned.find((x) => x.name === name);
    const task = sched.tasks.find((k) => k.name === name && k.kind === "disassembly");
    if (task) {
      gantt.select(task.id);
      showStep(task);
    } else {
      gantt.select(null);
      selection.replaceChildren(
        h("h4", { id: "selected-part" }, name),
        h("p", { class: "reason", id: "selected-reason" }, np ? `Not planned: ${np.reason}` : name === plan.assembly.base.name ? "The base: held by the fixture." : "Not moved by this plan."),
      );
    }
  }
  download.addEventListener("click", () =>
    busy(download, "Preparing…", async () => {
      try {
        const data = await api(`/v1/jobs/${job.id}/animation.glb`, { binary: true });
        const url = URL.createObjectURL(new Blob([data], { type: "model/gltf-binary" }));
        const a = h("a", { href: url, download: `${job.id}-animation.glb` });
        document.body.append(a);
        a.click();
        a.remove();
        setTimeout(() => URL.revokeObjectURL(url), 10000);
      } catch (err) {
        report(err);
      }
    }),
  );

  try {
    const info = await viewer.load(await api(`/v1/jobs/${job.id}/animation.glb`, { binary: true }));
    box.dataset.parts = String(info.parts);
    box.dataset.duration = String(info.duration);
    viewer.markNotPlanned(notPlanned.map((x) => x.name));
  } catch (err) {
    report(err);
  } finally {
    loading.remove();
  }
  setTime(0);
}

function compareBox(plan, job) {
  // With vs without the rotary stage: the sibling job (same assembly, cell and options, the
  // other stage variant) side by side; a button plans it when there is none, and the box fills
  // in by itself when that job ends.
  const stage = plan.cell.rotary_stage;
  const other = stage ? "without" : "with";
  const box = h("section", { class: "compare", id: "compare" }, h("h3", {}, "Compare with / without the rotary stage"));
  const same = (o) => JSON.stringify({ ...o, rotary_stage: null });
  const isSibling = (j) =>
    j.id !== job.id && j.assembly_id === job.assembly_id && j.cell_id === job.cell_id &&
    (j.options.rotary_stage === false) === stage && same(j.options) === same(job.options);
  const body = h("div");
  box.append(body);
  let shownFor = undefined;
  const fill = (jobs) => {
    const ended = jobs.find((j) => isSibling(j) && (j.status === "succeeded" || j.status === "failed"));
    const open = jobs.find((j) => isSibling(j) && OPEN.has(j.status));
    const key = ended ? ended.id : open ? `open:${open.id}` : null;
    if (key === shownFor) return;
    shownFor = key;
    if (ended) return showTable(ended);
    if (open) {
      body.replaceChildren(h("p", { class: "muted", role: "status" }, h("span", { class: "spinner", "aria-hidden": "true" }), ` planning ${other} the stage (job ${open.id})…`));
      return;
    }
    const button = h("button", { type: "button", id: "compare-run" }, `Plan the same ${other} the stage`);
    button.addEventListener("click", () =>
      busy(button, "Submitting…", async () => {
        try {
          const options = { ...job.options, rotary_stage: stage ? false : null };
          const j = await api("/v1/jobs", { method: "POST", json: { assembly_id: job.assembly_id, cell_id: job.cell_id, options } });
          message(`Submitted job ${j.id} (${other} the stage); it appears in the job list.`, "info");
          poller.kick();
        } catch (err) {
          report(err);
        }
      }),
    );
    body.replaceChildren(button);
  };
  const showTable = (sibling) => {
    const table = h("table", { class: "compare-table" });
    const [withStage, without] = stage ? [job.id, sibling.id] : [sibling.id, job.id];
    body.replaceChildren(table, h("a", { href: `#/compare/${withStage}/${without}`, id: "compare-open" }, "Both schedules side by side"));
    api(`/v1/jobs/${sibling.id}/plan`)
      .then((p2) => {
        const row = (label, f) => h("tr", {}, h("th", { scope: "row" }, label), h("td", {}, f(plan)), h("td", {}, f(p2)));
        const cov = (p) => (p.coverage ? `${p.coverage.planned}/${p.coverage.parts}` : p.failure ? `failed at ${p.failure.level}` : "—");
        table.append(
          h("tr", {}, h("th", {}), h("th", { scope: "col" }, stage ? "with stage" : "without"), h("th", { scope: "col" }, h("a", { href: `#/job/${sibling.id}` }, stage ? "without" : "with stage"))),
          row("Makespan", (p) => (p.schedule ? `${p.schedule.makespan_s.toFixed(1)} s` : "—")),
          row("Planned", cov),
          row("Tool changes", (p) => (p.schedule ? String(p.schedule.tool_changes) : "—")),
          row("Stage turns", (p) => (p.schedule ? String(p.schedule.pose_adjustments) : "—")),
        );
      })
      .catch(report);
  };
  fill(state.jobs);
  poller.listeners.add(fill);
  state.cleanup.push(() => poller.listeners.delete(fill));
  return box;
}

async function showCompare(main, a, b) {
  // The same assembly and options planned with and without the rotary stage, side by side.
  main.append(h("div", { class: "view-head" }, h("h2", {}, "With and without the rotary stage")));
  const grid = h("div", { class: "compare-grid", id: "compare-grid" });
  main.append(grid);
  const plans = await Promise.all([a, b].map((id) => api(`/v1/jobs/${id}/plan`)));
  plans.forEach((plan, i) => {
    const id = [a, b][i];
    const sched = plan.schedule;
    const cov = plan.coverage;
    const ganttBox = h("div", { class: "gantt-box", "aria-label": `Gantt chart of job ${id}` });
    grid.append(
      h(
        "section",
        { class: "card", "aria-label": plan.cell.rotary_stage ? "with the stage" : "without the stage" },
        h("h3", {}, h("a", { href: `#/job/${id}` }, plan.cell.rotary_stage ? "With the rotary stage" : "Without the rotary stage")),
        h(
          "dl",
          { class: "facts" },
          h("dt", {}, "Makespan"), h("dd", { class: "cmp-makespan" }, sched ? `${sched.makespan_s.toFixed(1)} s` : "no schedule"),
          plan.failure ? [h("dt", {}, "Failed"), h("dd", { class: "reason" }, `${plan.failure.level}: ${plan.failure.reason}`)] : null,
          h("dt", {}, "Planned"), h("dd", {}, cov ? `${cov.planned} of ${cov.parts} parts` : "—"),
          h("dt", {}, "Changes"), h("dd", {}, sched ? `${sched.tool_changes} tool changes, ${sched.pose_adjustments} stage turns` : "—"),
          h("dt", {}, "Not planned"), h("dd", {}, cov ? cov.not_planned.map((x) => x.name).join(", ") || "none" : "—"),
        ),
        ganttBox,
      ),
    );
    if (sched) {
      const gantt = new Gantt(ganttBox, { onSelect: (t) => gantt.select(t.id) });
      state.cleanup.push(() => gantt.dispose());
      gantt.render(sched);
    }
  });
}

// ----------------------------------------------------------------------------- start
if (session.key) showApp().catch(report);
else showSignIn();
